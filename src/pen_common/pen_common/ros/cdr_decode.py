"""Decoding a sample's CDR bytes into its rclpy message, faster than ``deserialize_message``.

Why: in a lockstep run a subscriber node's taking thread (:mod:`pen_common.ros.identified`) spent
about half its CPU in :func:`rclpy.serialization.deserialize_message`: rclpy builds the C message,
then the Python one through the generated ``__init__`` (which builds every nested default, a
``Header`` with its ``Time``, ``Vector3``s, ...) and a property setter per field, and so a
``PoseStamped`` cost ~40 us, a fifth of the node's CPU per sample (``docs/reference/graph_cpu.md``).

:func:`decoder` returns, per message class, a function ``bytes -> message`` that reads plain
little-endian CDR (the encapsulation rmw_fastrtps writes: ``00 01 00 00``, XCDR1 alignment) with
:mod:`struct` and fills the generated class's slots directly (``_<field>``, ``_check_fields`` as
``__init__`` sets it): the same message, field for field and type for type (``float``, ``int``,
``str``, ``bytes`` for ``octet``, ``array.array`` for numeric sequences, lists for the others),
which ``tests/test_cdr_decode.py`` checks against ``deserialize_message`` on every type the nodes
decode.  Types with what it does not handle (fixed-size arrays, ``char``, wide strings, ...) and
any sample not in that encapsulation (big-endian, XCDR2) go to ``deserialize_message`` as before.
Bytes it finds malformed go to ``deserialize_message`` too, which refuses them (or reads what it
can, as it did before), so a sample is accepted or refused exactly as before.  No rclpy import beyond the serialisation fallback.
"""

from __future__ import annotations

import array
import struct
from collections.abc import Callable
from typing import Any

from rclpy.serialization import deserialize_message

__all__ = ["decoder", "Unsupported"]

#: the encapsulation of plain little-endian CDR (XCDR1), the first 4 bytes of every sample
CDR_LE = b"\x00\x01"
#: rosidl basic type -> (struct format, size); sizes are also the CDR alignments
_PRIMITIVE = {
    "double": ("d", 8),
    "float": ("f", 4),
    "int8": ("b", 1),
    "uint8": ("B", 1),
    "int16": ("h", 2),
    "uint16": ("H", 2),
    "int32": ("i", 4),
    "uint32": ("I", 4),
    "int64": ("q", 8),
    "uint64": ("Q", 8),
    "boolean": ("?", 1),
    "octet": ("c", 1),  # rclpy: bytes of length 1
}
#: numeric sequences rclpy hands over as array.array (its type code)
_ARRAY_CODE = {"double": "d", "float": "f", "int8": "b", "uint8": "B", "int16": "h", "uint16": "H"}
_ARRAY_CODE.update({"int32": "i", "uint32": "I", "int64": "q", "uint64": "Q"})
_U32 = struct.Struct("<I")


class Unsupported(Exception):
    """A field this decoder does not read: the type is left to ``deserialize_message``."""


#: rosidl_parser.definition's classes of a field type, by name (a generated message's SLOT_TYPES hold
#: them; matched by exact name, so a kind not listed here, a wide string, a fixed array, is unsupported)
_STRINGS = ("UnboundedString", "BoundedString")
_SEQUENCES = ("UnboundedSequence", "BoundedSequence")


def _kind(slot_type) -> str:
    return type(slot_type).__name__


def _align(off: int, size: int) -> int:
    return (off + size - 1) & -size


def _read_string(buf: bytes, off: int) -> tuple[str, int]:
    off = _align(off, 4)
    (n,) = _U32.unpack_from(buf, off)
    off += 4
    end = off + n
    if end > len(buf):
        raise ValueError("a string beyond the sample")
    # as rclpy reads it: the n bytes up to the first NUL (the terminating one, or one inside: a C
    # string), invalid UTF-8 replaced, not refused
    text = buf[off:end]
    nul = text.find(0)
    return (text if nul < 0 else text[:nul]).decode("utf-8", "replace"), end


def _read_strings(buf: bytes, off: int) -> tuple[list[str], int]:
    """A sequence of strings (joint names: one per joint per sample), :func:`_read_string` inlined."""
    off = _align(off, 4)
    (n,) = _U32.unpack_from(buf, off)
    off += 4
    if n > len(buf):
        raise ValueError("a sequence longer than the sample")
    out = []
    unpack = _U32.unpack_from
    for _ in range(n):
        off = (off + 3) & -4
        (k,) = unpack(buf, off)
        off += 4
        end = off + k
        if end > len(buf):
            raise ValueError("a string beyond the sample")
        text = buf[off:end]
        nul = text.find(0)
        out.append((text if nul < 0 else text[:nul]).decode("utf-8", "replace"))
        off = end
    return out, off


