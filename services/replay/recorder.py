"""Write bus traffic to an MCAP file that opens in Foxglove.

`Recorder` is the core: it takes (key, encoding, payload bytes, log time) records and writes
one MCAP channel per key (topic = the key, schema = the FileDescriptorSet of the message type
and its dependencies, schema and message encoding "protobuf"), chunked and zstd-compressed,
with the robot description and the stack version as metadata. Payloads are stored exactly as
they travelled, so the log player republishes them byte for byte.

For keys where a Foxglove well-known schema fits, a converted channel is written beside ours
under `foxglove/<key>[/<part>]` (see `foxglove_views`): RGB-D -> two foxglove.RawImage
(colour, 16UC1 depth), grid full snapshots -> foxglove.Grid, VSLAM pose -> foxglove.PoseInFrame,
map-point full snapshots -> foxglove.PointCloud (positions). The player ignores those.

`BusRecorder` is the thin shell that attaches a Recorder to a tool bus (`subscribe_raw`),
stamps each sample on arrival and writes on its own thread.
"""

from __future__ import annotations

import functools
import importlib.metadata
import json
import logging
import math
import os
import queue
import threading
import time
from collections import Counter
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np
from google.protobuf.message import Message
from mcap.writer import CompressionType, Writer
from mcap_protobuf.schema import build_file_descriptor_set

from foxglove import Grid_pb2, PackedElementField_pb2, PointCloud_pb2, PoseInFrame_pb2, RawImage_pb2
from runtime import codec, keys
from runtime.keyexpr import intersects
from runtime.keys import Qos

log = logging.getLogger("replay.recorder")

FOXGLOVE_PREFIX = "foxglove/"
PROFILE = "robotstack"
# Channel metadata: the bus encoding the payload travelled with, so replay restores it.
META_ENCODING = "bus_encoding"
META_SOURCE = "source_key"

_NUMERIC = PackedElementField_pb2.PackedElementField.NumericType
_DTYPE_TO_NUMERIC = {
    "u1": _NUMERIC.UINT8, "b1": _NUMERIC.UINT8, "i1": _NUMERIC.INT8, "u2": _NUMERIC.UINT16,
    "i2": _NUMERIC.INT16, "u4": _NUMERIC.UINT32, "i4": _NUMERIC.INT32, "f4": _NUMERIC.FLOAT32,
    "f8": _NUMERIC.FLOAT64,
}


def stack_version() -> str:
    """The installed robotstack version (no git involved)."""
    try:
        return importlib.metadata.version("robotstack")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def robot_description_metadata(path: str | os.PathLike[str] | None = None) -> dict[str, str]:
    """The robot description as MCAP metadata: the source file's text and the validated model."""
    from runtime.robot import DEFAULT_ROBOT_YAML, load_robot

    p = Path(path or os.environ.get("ROBOT_ROBOT_DESCRIPTION") or os.environ.get("ROBOT_DESCRIPTION")
             or DEFAULT_ROBOT_YAML)
    out = {"path": str(p)}
    try:
        out["yaml"] = p.read_text()
        out["validated_json"] = load_robot(p).model_dump_json()
    except Exception as e:  # a recording without a valid description is still a recording
        out["error"] = f"{type(e).__name__}: {e}"
    return out


# ---- Foxglove conversions (pure) ---------------------------------------------------------------

def _stamp(dst, header, log_time_ns: int) -> None:
    if header.HasField("stamp"):
        dst.CopyFrom(header.stamp)
    else:
        dst.FromNanoseconds(log_time_ns)


def _raw_image(img, header, log_time_ns: int, frame_default: str) -> RawImage_pb2.RawImage:
    out = RawImage_pb2.RawImage(frame_id=header.frame_id or frame_default, width=img.width, height=img.height,
                                encoding=img.encoding, step=img.step, data=img.data)
    _stamp(out.timestamp, header, log_time_ns)
    return out


def _yaw_pose(dst, x: float, y: float, theta: float) -> None:
    dst.position.x, dst.position.y, dst.position.z = x, y, 0.0
    dst.orientation.z, dst.orientation.w = math.sin(theta / 2.0), math.cos(theta / 2.0)


