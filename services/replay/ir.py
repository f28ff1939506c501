"""Sharp IR range sensors for the simulator: calibration tables, beam ray casting, voltage noise, ADC.

Tables come from `deploy/ir/<model>.csv` (header `distance_cm,voltage_v`; see deploy/ir/README.md).
Each sensor's beam is a single ray in the floor plane at the sensor's height, from its pose in
base_link (x forward, y left, yaw counter-clockwise); walls are infinitely high, objects are seen
only where they reach the beam's height (a ball's cross-section there). The output is the table's
voltage at the first hit, linearly interpolated, or the table's far value when nothing is hit
within the table's last distance; then Gaussian noise, relative plus absolute.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from replay.geometry import Obstacles, point_segment_distances, ray_distances
from runtime.irtable import CSV_HEADER, IR_TABLE_DIR, IrTableError, read_ir_table  # noqa: F401 (re-exported)
from runtime.robot import IrSensor

ADC_MAX = 1023  # 10-bit converter
ADC_VREF = 5.0  # [V]


@dataclass(frozen=True)
class IrTable:
    """Typical output voltage [V] vs distance [m] of one sensor model, distances strictly increasing."""

    model: str
    distance: np.ndarray  # (K,) [m]
    voltage: np.ndarray  # (K,) [V]

    @classmethod
    def load(cls, path: str | os.PathLike[str], model: str | None = None) -> IrTable:
        """Read a `distance_cm,voltage_v` CSV (header row required, no comments)."""
        path = Path(path)
        d_m, v = read_ir_table(path)
        d_cm = [x * 100.0 for x in d_m]
        d = np.asarray(d_m)
        vv = np.asarray(v)
        if len(d) < 2:
            raise IrTableError(f"{path}: need at least 2 rows")
        if np.any(np.diff(d) <= 0):
            raise IrTableError(f"{path}: distances must be strictly increasing")
        if np.any(vv < 0) or np.any(vv > ADC_VREF):
            raise IrTableError(f"{path}: voltages must lie in [0, {ADC_VREF}] V")
        k = int(np.argmax(vv))
        if np.any(np.diff(vv[k:]) >= 0):
            raise IrTableError(f"{path}: voltage must fall strictly from the peak ({d_cm[k]} cm) to the last row")
        return cls(model or path.stem, d, vv)

    @classmethod
    def for_model(cls, model: str, folder: str | os.PathLike[str] = IR_TABLE_DIR) -> IrTable:
        """The shipped table of `model` (e.g. "GP2D120")."""
        return cls.load(Path(folder) / f"{model}.csv", model)

    @property
    def peak_distance(self) -> float:
        """Distance [m] of the largest output: below it the curve rises and a reading is ambiguous."""
        return float(self.distance[int(np.argmax(self.voltage))])

    @property
    def far_distance(self) -> float:
        """Last distance in the table [m]; beyond it the sensor outputs `far_voltage`."""
        return float(self.distance[-1])

    @property
    def far_voltage(self) -> float:
        return float(self.voltage[-1])

    def voltage_at(self, distance: float | np.ndarray) -> np.ndarray:
        """Typical voltage [V] at distance [m] (linear interpolation; inf or beyond the table: far value)."""
        d = np.asarray(distance, dtype=float)
        return np.interp(d, self.distance, self.voltage, left=self.voltage[0], right=self.far_voltage)

    def distance_at(self, voltage: float | np.ndarray) -> np.ndarray:
        """Distance [m] for a voltage [V] on the falling branch (peak onward), clamped to its ends."""
        k = int(np.argmax(self.voltage))
        v = self.voltage[k:][::-1]  # increasing
        d = self.distance[k:][::-1]
        return np.interp(np.asarray(voltage, dtype=float), v, d)


@dataclass(frozen=True)
class IrNoise:
    """Output noise: sigma = relative * V + absolute [V], drawn independently per reading."""

    relative: float = 0.015
    absolute: float = 0.004  # [V]


def adc_from_voltage(voltage: np.ndarray, vref: float = ADC_VREF, adc_max: int = ADC_MAX) -> np.ndarray:
    """10-bit ADC codes: round(V / vref * 1023), clipped to 0..1023 (int64 array)."""
    code = np.rint(np.asarray(voltage, dtype=float) / vref * adc_max)
    return np.clip(code, 0, adc_max).astype(np.int64)


def voltage_from_adc(code: np.ndarray, vref: float = ADC_VREF, adc_max: int = ADC_MAX) -> np.ndarray:
    """Inverse of `adc_from_voltage` [V]."""
    return np.asarray(code, dtype=float) * vref / adc_max


def beam_obstacles(walls: Sequence[np.ndarray], objects: Sequence, beam_height: float | None,
                   include_hollow: bool = True) -> Obstacles:
    """Obstacles a beam (or, with beam_height None, the robot's footprint) meets in the floor plane.

    walls: closed polygons (K, 2) [m], labelled "wall:<i>", infinitely high for the beam.
    objects: replay.world.WorldObject-like (id, kind, size, x, y, theta, hollow), labelled
    "object:<id>"; at beam height h [m] an object lower than h is skipped and a ball (diameter
    `size`, resting on the floor) is cut to its circular section at h.
    """
    from replay.world import object_outline

    polys: list[np.ndarray] = [np.asarray(w, dtype=float) for w in walls]
    labels = [f"wall:{i}" for i in range(len(polys))]
    for o in objects:
        if o.hollow and not include_hollow:
            continue
        size = float(o.size)
        if beam_height is not None:
            if size <= beam_height:
                continue
            if o.kind == "ball":
                r = 0.5 * size
                size = 2.0 * math.sqrt(max(r * r - (beam_height - r) ** 2, 0.0))
        polys.append(object_outline(o.kind, size, o.x, o.y, o.theta, 32))
        labels.append(f"object:{o.id}")
    return Obstacles(polys, labels)


class IrArray:
    """The robot's IR sensors, in the order of the robot description.

    sensors: runtime.robot.IrSensor list (pose in base_link [m, rad], model); walls/objects as in
    `beam_obstacles`; tables by model name (default: the shipped CSVs).
    """

    def __init__(self, sensors: Sequence[IrSensor], walls: Sequence[np.ndarray], objects: Sequence = (),
                 tables: dict[str, IrTable] | None = None, noise: IrNoise = IrNoise(), include_hollow: bool = True):
        tables = dict(tables or {})
        for s in sensors:
            if s.model not in tables:
                tables[s.model] = IrTable.for_model(s.model)
        self.sensors = list(sensors)
        self.tables = tables
        self.noise = noise
        self.names = [s.name for s in self.sensors]
        self._offset = np.array([[s.x, s.y] for s in self.sensors], dtype=float).reshape(-1, 2)
        self._yaw = np.array([s.yaw for s in self.sensors], dtype=float)
        self._far = np.array([tables[s.model].far_distance for s in self.sensors])
        # one edge set for all beams: the walls, then the objects' sections at each beam height,
        # with a (sensors, edges) mask of which beam can hit which edge
        walls_only = beam_obstacles(walls, (), None)
        parts = [(walls_only, np.ones(len(self.sensors), dtype=bool))]
        for h in sorted({s.z for s in self.sensors}):
            objs = beam_obstacles((), objects, h, include_hollow)
            parts.append((objs, np.array([s.z == h for s in self.sensors])))
        self._a = np.concatenate([p.edge_a for p, _ in parts])
        self._b = np.concatenate([p.edge_b for p, _ in parts])
        self._visible = np.concatenate([np.repeat(m[:, None], len(p.edge_a), axis=1) for p, m in parts], axis=1)
        self._all_visible = bool(self._visible.all())
        # broad phase: the edges within reach of the beams from a reference position, refreshed
        # when the robot has moved `window` [m] away from it
        self._reach = float(np.max(np.hypot(self._offset[:, 0], self._offset[:, 1]) + self._far)) if len(self) else 0.0
        self.window = 0.25
        self._ref: tuple[float, float] | None = None
        self._local: tuple = (np.zeros(0),) * 4 + (None,)
        # all tables on one axis, table k shifted by k * 1000 m, so one np.interp serves every sensor
        models = sorted({s.model for s in self.sensors})
        self._xp = np.concatenate([tables[m].distance + 1000.0 * k for k, m in enumerate(models)]) if models else np.zeros(1)
        self._fp = np.concatenate([tables[m].voltage for m in models]) if models else np.zeros(1)
        self._shift = np.array([1000.0 * models.index(s.model) for s in self.sensors])
        self._lo = np.array([tables[s.model].distance[0] for s in self.sensors])

    def __len__(self) -> int:
        return len(self.sensors)

    def ranges(self, x: float, y: float, theta: float) -> np.ndarray:
        """True distance [m] along each beam to the first surface; inf beyond the table's far end.

        (x, y, theta): pose of base_link in the world [m, m, rad].
        """
        c, s = math.cos(theta), math.sin(theta)
        origins = self._offset @ np.array([[c, s], [-s, c]]) + (x, y)
        if self._ref is None or math.hypot(x - self._ref[0], y - self._ref[1]) > self.window:
            self._select(x, y)
        ax, ay, ex, ey, visible = self._local
        if len(ax) == 0:
            return np.full(len(self.sensors), np.inf)
        return ray_distances(origins, theta + self._yaw, ax, ay, ex, ey, self._far, visible)[0]

    def _select(self, x: float, y: float) -> None:
        """Keep the edges closer to (x, y) than the beams' reach plus the window."""
        self._ref = (x, y)
        if len(self._a) == 0:
            return
        m = point_segment_distances(np.array([x, y]), self._a, self._b) < self._reach + self.window
        a, e = self._a[m], self._b[m] - self._a[m]
        vis = self._visible[:, m]
        self._local = (a[:, 0].copy(), a[:, 1].copy(), e[:, 0].copy(), e[:, 1].copy(), None if vis.all() else vis)

    def typical_voltages(self, ranges: np.ndarray) -> np.ndarray:
        """Noise-free table voltages [V] for true ranges [m] (inf: far value)."""
        d = np.minimum(np.maximum(ranges, self._lo), self._far)  # inf -> the far end
        return np.interp(d + self._shift, self._xp, self._fp)

    def voltages(self, ranges: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Measured voltages [V]: table value plus N(0, (relative * V + absolute)^2), clipped to [0, 5] V."""
        v = self.typical_voltages(ranges)
        n = self.noise
        if n.relative > 0 or n.absolute > 0:
            v = v + (n.relative * v + n.absolute) * rng.standard_normal(len(v))
        return np.clip(v, 0.0, ADC_VREF)
