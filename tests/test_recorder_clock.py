"""The recorder's log time reads /clock from raw CDR bytes off DDS: untrusted, so checked."""

from __future__ import annotations

import struct

from pen_hand.ros.recorder import clock_ns


def _cdr(sec: int, nanosec: int, little: bool = True) -> bytes:
    head = b"\x00\x01\x00\x00" if little else b"\x00\x00\x00\x00"
    return head + struct.pack("<iI" if little else ">iI", sec, nanosec)


def test_a_valid_clock_gives_its_time_in_either_byte_order():
    assert clock_ns(_cdr(3, 250_000_000)) == 3_250_000_000
    assert clock_ns(_cdr(3, 250_000_000, little=False)) == 3_250_000_000


def test_bytes_that_are_not_a_clock_give_none_and_never_raise():
    assert clock_ns(b"") is None
    assert clock_ns(b"\x00\x01\x00\x00\x01") is None  # cut short
    assert clock_ns(b"\x00\x07\x00\x00" + bytes(8)) is None  # unknown encapsulation
    assert clock_ns(_cdr(-1, 0)) is None
    assert clock_ns(_cdr(1, 1_000_000_000)) is None
