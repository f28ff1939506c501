"""Codec: every message type round-trips; hostile bytes never crash a decoder."""

from __future__ import annotations

import numpy as np
import pytest
from google.protobuf.descriptor import FieldDescriptor as FD
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from runtime import codec, msgs

TYPES = sorted(msgs.all_types().items())

_INT_RANGES = {
    FD.TYPE_INT32: (-(2**31), 2**31 - 1), FD.TYPE_SINT32: (-(2**31), 2**31 - 1), FD.TYPE_SFIXED32: (-(2**31), 2**31 - 1),
    FD.TYPE_INT64: (-(2**63), 2**63 - 1), FD.TYPE_SINT64: (-(2**63), 2**63 - 1), FD.TYPE_SFIXED64: (-(2**63), 2**63 - 1),
    FD.TYPE_UINT32: (0, 2**32 - 1), FD.TYPE_FIXED32: (0, 2**32 - 1),
    FD.TYPE_UINT64: (0, 2**64 - 1), FD.TYPE_FIXED64: (0, 2**64 - 1),
}


def _scalar(fd) -> st.SearchStrategy:
    t = fd.type
    if t in _INT_RANGES:
        lo, hi = _INT_RANGES[t]
        return st.integers(lo, hi)
    if t == FD.TYPE_DOUBLE:
        return st.floats(allow_nan=False, width=64)
    if t == FD.TYPE_FLOAT:
        return st.floats(allow_nan=False, width=32)
    if t == FD.TYPE_BOOL:
        return st.booleans()
    if t == FD.TYPE_STRING:
        return st.text(max_size=12)
    if t == FD.TYPE_BYTES:
        return st.binary(max_size=64)
    if t == FD.TYPE_ENUM:
        return st.sampled_from([v.number for v in fd.enum_type.values])
    raise AssertionError(fd.name)


def message_strategy(cls, depth: int = 0) -> st.SearchStrategy:
    """Random instances of any generated message type, built from its descriptor."""

    @st.composite
    def build(draw):
        m = cls()
        for fd in cls.DESCRIPTOR.fields:
            if not draw(st.booleans()):
                continue
            if fd.message_type is not None and fd.message_type.GetOptions().map_entry:
                kf, vf = fd.message_type.fields_by_name["key"], fd.message_type.fields_by_name["value"]
                for k, v in draw(st.dictionaries(_scalar(kf), _scalar(vf), max_size=3)).items():
                    getattr(m, fd.name)[k] = v
            elif fd.type == FD.TYPE_MESSAGE:
                if depth > 3:
                    continue
                sub = message_strategy(fd.message_type._concrete_class, depth + 1)
                if fd.is_repeated:
                    for v in draw(st.lists(sub, max_size=2)):
                        getattr(m, fd.name).add().CopyFrom(v)
                else:
                    getattr(m, fd.name).CopyFrom(draw(sub))
            elif fd.is_repeated:
                getattr(m, fd.name).extend(draw(st.lists(_scalar(fd), max_size=4)))
            else:
                setattr(m, fd.name, draw(_scalar(fd)))
        return m

    return build()


def test_every_message_family_is_registered():
    names = {n.split(".")[1] for n in msgs.all_types()}
    assert names == {"common", "drive", "map", "mission", "planning", "sensors", "sim", "slam", "system", "vision"}
    assert len(TYPES) >= 50


@pytest.mark.parametrize("name,cls", TYPES, ids=[n for n, _ in TYPES])
@settings(max_examples=25, suppress_health_check=[HealthCheck.too_slow], deadline=None)
@given(data=st.data())
def test_round_trip(name, cls, data):
    msg = data.draw(message_strategy(cls))
    back = codec.decode(codec.encode(msg), cls, codec.encoding_for(cls))
    assert back == msg


@pytest.mark.parametrize("name,cls", TYPES, ids=[n for n, _ in TYPES])
@settings(max_examples=40, deadline=None)
@given(blob=st.binary(max_size=256))
def test_random_bytes_never_crash(name, cls, blob):
    try:
        codec.decode(blob, cls)
    except codec.DecodeError:
        pass  # the only failure a receiver has to handle


def test_type_mismatch_is_a_decode_error():
    data = codec.encode(msgs.slam.TrackingState(associated_map_points=3))
    with pytest.raises(codec.DecodeError, match="type mismatch"):
        codec.decode(data, msgs.drive.Odometry, codec.encoding_for(msgs.slam.TrackingState))


def test_truncated_payload_is_a_decode_error():
    data = codec.encode(msgs.sensors.CameraInfo(distortion_model="plumb_bob", fx=525))
    with pytest.raises(codec.DecodeError):
        codec.decode(data[:-3], msgs.sensors.CameraInfo)


@given(shape=st.lists(st.integers(0, 5), min_size=0, max_size=3),
       dtype=st.sampled_from(["|u1", "<u2", "<f4", "<f8", "<i4", "<u8"]))
def test_ndarray_round_trip(shape, dtype):
    a = (np.arange(int(np.prod(shape))) % 200).astype(dtype).reshape(shape)
    b = codec.from_ndarray(codec.decode(codec.encode(codec.to_ndarray(a)), msgs.common.NdArray))
    assert b.dtype == a.dtype and b.shape == a.shape and np.array_equal(a, b)


def test_ndarray_inconsistent_size_is_rejected():
    nd = codec.to_ndarray(np.zeros((4, 4), np.uint16))
    nd.data = nd.data[:-2]
    with pytest.raises(codec.DecodeError, match="needs 32 bytes, got 30"):
        codec.from_ndarray(nd)
    nd2 = msgs.common.NdArray(dtype="object", data=b"")
    with pytest.raises(codec.DecodeError, match="not allowed"):
        codec.from_ndarray(nd2)


def test_map_like_messages_are_versioned():
    for cls in (msgs.slam.MapPoints, msgs.map.OccupancyGrid):
        assert cls.DESCRIPTOR.fields_by_name["version"].message_type.full_name == "robot.common.v1.MapVersion"
    mv = msgs.common.MapVersion.DESCRIPTOR.fields_by_name
    assert {"map_id", "version", "full_snapshot", "base_version", "removed_ids"} <= set(mv)


def test_every_top_level_message_with_data_has_a_header():
    exempt = {"Header", "NdArray", "Vector3", "Quaternion", "Pose", "Pose2D", "Point2D", "MapVersion",
              "SnapshotRequest", "Image", "IrRange", "GridLayer", "GridPatch", "FrontierCluster", "PathState",
              "OptimisticRoute", "FeatureConstraint", "ClassProbability", "Detection", "TrackedObject", "MissionRecord", "TrueObject", "Clock",
              "SimControlReply"}
    missing = [n for n, c in TYPES if c.DESCRIPTOR.name not in exempt and "header" not in c.DESCRIPTOR.fields_by_name]
    assert not missing, f"messages without a header: {missing}"