def _field_reader(slot_type) -> Callable[[bytes, int], tuple[Any, int]]:
    """``read(buf, off) -> (value, off)`` of one field of rosidl type ``slot_type``."""
    kind = _kind(slot_type)
    if kind == "BasicType":
        fmt, size = _PRIMITIVE.get(slot_type.typename, (None, 0))
        if fmt is None:
            raise Unsupported(slot_type.typename)
        one = struct.Struct("<" + fmt)

        def read_basic(buf: bytes, off: int) -> tuple[Any, int]:
            off = _align(off, size)
            return one.unpack_from(buf, off)[0], off + size

        return read_basic
    if kind in _STRINGS:
        return _read_string
    if kind == "NamespacedType":
        inner = decoder_of_type(slot_type)
        return inner
    if kind in _SEQUENCES:
        value_type = slot_type.value_type
        if _kind(value_type) == "BasicType" and value_type.typename in _ARRAY_CODE:
            code = _ARRAY_CODE[value_type.typename]
            size = _PRIMITIVE[value_type.typename][1]

            def read_array(buf: bytes, off: int) -> tuple[Any, int]:
                off = _align(off, 4)
                (n,) = _U32.unpack_from(buf, off)
                off += 4
                if n:
                    off = _align(off, size)
                end = off + n * size
                if end > len(buf):
                    raise ValueError("a sequence beyond the sample")
                out = array.array(code)
                out.frombytes(buf[off:end])
                return out, end

            return read_array
        if _kind(value_type) == "BasicType":  # octet, boolean, char sequences: rclpy's own types
            raise Unsupported(f"sequence of {value_type.typename}")
        if _kind(value_type) in _STRINGS:
            return _read_strings
        element = _field_reader(value_type)

        def read_list(buf: bytes, off: int) -> tuple[Any, int]:
            off = _align(off, 4)
            (n,) = _U32.unpack_from(buf, off)
            off += 4
            if n > len(buf):  # every element takes at least a byte: a count beyond that is malformed
                raise ValueError("a sequence longer than the sample")
            out = []
            for _ in range(n):
                value, off = element(buf, off)
                out.append(value)
            return out, off

        return read_list
    raise Unsupported(type(slot_type).__name__)


_BY_CLASS: dict[Any, Callable[[bytes, int], tuple[Any, int]]] = {}


def decoder_of_type(namespaced) -> Callable[[bytes, int], tuple[Any, int]]:
    """``read(buf, off) -> (message, off)`` of the message type a rosidl ``NamespacedType`` names."""
    import importlib  # lazy: only where a decoder is built

    module = importlib.import_module(".".join(namespaced.namespaces))
    return _struct_reader(getattr(module, namespaced.name))


def _struct_reader(cls: Any) -> Callable[[bytes, int], tuple[Any, int]]:
    """``read(buf, off) -> (message, off)`` of message class ``cls``: fields in declaration order,
    consecutive primitives that stay aligned read by one :class:`struct.Struct`."""
    known = _BY_CLASS.get(cls)
    if known is not None:
        return known

    slots = ["_" + name for name in cls.get_fields_and_field_types()]
    # a run of primitives: [alignment, struct format, slot names, size so far]; else a reader
    steps: list[Any] = []
    for slot, slot_type in zip(slots, cls.SLOT_TYPES):
        prim = _PRIMITIVE.get(slot_type.typename) if _kind(slot_type) == "BasicType" else None
        if prim is not None:
            fmt, size = prim
            run = steps[-1] if steps and isinstance(steps[-1], list) else None
            # a field joins the run when it stays aligned: its offset from the (aligned) start is a
            # multiple of its size and its size does not exceed the run's first alignment
            if run is not None and size <= run[0] and run[3] % size == 0:
                run[1] += fmt
                run[2].append(slot)
                run[3] += size
            else:
                steps.append([size, fmt, [slot], size])
        else:
            steps.append((slot, _field_reader(slot_type)))
    compiled: list[tuple] = []
    for step in steps:
        if isinstance(step, list):
            compiled.append((True, step[0], struct.Struct("<" + step[1]), tuple(step[2]), step[3]))
        else:
            compiled.append((False, step[0], step[1], None, 0))
    check_fields = cls()._check_fields  # as the generated __init__ sets it (ROS_PYTHON_CHECK_FIELDS)
    new = cls.__new__

    def read_struct(buf: bytes, off: int) -> tuple[Any, int]:
        msg = new(cls)
        msg._check_fields = check_fields
        for fixed, a, reader, names, size in compiled:
            if fixed:
                off = (off + a - 1) & -a
                for name, value in zip(names, reader.unpack_from(buf, off)):
                    setattr(msg, name, value)
                off += size
            else:
                value, off = reader(buf, off)
                setattr(msg, a, value)
        return msg, off

    _BY_CLASS[cls] = read_struct
    return read_struct


def decoder(msg_type: type) -> Callable[[bytes], Any]:
    """A function ``CDR bytes -> message of msg_type`` (``deserialize_message`` where this module cannot)."""
    try:
        read = _struct_reader(msg_type)
    except Exception:  # Unsupported, or a class not made by rosidl's generator: rclpy decodes it
        return lambda data: deserialize_message(data, msg_type)

    def decode(data: bytes) -> Any:
        if data[:2] != CDR_LE:  # another encapsulation (big-endian, XCDR2): rclpy's own decoder
            return deserialize_message(data, msg_type)
        try:
            # alignment counts from after the 4-byte encapsulation header
            msg, _ = read(data[4:], 0)
        except Exception:
            # malformed here: rclpy decides (it refuses, or reads what it can as it always did), so a
            # sample is refused exactly when it was before
            return deserialize_message(data, msg_type)
        return msg

    return decode
