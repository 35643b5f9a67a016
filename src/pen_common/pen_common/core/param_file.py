"""Reading a parameter file safely: its text, and a YAML loader that refuses what a parameter file
never needs (no rclpy).  :func:`pen_common.core.params.load_config` reads through both, so a bad
file is one line naming it and what is wrong, never a traceback or a silent surprise.
"""

from __future__ import annotations

import stat
from pathlib import Path
from typing import Any

import yaml

from pen_common.core.spec import ConfigError

__all__ = [
    "MAX_CONFIG_BYTES",
    "MAX_YAML_DEPTH",
    "StrictLoader",
    "PythonStrictLoader",
    "NoAliasLoader",
    "read_config_text",
]

#: the largest parameter file read (the repository's is about 15 kB)
MAX_CONFIG_BYTES = 1 << 20


#: the deepest nesting of mappings and lists a parameter file may have (the repository's has 4)
MAX_YAML_DEPTH = 32


class _Strict(yaml.composer.Composer, yaml.constructor.SafeConstructor, yaml.resolver.Resolver):
    """``yaml.SafeLoader``'s composer, constructor and resolver (which decide what a value is),
    refusing what a parameter file never needs and that would otherwise fail late or silently:

    * aliases (``*name``): nested aliases expand exponentially (an "alias bomb" of a few
      hundred bytes fills the memory);
    * nesting deeper than :data:`MAX_YAML_DEPTH` (the composer recurses per level: thousands
      of ``[`` end in RecursionError);
    * a key given twice in one mapping (YAML keeps the last one, silently).

    The parser under it is a subclass's: :class:`StrictLoader`.
    """

    def _start_composing(self) -> None:
        yaml.composer.Composer.__init__(self)
        yaml.constructor.SafeConstructor.__init__(self)
        yaml.resolver.Resolver.__init__(self)
        self._depth = 0

    def compose_node(self, parent, index):
        if self.check_event(yaml.events.AliasEvent):
            event = self.peek_event()
            raise yaml.composer.ComposerError(
                None, None, "aliases (*name) are not allowed in a parameter file", event.start_mark
            )
        self._depth += 1
        try:
            if self._depth > MAX_YAML_DEPTH:
                event = self.peek_event()
                raise yaml.composer.ComposerError(
                    None, None, f"nested deeper than {MAX_YAML_DEPTH} levels (a parameter file has 4)", event.start_mark
                )
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            self.flatten_mapping(node)
            seen: dict[Any, int] = {}
            for key_node, _ in node.value:
                key = self.construct_object(key_node, deep=True)
                try:
                    first = seen.get(key)
                except TypeError:  # an unhashable key: the base class names it
                    continue
                if first is not None:
                    raise yaml.constructor.ConstructorError(
                        None,
                        None,
                        f"key {key!r} given twice in one mapping (first on line {first + 1})",
                        key_node.start_mark,
                    )
                seen[key] = key_node.start_mark.line
        return super().construct_mapping(node, deep)


class PythonStrictLoader(_Strict, yaml.reader.Reader, yaml.scanner.Scanner, yaml.parser.Parser):
    """:class:`_Strict` on PyYAML's pure-Python reader, scanner and parser (``yaml.SafeLoader``'s)."""

    def __init__(self, stream) -> None:
        yaml.reader.Reader.__init__(self, stream)
        yaml.scanner.Scanner.__init__(self)
        yaml.parser.Parser.__init__(self)
        self._start_composing()


def _unacceptable(text: str) -> yaml.reader.ReaderError | None:
    """PyYAML's reader's error for a text libyaml's parser cannot take (a lone surrogate, which is how
    Python keeps a command line's bytes that are not UTF-8), else None."""
    try:
        text.encode("utf-8")
    except UnicodeEncodeError as exc:
        return yaml.reader.ReaderError(
            "<unicode string>", exc.start, ord(text[exc.start]), "unicode", "special characters are not allowed"
        )
    return None


try:  # libyaml's parser, which the pinned PyYAML wheel carries: the same events, about 9x faster to read
    from yaml._yaml import CParser  # what yaml.cyaml builds its loaders on
except ImportError:  # a PyYAML built without libyaml
    #: the loader of every parameter file: :class:`_Strict` on libyaml's parser when PyYAML has it
    #: (``yaml.CSafeLoader`` composes in C too, which would skip the checks; the default parameter
    #: file reads in about 2.4 ms instead of 17.6), else :class:`PythonStrictLoader`
    StrictLoader: Any = PythonStrictLoader  # Any: the yaml stubs name only their own loaders
else:

    class _LibyamlStrictLoader(_Strict, CParser):
        """:class:`_Strict` on libyaml's parser: the same events as PyYAML's, and its marks' lines."""

        def __init__(self, stream) -> None:
            text = str(stream) if isinstance(stream, str) else stream  # libyaml takes str itself, not a subclass
            if isinstance(text, str) and not text.isascii() and (error := _unacceptable(text)) is not None:
                raise error
            CParser.__init__(self, text)
            self._start_composing()

    StrictLoader = _LibyamlStrictLoader

#: the former name of :class:`StrictLoader`
NoAliasLoader = StrictLoader


def read_config_text(path: Path, what: str = "config file") -> str:
    """The text of a parameter file, or ConfigError naming the file and why (one line, no traceback).

    Refused: a missing path, a directory, anything but a regular file
    (``/dev/zero``, a FIFO), a file over :data:`MAX_CONFIG_BYTES`, an unreadable
    one, and one that is not UTF-8 text or holds NUL bytes (a binary file).
    """
    try:
        st = path.stat()
    except FileNotFoundError:
        raise ConfigError(f"{what} '{path}' does not exist") from None
    except OSError as exc:
        raise ConfigError(f"{what} '{path}' cannot be read: {exc.strerror}") from None
    if stat.S_ISDIR(st.st_mode):
        raise ConfigError(f"{what} '{path}' is a directory; give the parameter file (e.g. config/pen_hand.yaml)")
    if not stat.S_ISREG(st.st_mode):
        raise ConfigError(f"{what} '{path}' is not a regular file; give the parameter file (e.g. config/pen_hand.yaml)")
    if st.st_size > MAX_CONFIG_BYTES:
        raise ConfigError(
            f"{what} '{path}' is {st.st_size} bytes; a parameter file is at most {MAX_CONFIG_BYTES} bytes"
        )
    try:
        with open(path, "rb") as fh:
            data = fh.read(MAX_CONFIG_BYTES + 1)
    except OSError as exc:
        raise ConfigError(f"{what} '{path}' cannot be read: {exc.strerror}") from None
    if len(data) > MAX_CONFIG_BYTES:
        raise ConfigError(f"{what} '{path}' is over {MAX_CONFIG_BYTES} bytes; a parameter file is not that large")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(
            f"{what} '{path}' is not a text (UTF-8) file: byte {exc.start} is 0x{data[exc.start]:02x}; "
            "is it the parameter file?"
        ) from None
    if "\x00" in text:
        raise ConfigError(f"{what} '{path}' holds NUL bytes (a binary file?); is it the parameter file?")
    return text
