"""Colour: the report's Bayes colour model (section 6.3.3), Gaussians on hue and saturation per colour.

Pixels are converted to HSV with OpenCV's full-range hue (`COLOR_RGB2HSV_FULL`: H, S, V all 0..255, hue
wrapping at 256). Each colour c has independent Gaussians on H (circular) and S: mu_h, sigma_h, mu_s,
sigma_s, 4 numbers per colour (7 colours: 28 parameters, as in the report). A pixel is classified by Bayes'
rule with equal priors; it is a *candidate* of colour c only when it lies within `gate` standard deviations
of c on both channels and is neither too dark nor too pale: those are the HSV thresholds per colour, derived
from the trained Gaussians. The classification is one look-up table over (H, S), so a frame costs one
fancy-index.

A "floor" class (the floor's own H, S Gaussians, estimated online from pixels the depth says are floor) takes
part in the classification: a pixel that looks more like the floor than like any object colour is not a
candidate. This is what keeps a yellow floor out of the yellow objects.

The probability of a colour for an object mask is the report's eq. (26): p(z^c = c | o) = N_c / N_T, the
share of the mask's pixels classified as c (smoothed so that no colour gets exactly 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

#: the report's 7 colours, in a fixed order (class index = position + 1; 0 = none)
COLOURS: tuple[str, ...] = ("red", "green", "blue", "yellow", "purple", "orange", "light_green")
NONE = 0
HUE_RANGE = 256  # OpenCV's full-range hue


@dataclass(frozen=True)
class ColourGaussian:
    """Gaussians on hue (circular, 0..256) and saturation (0..255) of one colour."""

    mu_h: float
    sigma_h: float
    mu_s: float
    sigma_s: float
    pixels: int = 0  # training pixels behind the estimate

    def __post_init__(self) -> None:
        for name in ("mu_h", "sigma_h", "mu_s", "sigma_s"):
            v = getattr(self, name)
            if not math.isfinite(v):
                raise ValueError(f"ColourGaussian.{name} must be finite, got {v}")
        if self.sigma_h <= 0 or self.sigma_s <= 0:
            raise ValueError(f"ColourGaussian sigmas must be > 0, got {self.sigma_h}, {self.sigma_s}")


def hue_diff(h: np.ndarray | float, mu: float) -> np.ndarray:
    """Signed circular difference h - mu in (-128, 128]."""
    return (np.asarray(h, np.float64) - mu + HUE_RANGE / 2) % HUE_RANGE - HUE_RANGE / 2


def fit_gaussian(h: np.ndarray, s: np.ndarray, min_sigma_h: float = 1.5, min_sigma_s: float = 3.0) -> ColourGaussian:
    """Maximum-likelihood Gaussians of training pixels (circular mean for hue); sigmas floored."""
    h = np.asarray(h, np.float64).ravel()
    s = np.asarray(s, np.float64).ravel()
    if h.size < 10:
        raise ValueError(f"too few pixels to fit a colour ({h.size})")
    ang = h * (2 * math.pi / HUE_RANGE)
    mu_h = (math.atan2(float(np.sin(ang).mean()), float(np.cos(ang).mean())) * HUE_RANGE / (2 * math.pi)) % HUE_RANGE
    sd_h = float(np.sqrt(np.mean(hue_diff(h, mu_h) ** 2)))
    return ColourGaussian(mu_h, max(sd_h, min_sigma_h), float(s.mean()), max(float(s.std()), min_sigma_s), int(h.size))


@dataclass(frozen=True)
class ColourModel:
    """The trained colour model: one ColourGaussian per colour (any subset of COLOURS), plus the gates."""

    colours: dict[str, ColourGaussian]
    gate: float = 3.5  # candidate if within gate sigmas on H and on S
    v_min: int = 40  # darker pixels have no reliable hue
    s_min: int = 60  # paler pixels (walls, white, grey) are never candidates

    def __post_init__(self) -> None:
        unknown = set(self.colours) - set(COLOURS)
        if unknown:
            raise ValueError(f"unknown colours {sorted(unknown)} (known: {', '.join(COLOURS)})")
        if not self.colours:
            raise ValueError("a colour model needs at least one colour")

    @property
    def names(self) -> list[str]:
        """Colours of the model in class order."""
        return [c for c in COLOURS if c in self.colours]

    def to_dict(self) -> dict:
        return {"gate": self.gate, "v_min": self.v_min, "s_min": self.s_min,
                "colours": {c: {"mu_h": round(g.mu_h, 3), "sigma_h": round(g.sigma_h, 3), "mu_s": round(g.mu_s, 3),
                                "sigma_s": round(g.sigma_s, 3), "pixels": g.pixels} for c, g in self.colours.items()}}

    @classmethod
    def from_dict(cls, d: dict) -> ColourModel:
        cols = {c: ColourGaussian(float(v["mu_h"]), float(v["sigma_h"]), float(v["mu_s"]), float(v["sigma_s"]),
                                  int(v.get("pixels", 0))) for c, v in d["colours"].items()}
        return cls(cols, float(d.get("gate", 3.5)), int(d.get("v_min", 40)), int(d.get("s_min", 60)))


def to_hsv(rgb: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 RGB -> HSV uint8 with full-range hue (0..255)."""
    return cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV_FULL)


