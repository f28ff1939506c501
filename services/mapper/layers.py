"""The thick and cost layers (report 5.3.2 and 5.3.3), computed on a window of the grid.

Thick (report 5.3.2): a cell's value is the weighted count of raw-map occupied cells whose centres lie
within `radius` (0.11 m) of its centre; it is an obstacle at `threshold` (7) or more and free again
below. A raw-occupied cell weighs its evidence, at most `cap` (7): a cell OctoMap holds occupied
weighs `cap` (OctoMap has already filtered the depth; one such cell makes its whole 0.11 m disc thick,
like seven IR hits in the report, so walls bulk out by about half the robot's width), an IR or
depth-slice cell weighs its net hit count (hits minus misses). With cap = 1 and every weight 1 the
value is literally "the number of raw occupied cells within 0.11 m".

Cost (report 5.3.3), model "report": a potential field of the thick obstacles,
    cost = min(252, base + gain * sum over thick obstacles o with 0 < d(o) <= R of ((R - d) / R) ** exponent)
(R = 0.20 m, exponent 1.5: non-linear, so cells between two walls do not all get the same value); 254
(lethal) on thick obstacles and on raw-occupied cells. Model "nav2": nav2's inflation layer on the same
thick obstacles: 254 on an obstacle, 253 within `inscribed_radius` of one, else
floor(252 * exp(-k * (d - inscribed_radius))) for d <= R, and `base` beyond (never below base).
Distances are between cell centres [m]. Values are uint8 0..254.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import cv2
import numpy as np
from scipy import ndimage

LETHAL = 254
INSCRIBED = 253
MAX_FREE_COST = 252


@dataclass(frozen=True)
class ThickConfig:
    radius: float = 0.11  # m
    threshold: int = 7  # obstacle at >= threshold
    cap: int = 7  # most a raw-occupied cell weighs

    def __post_init__(self) -> None:
        if not (math.isfinite(self.radius) and self.radius >= 0):
            raise ValueError(f"ThickConfig.radius must be >= 0 m, got {self.radius!r}")
        if not 1 <= self.threshold <= 254:
            raise ValueError(f"ThickConfig.threshold must be in 1..254, got {self.threshold!r}")
        if not 1 <= self.cap <= 127:
            raise ValueError(f"ThickConfig.cap must be in 1..127, got {self.cap!r}")


@dataclass(frozen=True)
class CostConfig:
    model: Literal["report", "nav2"] = "report"
    radius: float = 0.20  # m, R
    exponent: float = 1.5
    base: int = 1  # cost of a cell far from obstacles
    gain: float = 30.0  # report model: cost per unit of the summed potential
    nav2_scaling: float = 3.0  # nav2's cost_scaling_factor k [1/m]
    nav2_inscribed_radius: float = 0.0  # m; the thick layer already inflates by about the robot's half width

    def __post_init__(self) -> None:
        if self.model not in ("report", "nav2"):
            raise ValueError(f"CostConfig.model must be 'report' or 'nav2', got {self.model!r}")
        if not (math.isfinite(self.radius) and self.radius >= 0):
            raise ValueError(f"CostConfig.radius must be >= 0 m, got {self.radius!r}")
        if not (math.isfinite(self.exponent) and self.exponent > 0):
            raise ValueError(f"CostConfig.exponent must be > 0, got {self.exponent!r}")
        if not 0 <= self.base <= MAX_FREE_COST:
            raise ValueError(f"CostConfig.base must be in 0..{MAX_FREE_COST}, got {self.base!r}")
        if not (math.isfinite(self.gain) and self.gain >= 0):
            raise ValueError(f"CostConfig.gain must be >= 0, got {self.gain!r}")
        if not (math.isfinite(self.nav2_scaling) and self.nav2_scaling >= 0):
            raise ValueError(f"CostConfig.nav2_scaling must be >= 0, got {self.nav2_scaling!r}")
        if not (math.isfinite(self.nav2_inscribed_radius) and self.nav2_inscribed_radius >= 0):
            raise ValueError("CostConfig.nav2_inscribed_radius must be >= 0 m")


def disc_offsets(radius: float, resolution: float) -> int:
    """Half-size in cells of the square that holds every cell centre within `radius` [m]."""
    return int(math.floor(radius / resolution + 1e-9))


def disc_kernel(radius: float, resolution: float) -> np.ndarray:
    """(2h+1, 2h+1) float32: 1 where the cell centre lies within `radius` of the middle cell's centre."""
    h = disc_offsets(radius, resolution)
    d = np.hypot(*np.meshgrid(np.arange(-h, h + 1), np.arange(-h, h + 1))) * resolution
    return (d <= radius + 1e-9).astype(np.float32)


def potential_kernel(radius: float, exponent: float, resolution: float) -> np.ndarray:
    """((R - d) / R) ** exponent for 0 < d <= R, 0 elsewhere (the obstacle's own cell is lethal anyway)."""
    h = disc_offsets(radius, resolution)
    d = np.hypot(*np.meshgrid(np.arange(-h, h + 1), np.arange(-h, h + 1))) * resolution
    k = np.where((d > 0) & (d <= radius + 1e-9), np.clip((radius - d) / radius, 0.0, 1.0) ** exponent, 0.0)
    return k.astype(np.float32)


def _correlate(a: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    """Sum of `a` under the kernel centred on each cell, zero outside (float32)."""
    return cv2.filter2D(a.astype(np.float32), cv2.CV_32F, kernel, borderType=cv2.BORDER_CONSTANT)


def thick_layer(weights: np.ndarray, config: ThickConfig, resolution: float) -> np.ndarray:
    """Thick values (uint8, clipped to 254) from per-cell weights (0 where not raw-occupied)."""
    w = np.minimum(weights, config.cap)
    s = _correlate(w, disc_kernel(config.radius, resolution))
    return np.clip(np.rint(s), 0, 254).astype(np.uint8)


def cost_layer(thick_obstacle: np.ndarray, raw_occupied: np.ndarray, config: CostConfig,
               resolution: float) -> np.ndarray:
    """Cost (uint8 0..254) from the thick obstacles (bool) and the raw-occupied cells (bool)."""
    if config.model == "report":
        pot = _correlate(thick_obstacle.astype(np.float32), potential_kernel(config.radius, config.exponent, resolution))
        cost = np.minimum(MAX_FREE_COST, np.floor(config.base + config.gain * pot + 1e-4)).astype(np.uint8)
    else:
        if thick_obstacle.any():
            d = ndimage.distance_transform_edt(~thick_obstacle) * resolution
        else:
            d = np.full(thick_obstacle.shape, np.inf)
        r_in = config.nav2_inscribed_radius
        with np.errstate(over="ignore", invalid="ignore"):
            infl = np.floor(MAX_FREE_COST * np.exp(-config.nav2_scaling * (d - r_in)) + 1e-9)
        cost = np.where(d <= config.radius + 1e-9, np.minimum(infl, MAX_FREE_COST), config.base)
        cost = np.maximum(cost, config.base)
        cost = np.where(d <= r_in + 1e-9, INSCRIBED, cost).astype(np.uint8)
    cost[thick_obstacle | raw_occupied] = LETHAL
    return cost
