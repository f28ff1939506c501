"""MapPoints message (robot.slam.v1) <-> MapPointSet (arrays travel as NdArray, see runtime.codec)."""

from __future__ import annotations

import numpy as np

from mam.types import MapPointSet
from runtime import codec


def _field(msg, name: str, n: int | None, trailing: tuple[int, ...]) -> np.ndarray:
    arr = getattr(msg, name)
    if not arr.dtype and not arr.data and not len(arr.shape):
        if n in (None, 0):
            return np.zeros((0, *trailing))
        raise ValueError(f"MapPoints.{name} is missing")
    a = codec.from_ndarray(arr).copy()
    want = (a.shape[0] if n is None and a.ndim else n, *trailing)
    if a.shape != want:
        raise ValueError(f"MapPoints.{name} has shape {a.shape}, expected {want}")
    return a


def _present(msg, name: str) -> bool:
    arr = getattr(msg, name)
    return bool(arr.dtype or arr.data or len(arr.shape))


def from_msg(msg) -> MapPointSet:
    """MapPointSet from a robot.slam.v1.MapPoints message (a full snapshot or the points of a delta).

    Raises ValueError when an array is missing, of the wrong shape, or fails MapPointSet's validation.
    """
    ids = _field(msg, "ids", None, ())
    n = int(ids.shape[0])
    if ids.size and not np.issubdtype(ids.dtype, np.integer):
        raise ValueError(f"MapPoints.ids must be integers, got {ids.dtype}")
    # the forgotten counts (fields 14, 15): both or none; none (an older publisher): the cumulative ratio
    present = [_present(msg, name) for name in ("visible_decayed", "found_decayed")]
    if present[0] != present[1]:
        raise ValueError("MapPoints.visible_decayed and found_decayed must be given together")
    dec = None
    if present[0]:
        dec = tuple(_field(msg, name, n, ()).astype(np.float64) for name in ("visible_decayed", "found_decayed"))
    return MapPointSet(
        ids=ids.astype(np.uint64),
        positions=_field(msg, "positions", n, (3,)),
        normals=_field(msg, "normals", n, (3,)),
        d_min=_field(msg, "min_distance", n, ()),
        d_max=_field(msg, "max_distance", n, ()),
        n_visible=_field(msg, "n_visible", n, ()).astype(np.int64) if n else np.zeros(0, np.int64),
        n_found=_field(msg, "n_found", n, ()).astype(np.int64) if n else np.zeros(0, np.int64),
        visible_decayed=dec[0] if dec else None,
        found_decayed=dec[1] if dec else None,
    )


def to_msg(points: MapPointSet, msg=None):
    """Fill (or create) a robot.slam.v1.MapPoints with the points' arrays in the message's dtypes.

    ids uint64, positions/normals/distances float32 (the contract's wire types), counts uint32, forgotten
    counts float32 (left unset when the points have none);
    `total` is set to the number of points; header, version and observations are left to the caller.
    """
    if msg is None:
        from robot.slam.v1 import slam_pb2

        msg = slam_pb2.MapPoints()
    codec.to_ndarray(points.ids.astype("<u8"), msg.ids)
    codec.to_ndarray(points.positions.astype("<f4"), msg.positions)
    codec.to_ndarray(points.normals.astype("<f4"), msg.normals)
    codec.to_ndarray(points.d_min.astype("<f4"), msg.min_distance)
    codec.to_ndarray(points.d_max.astype("<f4"), msg.max_distance)
    codec.to_ndarray(points.n_visible.astype("<u4"), msg.n_visible)
    codec.to_ndarray(points.n_found.astype("<u4"), msg.n_found)
    if points.has_decayed:
        codec.to_ndarray(points.visible_decayed.astype("<f4"), msg.visible_decayed)
        codec.to_ndarray(points.found_decayed.astype("<f4"), msg.found_decayed)
    msg.total = len(points)
    return msg
