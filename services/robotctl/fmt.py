"""Human-readable rendering of messages: big byte fields summarised, arrays by dtype and shape."""

from __future__ import annotations

import math
from typing import Any

from google.protobuf.descriptor import FieldDescriptor
from google.protobuf.message import Message

from runtime.clock import from_timestamp

_INLINE_BYTES = 32


def to_plain(msg: Message) -> dict[str, Any]:
    """A dict of the set fields, safe to print: bytes as '<N bytes>', arrays summarised."""
    name = msg.DESCRIPTOR.full_name
    if name == "google.protobuf.Timestamp":
        return round(from_timestamp(msg), 6)  # type: ignore[return-value]
    if name == "robot.common.v1.NdArray":
        return f"NdArray(dtype={msg.dtype}, shape={list(msg.shape)}, {len(msg.data)} bytes)"  # type: ignore[return-value]
    out: dict[str, Any] = {}
    for fd, value in msg.ListFields():
        out[fd.name] = _value(fd, value)
    return out


def _value(fd: FieldDescriptor, value: Any) -> Any:
    if fd.message_type is not None and fd.message_type.GetOptions().map_entry:
        return {k: _scalar(fd.message_type.fields_by_name["value"], v) for k, v in value.items()}
    if fd.is_repeated:
        return [_scalar(fd, v) for v in value]
    return _scalar(fd, value)


def _scalar(fd: FieldDescriptor, v: Any) -> Any:
    if fd.type == FieldDescriptor.TYPE_MESSAGE:
        return to_plain(v) if isinstance(v, Message) else v
    if fd.type == FieldDescriptor.TYPE_BYTES:
        return v.hex() if len(v) <= _INLINE_BYTES else f"<{len(v)} bytes>"
    if fd.type == FieldDescriptor.TYPE_ENUM:
        ev = fd.enum_type.values_by_number.get(v)
        return ev.name if ev is not None else v
    if isinstance(v, float):
        return round(v, 6) if math.isfinite(v) else str(v)  # "nan", "inf": valid JSON for --json
    return v


def render_text(d: Any, indent: int = 0) -> str:
    """Indented `key: value` lines, like `ros2 topic echo`."""
    pad = "  " * indent
    lines: list[str] = []
    if isinstance(d, dict):
        for k, v in d.items():
            if isinstance(v, dict | list) and v:
                lines.append(f"{pad}{k}:")
                lines.append(render_text(v, indent + 1))
            else:
                lines.append(f"{pad}{k}: {v}")
    elif isinstance(d, list):
        for v in d:
            if isinstance(v, dict):
                body = render_text(v, indent + 1).lstrip()
                lines.append(f"{pad}- {body}")
            else:
                lines.append(f"{pad}- {v}")
    else:
        lines.append(f"{pad}{d}")
    return "\n".join(lines)
