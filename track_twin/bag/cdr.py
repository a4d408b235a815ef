"""Exact CDR serialisation of rclpy messages, for writing bags from Python.

``rclpy.serialization.serialize_message`` (rmw_fastrtps) returns a buffer of the *estimated*
size: it can end in several bytes that belong to no field and are not even initialised.  A
message received from the wire does not have them, and strict readers (``rosbags``) reject a
payload longer than its fields plus alignment.  :func:`serialize` therefore cuts the buffer at
the exact end of the last field, computed here from the message's field types with the
XCDR1 alignment rules (primitives aligned to their size, at most 8, relative to the start of the
payload after the 4-byte encapsulation header; an empty sequence adds no alignment).
"""

from __future__ import annotations

from typing import Any

__all__ = ["cdr_size", "serialize"]

_PRIMITIVE = {
    "boolean": 1, "octet": 1, "char": 1, "int8": 1, "uint8": 1, "byte": 1,
    "int16": 2, "uint16": 2,
    "int32": 4, "uint32": 4, "float": 4,
    "int64": 8, "uint64": 8, "double": 8,
}  # fmt: skip


def _align(pos: int, size: int, pads: list | None = None) -> int:
    new = (pos + size - 1) // size * size
    if pads is not None and new > pos:
        pads.append((pos, new))
    return new


def _string(pos: int, value: Any, pads: list | None) -> int:
    pos = _align(pos, 4, pads) + 4
    data = value.encode("utf-8") if isinstance(value, str) else bytes(value)
    return pos + len(data) + 1


def _element(pos: int, ftype: str, value: Any, pads: list | None) -> int:
    """Position after one element of type ``ftype`` (no array/sequence) starting at ``pos``."""
    size = _PRIMITIVE.get(ftype)
    if size is not None:
        return _align(pos, size, pads) + size
    if ftype == "string" or ftype.startswith("string<"):
        return _string(pos, value, pads)
    if ftype == "wstring" or ftype.startswith("wstring<"):
        raise TypeError("wstring fields are not supported")
    return _struct(pos, value, pads)


def _elements(pos: int, inner: str, value: Any, n: int, pads: list | None) -> int:
    """Position after ``n`` elements of type ``inner`` (the items of ``value``) from ``pos``."""
    size = _PRIMITIVE.get(inner)
    if size is not None:
        return _align(pos, size, pads) + n * size
    for item in value:
        pos = _element(pos, inner, item, pads)
    return pos


def _field(pos: int, ftype: str, value: Any, pads: list | None) -> int:
    if ftype.startswith("sequence<"):
        inner = ftype[len("sequence<") : -1].split(",")[0].strip()
        pos = _align(pos, 4, pads) + 4
        n = len(value)
        return pos if n == 0 else _elements(pos, inner, value, n, pads)
    if ftype.endswith("]"):
        inner, _, count = ftype[:-1].rpartition("[")
        return _elements(pos, inner, value, int(count), pads)
    return _element(pos, ftype, value, pads)


def _struct(pos: int, msg: Any, pads: list | None = None) -> int:
    fields = type(msg).get_fields_and_field_types()
    if not fields:  # an empty struct is serialised as one dummy uint8
        return pos + 1
    for name, ftype in fields.items():
        pos = _field(pos, ftype, getattr(msg, name), pads)
    return pos


def cdr_size(msg: Any) -> int:
    """Exact serialised size of ``msg`` [bytes], including the 4-byte encapsulation header."""
    return 4 + _struct(0, msg)


def serialize(msg: Any) -> bytes:
    """CDR bytes of an rclpy message, without rmw_fastrtps's trailing estimate bytes.

    The alignment padding, which rclpy leaves uninitialised, is zeroed: the same message gives
    the same bytes (a bag written twice from the same data is identical).
    """
    from rclpy.serialization import serialize_message

    data = serialize_message(msg)
    pads: list[tuple[int, int]] = []
    try:
        n = 4 + _struct(0, msg, pads)
    except TypeError:
        return data  # wstring: keep rclpy's buffer as it is
    if n > len(data):
        raise ValueError(f"CDR size of {type(msg).__name__} computed as {n} > {len(data)} serialised bytes")
    out = bytearray(data[:n])
    for a, b in pads:  # offsets are relative to the payload after the 4-byte header
        out[4 + a : 4 + b] = bytes(b - a)
    return bytes(out)