def _grid(msg, log_time_ns: int) -> Grid_pb2.Grid | None:
    """A full grid snapshot as foxglove.Grid: every layer a field of each cell (little endian)."""
    if not msg.version.full_snapshot or not msg.layers:
        return None
    h, w = int(msg.height), int(msg.width)
    parts, fields, offset = [], [], 0
    for layer in msg.layers:
        try:
            arr = codec.from_ndarray(layer.data)
        except codec.DecodeError:
            continue
        num = _DTYPE_TO_NUMERIC.get(arr.dtype.str[1:])
        if num is None or arr.shape != (h, w):
            continue
        arr = arr.astype(arr.dtype.newbyteorder("<"), copy=False)
        parts.append(np.ascontiguousarray(arr).view(np.uint8).reshape(h, w, arr.dtype.itemsize))
        fields.append(PackedElementField_pb2.PackedElementField(name=layer.name, offset=offset, type=num))
        offset += arr.dtype.itemsize
    if not parts:
        return None
    cells = np.concatenate(parts, axis=2) if len(parts) > 1 else parts[0]
    out = Grid_pb2.Grid(frame_id=msg.header.frame_id or "map", column_count=w, row_stride=w * offset,
                        cell_stride=offset, data=cells.tobytes())
    out.fields.extend(fields)
    out.cell_size.x = out.cell_size.y = msg.resolution
    _yaw_pose(out.pose, msg.origin.x, msg.origin.y, msg.origin.theta)
    _stamp(out.timestamp, msg.header, log_time_ns)
    return out


def _pose(msg, log_time_ns: int) -> PoseInFrame_pb2.PoseInFrame | None:
    src = msg.pose_map_base if msg.HasField("pose_map_base") else msg.pose_map_camera
    out = PoseInFrame_pb2.PoseInFrame(frame_id=msg.header.frame_id or "map")
    p, q = src.position, src.orientation
    out.pose.position.x, out.pose.position.y, out.pose.position.z = p.x, p.y, p.z
    if (q.x, q.y, q.z, q.w) == (0.0, 0.0, 0.0, 0.0):
        q = type(q)(w=1.0)  # unset orientation: identity, not a degenerate quaternion
    out.pose.orientation.x, out.pose.orientation.y, out.pose.orientation.z, out.pose.orientation.w = q.x, q.y, q.z, q.w
    _stamp(out.timestamp, msg.header, log_time_ns)
    return out


def _point_cloud(msg, log_time_ns: int) -> PointCloud_pb2.PointCloud | None:
    if not msg.version.full_snapshot:
        return None
    try:
        pos = codec.from_ndarray(msg.positions)
    except codec.DecodeError:
        return None
    if pos.ndim != 2 or pos.shape[1] != 3:
        return None
    pos = np.ascontiguousarray(pos, dtype="<f4")
    out = PointCloud_pb2.PointCloud(frame_id=msg.header.frame_id or "map", point_stride=12, data=pos.tobytes())
    for i, name in enumerate("xyz"):
        out.fields.add(name=name, offset=4 * i, type=_NUMERIC.FLOAT32)
    out.pose.orientation.w = 1.0
    _stamp(out.timestamp, msg.header, log_time_ns)
    return out


def _rgbd(msg, log_time_ns: int) -> list[tuple[str, Message]]:
    out: list[tuple[str, Message]] = []
    if msg.HasField("color") and msg.color.data:
        out.append(("color", _raw_image(msg.color, msg.header, log_time_ns, "camera")))
    if msg.HasField("depth") and msg.depth.data:
        out.append(("depth", _raw_image(msg.depth, msg.header, log_time_ns, "camera")))
    return out


# key -> (our type name, converter returning [(suffix or "", foxglove message)])
_CONVERTERS: dict[str, tuple[str, Callable[[Any, int], list[tuple[str, Message]]]]] = {
    "robot/camera/rgbd": ("robot.sensors.v1.RgbdFrame", _rgbd),
    "robot/map/grid": ("robot.map.v1.OccupancyGrid", lambda m, t: [("", g)] if (g := _grid(m, t)) else []),
    "robot/vslam/pose": ("robot.slam.v1.VslamPose", lambda m, t: [("", p)] if (p := _pose(m, t)) else []),
    "robot/vslam/map_points": ("robot.slam.v1.MapPoints",
                               lambda m, t: [("", c)] if (c := _point_cloud(m, t)) else []),
}


def foxglove_topic(key: str, suffix: str = "") -> str:
    return FOXGLOVE_PREFIX + key + (f"/{suffix}" if suffix else "")


def foxglove_views(key: str, msg: Message, log_time_ns: int) -> list[tuple[str, Message]]:
    """The Foxglove well-known-schema messages for one of our messages: [(topic, message)]."""
    conv = _CONVERTERS.get(key)
    if conv is None or msg.DESCRIPTOR.full_name != conv[0]:
        return []
    return [(foxglove_topic(key, suffix), m) for suffix, m in conv[1](msg, log_time_ns)]


