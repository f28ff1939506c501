"""Encoding of typed messages for the bus: protobuf bytes plus a type name, and raw arrays.

A payload that does not decode raises `DecodeError` with the reason; nothing else escapes,
so a receiver can log, count and drop it.
"""

from __future__ import annotations

from typing import TypeVar

import numpy as np
from google.protobuf import message as _pb_message
from google.protobuf.message import Message

from robot.common.v1 import common_pb2

M = TypeVar("M", bound=Message)

ENCODING_PREFIX = "application/protobuf;"

# dtypes allowed on the wire (numpy dtype.str): plain numbers of either byte order; anything else
# (objects, strings, structured types) is refused on decode.
ALLOWED_DTYPES = frozenset(
    np.dtype(f"{order}{kind}{size}").str
    for kind, sizes in (("u", (1, 2, 4, 8)), ("i", (1, 2, 4, 8)), ("f", (2, 4, 8)), ("b", (1,)))
    for size in sizes for order in "<>"
)


class DecodeError(ValueError):
    """A payload could not be decoded into the expected message type."""


def type_name(msg_type: type[Message] | Message) -> str:
    """Full protobuf name, e.g. 'robot.sensors.v1.RgbdFrame'."""
    return msg_type.DESCRIPTOR.full_name


def encoding_for(msg_type: type[Message] | Message) -> str:
    return ENCODING_PREFIX + type_name(msg_type)


def schema_of(encoding: str) -> str | None:
    """Type name carried by a bus encoding string, or None if it is not ours."""
    if encoding.startswith(ENCODING_PREFIX):
        return encoding[len(ENCODING_PREFIX) :]
    return None


def encode(msg: Message) -> bytes:
    return msg.SerializeToString()


def decode(data: bytes, msg_type: type[M], encoding: str | None = None) -> M:
    """Decode `data` as `msg_type`; if `encoding` names another type, that is an error too."""
    if encoding is not None:
        schema = schema_of(encoding)
        if schema is not None and schema != type_name(msg_type):
            raise DecodeError(f"type mismatch: payload is {schema}, expected {type_name(msg_type)}")
    msg = msg_type()
    try:
        msg.ParseFromString(data)
    except _pb_message.DecodeError as e:
        raise DecodeError(f"not a valid {type_name(msg_type)}: {e}") from None
    except Exception as e:  # the C decoder may raise other errors on hostile input
        raise DecodeError(f"not a valid {type_name(msg_type)}: {type(e).__name__}: {e}") from None
    return msg


COMPRESSIONS = ("", "zstd")


def to_ndarray(arr: np.ndarray, out: common_pb2.NdArray | None = None, compression: str = "",
               level: int = 3) -> common_pb2.NdArray:
    """Pack a numpy array as bytes with dtype and shape (C order), raw or compressed ("zstd" at `level`)."""
    arr = np.asarray(arr)
    if arr.dtype.str not in ALLOWED_DTYPES:  # e.g. "|b1" for bool, "<f4"
        raise ValueError(f"dtype {arr.dtype.str} is not allowed on the bus")
    if compression not in COMPRESSIONS:
        raise ValueError(f"compression {compression!r} is not one of {COMPRESSIONS}")
    nd = out if out is not None else common_pb2.NdArray()
    nd.dtype = arr.dtype.str
    del nd.shape[:]
    nd.shape.extend(arr.shape)
    raw = np.ascontiguousarray(arr).tobytes()
    if compression == "zstd":
        import zstandard

        raw = zstandard.ZstdCompressor(level=level).compress(raw)
    nd.data = raw
    nd.compression = compression
    return nd


def from_ndarray(nd: common_pb2.NdArray) -> np.ndarray:
    """Unpack an NdArray (read-only; a view on the message bytes when uncompressed); DecodeError if
    inconsistent (dtype, size, unknown compression, a compressed payload that does not expand to the size)."""
    if nd.dtype not in ALLOWED_DTYPES:
        raise DecodeError(f"array dtype {nd.dtype!r} is not allowed")
    dt = np.dtype(nd.dtype)
    shape = tuple(int(s) for s in nd.shape)
    n = 1
    for s in shape:
        n *= s
    data = nd.data
    if nd.compression == "zstd":
        import zstandard

        try:  # max_output_size bounds what a hostile frame can make us allocate
            data = zstandard.ZstdDecompressor().decompress(data, max_output_size=n * dt.itemsize)
        except zstandard.ZstdError as e:
            raise DecodeError(f"zstd array does not decompress to {n * dt.itemsize} bytes: {e}") from None
    elif nd.compression:
        raise DecodeError(f"array compression {nd.compression!r} is not one of {COMPRESSIONS}")
    if n * dt.itemsize != len(data):
        raise DecodeError(f"array of shape {shape} and dtype {nd.dtype} needs {n * dt.itemsize} bytes, got {len(data)}")
    a = np.frombuffer(data, dtype=dt).reshape(shape)
    return a


def message_types() -> dict[str, type[Message]]:
    """Every message type of the stack by full name (imports all generated modules)."""
    from runtime import msgs

    return msgs.all_types()
