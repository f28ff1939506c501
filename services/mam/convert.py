"""MapPoints message (robot.slam.v1) <-> MapPointSet, and NdArray <-> numpy.

The NdArray helpers will move to a shared place; they live here until then.
"""

from __future__ import annotations

import numpy as np

from mam.types import MapPointSet


def ndarray_to_numpy(arr) -> np.ndarray:
    """numpy array (a copy) from a robot.common.v1.NdArray {dtype: numpy dtype.str, shape, data: C-order bytes}."""
    try:
        dtype = np.dtype(arr.dtype)
    except TypeError as e:
        raise ValueError(f"NdArray has an unknown dtype {arr.dtype!r}") from e
    if dtype.hasobject or dtype.kind not in "biufc":
        raise ValueError(f"NdArray dtype {arr.dtype!r} is not a plain numeric type")
    shape = tuple(int(s) for s in arr.shape)
    count = int(np.prod(shape, dtype=np.int64)) if shape else 1
    if len(arr.data) != count * dtype.itemsize:
        raise ValueError(
            f"NdArray holds {len(arr.data)} bytes, shape {shape} of {dtype.str} needs {count * dtype.itemsize}"
        )
    return np.frombuffer(arr.data, dtype=dtype, count=count).reshape(shape).copy()


def numpy_to_ndarray(a: np.ndarray, out=None):
    """Fill (or create) a robot.common.v1.NdArray from a numpy array (C order, numpy's dtype.str)."""
    if out is None:
        from robot.common.v1 import common_pb2

        out = common_pb2.NdArray()
    a = np.ascontiguousarray(a)
    out.dtype = a.dtype.str
    del out.shape[:]
    out.shape.extend(int(s) for s in a.shape)
    out.data = a.tobytes(order="C")
    return out


def _field(msg, name: str, n: int | None, trailing: tuple[int, ...]) -> np.ndarray:
    arr = getattr(msg, name)
    if not arr.dtype and not arr.data and not len(arr.shape):
        if n in (None, 0):
            return np.zeros((0, *trailing))
        raise ValueError(f"MapPoints.{name} is missing")
    a = ndarray_to_numpy(arr)
    want = (a.shape[0] if n is None and a.ndim else n, *trailing)
    if a.shape != want:
        raise ValueError(f"MapPoints.{name} has shape {a.shape}, expected {want}")
    return a


def from_msg(msg) -> MapPointSet:
    """MapPointSet from a robot.slam.v1.MapPoints message (a full snapshot or the points of a delta).

    Raises ValueError when an array is missing, of the wrong shape, or fails MapPointSet's validation.
    """
    ids = _field(msg, "ids", None, ())
    n = int(ids.shape[0])
    if ids.size and not np.issubdtype(ids.dtype, np.integer):
        raise ValueError(f"MapPoints.ids must be integers, got {ids.dtype}")
    return MapPointSet(
        ids=ids.astype(np.uint64),
        positions=_field(msg, "positions", n, (3,)),
        normals=_field(msg, "normals", n, (3,)),
        d_min=_field(msg, "min_distance", n, ()),
        d_max=_field(msg, "max_distance", n, ()),
        n_visible=_field(msg, "n_visible", n, ()).astype(np.int64) if n else np.zeros(0, np.int64),
        n_found=_field(msg, "n_found", n, ()).astype(np.int64) if n else np.zeros(0, np.int64),
    )


def to_msg(points: MapPointSet, msg=None):
    """Fill (or create) a robot.slam.v1.MapPoints with the points' arrays in the message's dtypes.

    ids uint64, positions/normals/distances float32 (the contract's wire types), counts uint32;
    `total` is set to the number of points; header, version and observations are left to the caller.
    """
    if msg is None:
        from robot.slam.v1 import slam_pb2

        msg = slam_pb2.MapPoints()
    numpy_to_ndarray(points.ids.astype("<u8"), msg.ids)
    numpy_to_ndarray(points.positions.astype("<f4"), msg.positions)
    numpy_to_ndarray(points.normals.astype("<f4"), msg.normals)
    numpy_to_ndarray(points.d_min.astype("<f4"), msg.min_distance)
    numpy_to_ndarray(points.d_max.astype("<f4"), msg.max_distance)
    numpy_to_ndarray(points.n_visible.astype("<u4"), msg.n_visible)
    numpy_to_ndarray(points.n_found.astype("<u4"), msg.n_found)
    msg.total = len(points)
    return msg