# ---- the writer ---------------------------------------------------------------------------------

@dataclass
class RecordStats:
    messages: int = 0  # our messages written
    bytes: int = 0  # payload bytes of our messages
    foxglove_messages: int = 0
    skipped: int = 0  # payloads of an unknown type
    per_key: Counter = field(default_factory=Counter)
    first_log_time_ns: int | None = None
    last_log_time_ns: int | None = None

    def as_dict(self) -> dict[str, Any]:
        dur = ((self.last_log_time_ns - self.first_log_time_ns) / 1e9
               if self.first_log_time_ns is not None and self.last_log_time_ns is not None else 0.0)
        return {"messages": self.messages, "bytes": self.bytes, "foxglove_messages": self.foxglove_messages,
                "skipped": self.skipped, "duration_s": round(dur, 3), "per_key": dict(sorted(self.per_key.items()))}


class Recorder:
    """Write (key, encoding, payload, log time) records into an MCAP file.

    Not thread-safe: call `write` from one thread (BusRecorder does). `close()` writes the
    summary and index; a file that was not closed is truncated and the player refuses it.
    """

    def __init__(self, out: str | os.PathLike[str] | IO[bytes], *, metadata: dict[str, dict[str, str]] | None = None,
                 foxglove: bool = True, compression: str = "zstd", chunk_size: int = 4 * 1024 * 1024,
                 types: dict[str, type[Message]] | None = None, start_time_ns: int | None = None):
        comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}[compression]
        self._file = open(out, "wb") if isinstance(out, str | os.PathLike) else None  # noqa: SIM115
        self._w = Writer(self._file or out, chunk_size=chunk_size, compression=comp)
        self._w.start(profile=PROFILE, library=f"robotstack {stack_version()} replay.recorder")
        self._types = types if types is not None else codec.message_types()
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, tuple[int, str]] = {}  # topic -> (channel id, type name)
        self._seq: Counter[int] = Counter()
        self._foxglove = foxglove
        self._last_ns = 0
        self._closed = False
        self.stats = RecordStats()
        start = start_time_ns if start_time_ns is not None else time.time_ns()
        info = {"stack_version": stack_version(), "start_time_ns": str(start),
                "start_time_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(start / 1e9)),
                "host": os.uname().nodename, "compression": compression}
        self._w.add_metadata("robotstack", info)
        for name, data in (metadata or {}).items():
            self._w.add_metadata(name, {str(k): str(v) for k, v in data.items()})

    # schema and channel registration
    def _schema_id(self, msg_type: type[Message]) -> int:
        name = msg_type.DESCRIPTOR.full_name
        sid = self._schemas.get(name)
        if sid is None:
            fds = build_file_descriptor_set(msg_type)
            sid = self._w.register_schema(name=name, encoding="protobuf", data=fds.SerializeToString())
            self._schemas[name] = sid
        return sid

    def _channel(self, topic: str, msg_type: type[Message], meta: dict[str, str]) -> int:
        ch = self._channels.get(topic)
        name = msg_type.DESCRIPTOR.full_name
        if ch is not None:
            if ch[1] != name:
                raise ValueError(f"{topic} was recorded as {ch[1]}, now carries {name}")
            return ch[0]
        cid = self._w.register_channel(topic=topic, message_encoding="protobuf", schema_id=self._schema_id(msg_type),
                                       metadata=meta)
        self._channels[topic] = (cid, name)
        return cid

    def _type_of(self, key: str, encoding: str) -> type[Message] | None:
        name = codec.schema_of(encoding)
        if name:
            return self._types.get(name)
        return keys.type_for_key(key)

    def write(self, key: str, encoding: str, payload: bytes, log_time_ns: int, publish_time_ns: int | None = None) -> bool:
        """Record one payload; False (and counted as skipped) if its type is unknown."""
        if self._closed:
            raise ValueError("recorder is closed")
        msg_type = self._type_of(key, encoding)
        if msg_type is None:
            self.stats.skipped += 1
            return False
        # MCAP readers order by log time: keep it monotonic so per-key order survives a clock step
        log_time_ns = max(int(log_time_ns), self._last_ns)
        self._last_ns = log_time_ns
        if ch := self._channels.get(key):
            cid = ch[0]
            if ch[1] != msg_type.DESCRIPTOR.full_name:
                self.stats.skipped += 1
                return False
        else:
            cid = self._channel(key, msg_type, {META_ENCODING: encoding or codec.encoding_for(msg_type)})
        self._seq[cid] += 1
        pub_ns = publish_time_ns if publish_time_ns is not None else log_time_ns
        self._w.add_message(cid, log_time=log_time_ns, data=payload, publish_time=pub_ns, sequence=self._seq[cid])
        st = self.stats
        st.messages += 1
        st.bytes += len(payload)
        st.per_key[key] += 1
        if st.first_log_time_ns is None:
            st.first_log_time_ns = log_time_ns
        st.last_log_time_ns = log_time_ns
        if self._foxglove and key in _CONVERTERS:
            self._write_foxglove(key, msg_type, payload, log_time_ns, pub_ns)
        return True

    def _write_foxglove(self, key: str, msg_type: type[Message], payload: bytes, log_ns: int, pub_ns: int) -> None:
        try:
            msg = codec.decode(payload, msg_type)
            views = foxglove_views(key, msg, log_ns)
        except Exception as e:  # a bad payload still goes into our channel; only the view is lost
            log.warning("no Foxglove view of %s: %s", key, e)
            return
        for topic, fmsg in views:
            cid = self._channel(topic, type(fmsg), {META_SOURCE: key})
            self._seq[cid] += 1
            self._w.add_message(cid, log_time=log_ns, data=fmsg.SerializeToString(), publish_time=pub_ns,
                                sequence=self._seq[cid])
            self.stats.foxglove_messages += 1

    def close(self) -> None:
        """Finish the file: last chunk, indexes, statistics, summary, footer."""
        if self._closed:
            return
        self._closed = True
        self._w.finish()
        if self._file is not None:
            self._file.close()

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class BusRecorder:
    """Record keys from a bus into a Recorder: stamped on arrival, written on a writer thread.

    `bus` is a tool bus (`subscribe_raw`); samples on `sim/**` are dropped unless
    `allow_sim` (the bus role decides whether it may subscribe there at all).
    """

    def __init__(self, bus, recorder: Recorder, key_exprs: Iterable[str], *, allow_sim: bool = False,
                 accept: Callable[[str], bool] | None = None):
        self.recorder = recorder
        self._allow_sim = allow_sim
        self._accept = accept
        self._q: queue.SimpleQueue = queue.SimpleQueue()
        self._lock = threading.Lock()
        self.rejected: Counter[str] = Counter()
        self._thread = threading.Thread(target=self._run, name="recorder", daemon=True)
        self._thread.start()
        self._exprs = list(dict.fromkeys(key_exprs))
        self._subs = [bus.subscribe_raw(expr, functools.partial(self._on_sample, i), qos=Qos.RELIABLE)
                      for i, expr in enumerate(self._exprs)]

    def _on_sample(self, idx: int, key: str, encoding: str, payload: bytes) -> None:
        t = time.time_ns()
        # overlapping expressions (robot/** and robot/drive/odom) deliver a sample twice:
        # keep it from the first expression that matches it only
        if next(i for i, e in enumerate(self._exprs) if i == idx or intersects(e, key)) != idx:
            return
        if (key.startswith("sim/") and not self._allow_sim) or (self._accept is not None and not self._accept(key)):
            self.rejected[key] += 1
            return
        self._q.put((key, encoding, payload, t))

    def _run(self) -> None:
        while True:
            item = self._q.get()
            if item is None:
                return
            with self._lock:
                try:
                    self.recorder.write(*item)
                except Exception:
                    log.exception("recording %s failed", item[0])

    def stats(self) -> dict[str, Any]:
        with self._lock:
            d = self.recorder.stats.as_dict()
        d["queued"] = self._q.qsize()
        return d

    def close(self) -> dict[str, Any]:
        """Stop listening, write what is queued, finish the file; returns the final stats."""
        for s in self._subs:
            try:
                s.close()
            except Exception:
                pass
        self._q.put(None)
        self._thread.join()
        self.recorder.close()
        return self.recorder.stats.as_dict()


def describe(stats: dict[str, Any]) -> str:
    """One line of progress: messages, bytes and per-key counts."""
    keys_part = " ".join(f"{k}={n}" for k, n in stats.get("per_key", {}).items())
    return f"{stats['messages']} msgs {stats['bytes'] / 1e6:.2f} MB  {keys_part}".rstrip()


def summary_json(stats: dict[str, Any]) -> str:
    return json.dumps(stats)