@dataclass
class PixelClassifier:
    """Per-pixel Bayes classification through a (H, S) look-up table.

    `lut[h, s]` is the class index (1 + position in `names`) of a candidate, 0 for none; `best[h, s]` the
    most likely colour whatever the gates (for the N_c / N_T vote inside a mask). The floor class, when
    set, wins pixels it explains better than every colour (they become 0 in both tables).
    """

    model: ColourModel
    floor: ColourGaussian | None = None
    lut: np.ndarray = field(init=False, repr=False)
    best: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.names = self.model.names
        h = np.arange(HUE_RANGE, dtype=np.float64)[:, None]
        s = np.arange(256, dtype=np.float64)[None, :]
        ll, dist = [], []
        for c in self.names:
            g = self.model.colours[c]
            zh = hue_diff(h, g.mu_h) / g.sigma_h
            zs = (s - g.mu_s) / g.sigma_s
            ll.append(-0.5 * (zh ** 2 + zs ** 2) - math.log(g.sigma_h * g.sigma_s))
            dist.append(np.maximum(np.abs(zh), np.abs(zs)))
        L = np.stack(ll)  # (C, 256, 256)
        k = np.argmax(L, axis=0)
        self._lmax = np.take_along_axis(L, k[None], 0)[0]
        self._best_obj = (k + 1).astype(np.uint8)
        within = np.take_along_axis(np.stack(dist), k[None], 0)[0] <= self.model.gate
        lut = self._best_obj.copy()
        lut[~within] = NONE
        lut[:, : self.model.s_min] = NONE
        self._lut_obj = lut
        self._h, self._s = h, s
        self.rebuild(self.floor)

    def rebuild(self, floor: ColourGaussian | None) -> None:
        """Recompute the tables for the floor's colour (None: no floor class)."""
        self.floor = floor
        if floor is None:
            self.lut, self.best = self._lut_obj, self._best_obj
            return
        zh = hue_diff(self._h, floor.mu_h) / floor.sigma_h
        zs = (self._s - floor.mu_s) / floor.sigma_s
        lf = -0.5 * (zh ** 2 + zs ** 2) - math.log(floor.sigma_h * floor.sigma_s)
        floor_wins = lf >= self._lmax
        self.lut = np.where(floor_wins, np.uint8(NONE), self._lut_obj)
        self.best = np.where(floor_wins, np.uint8(NONE), self._best_obj)

    def classify(self, hsv: np.ndarray) -> np.ndarray:
        """(H, W) uint8 candidate class per pixel (0 = none); dark pixels are none."""
        cls = self.lut[hsv[..., 0], hsv[..., 1]]
        cls[hsv[..., 2] < self.model.v_min] = NONE
        return cls

    def vote(self, hsv_pixels: np.ndarray, alpha: float = 0.5) -> dict[str, float]:
        """Report eq. (26): p(colour) = N_c / N_T over an object's pixels (N, 3), smoothed by `alpha`."""
        n = len(self.names)
        if len(hsv_pixels) == 0:
            return {c: 1.0 / n for c in self.names}
        b = self.best[hsv_pixels[:, 0], hsv_pixels[:, 1]].astype(np.int64)
        b[hsv_pixels[:, 2] < self.model.v_min] = NONE
        counts = np.bincount(b, minlength=n + 1)[1:].astype(np.float64)
        # N_T: every pixel of the mask, those of no colour included (they lower every colour's share)
        p = (counts + alpha) / (len(b) + n * alpha)
        p /= p.sum()
        return {c: float(v) for c, v in zip(self.names, p, strict=True)}


def train_colour_model(samples: dict[str, list[np.ndarray]], **gates) -> ColourModel:
    """Fit a ColourModel from labelled HSV pixels: colour name -> list of (N, 3) uint8 HSV arrays."""
    cols = {}
    for c, parts in samples.items():
        px = np.concatenate([p.reshape(-1, 3) for p in parts]) if parts else np.zeros((0, 3), np.uint8)
        px = px[px[:, 2] >= gates.get("v_min", 40)]
        cols[c] = fit_gaussian(px[:, 0], px[:, 1])
    return ColourModel(cols, **gates)
