"""Textures for the simulator, referenced by name from world files.

Three families:

- photographs bundled with scikit-image (offline): astronaut, coffee, chelsea, rocket, brick, grass,
  gravel, camera; or any image file (`{kind: image, path: relative/to/world.png}`);
- procedural, seeded: `noise` (multi-octave value noise), `checker`, `poster` (random shapes and
  blobs, feature-rich);
- plain paint: one colour, featureless (shading comes only from the world's lights).

A texture is an RGB uint8 tile and its physical size (tile_w, tile_h) [m]; faces repeat it.
Built-in names: the photo names, `paint_<colour>`, `floor_yellow`, `floor_grey`, `noise`, `checker`,
`poster_<seed>` (e.g. poster_1).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

PHOTOS = ("astronaut", "coffee", "chelsea", "rocket", "brick", "grass", "gravel", "camera")

PAINTS: dict[str, tuple[int, int, int]] = {
    "white": (225, 222, 215),
    "grey": (150, 150, 150),
    "beige": (210, 195, 165),
    "blue": (120, 150, 195),
    "green": (140, 180, 140),
    "dark": (70, 70, 75),
}

KINDS = ("photo", "image", "paint", "noise", "checker", "poster")


@dataclass(frozen=True)
class Texture:
    """RGB uint8 tile (h, w, 3) covering tile_w x tile_h metres; `featureless` for plain paint."""

    image: np.ndarray
    tile_w: float
    tile_h: float
    featureless: bool = False


def builtin_names() -> list[str]:
    return [*PHOTOS, *(f"paint_{k}" for k in PAINTS), "floor_yellow", "floor_grey", "noise", "checker", "poster_1"]


def is_builtin(name: str) -> bool:
    if name in PHOTOS or name in ("floor_yellow", "floor_grey", "noise", "checker"):
        return True
    if name.startswith("paint_") and name[6:] in PAINTS:
        return True
    return name.startswith("poster_") and name[7:].isdigit()


def builtin_spec(name: str) -> dict[str, Any]:
    if name in PHOTOS:
        return {"kind": "photo", "image": name}
    if name.startswith("paint_"):
        return {"kind": "paint", "colour": list(PAINTS[name[6:]])}
    if name == "floor_yellow":
        # the report's yellow floor: low-contrast, fine noise so FAST finds (almost) nothing on it
        return {"kind": "noise", "colour": [215, 185, 60], "contrast": 0.035, "scale": 0.03, "seed": 11, "tile": [2.0, 2.0]}
    if name == "floor_grey":
        return {"kind": "noise", "colour": [130, 128, 125], "contrast": 0.035, "scale": 0.03, "seed": 12, "tile": [2.0, 2.0]}
    if name == "noise":
        return {"kind": "noise", "colour": [140, 120, 100], "contrast": 0.5, "scale": 0.03, "seed": 1}
    if name == "checker":
        return {"kind": "checker", "colours": [[30, 30, 30], [230, 230, 230]], "square": 0.1}
    if name.startswith("poster_"):
        return {"kind": "poster", "seed": int(name[7:])}
    raise KeyError(name)


def _num_list(v: Any, n: int, what: str) -> list[float]:
    if not isinstance(v, list | tuple) or len(v) != n or not all(isinstance(x, int | float) and not isinstance(x, bool) for x in v):
        raise ValueError(f"{what} must be a list of {n} numbers")
    return [float(x) for x in v]


def validate_spec(spec: dict[str, Any], base: Path) -> dict[str, Any]:
    """Check a texture definition from a world file; resolves `path` against `base`. Raises ValueError."""
    spec = dict(spec)
    kind = spec.get("kind")
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {', '.join(KINDS)}, got {kind!r}")
    allowed = {"kind", "tile"} | {
        "photo": {"image"}, "image": {"path"}, "paint": {"colour"}, "noise": {"colour", "contrast", "scale", "seed"},
        "checker": {"colours", "square"}, "poster": {"seed"},
    }[kind]
    extra = set(spec) - allowed
    if extra:
        raise ValueError(f"unknown field {sorted(extra)[0]!r} for kind {kind} (allowed: {', '.join(sorted(allowed))})")
    if "tile" in spec:
        t = _num_list(spec["tile"], 2, "tile")
        if min(t) <= 0:
            raise ValueError("tile sizes must be > 0 [m]")
    if kind == "photo" and spec.get("image") not in PHOTOS:
        raise ValueError(f"image must be one of {', '.join(PHOTOS)}")
    if kind == "image":
        p = Path(str(spec.get("path", "")))
        p = p if p.is_absolute() else base / p
        if not p.is_file():
            raise ValueError(f"image file {p} not found")
        spec["path"] = str(p)
    if kind in ("paint", "noise") and "colour" in spec:
        c = _num_list(spec["colour"], 3, "colour")
        if not all(0 <= x <= 255 for x in c):
            raise ValueError("colour values must be in 0..255")
    if kind == "paint" and "colour" not in spec:
        raise ValueError("paint needs `colour: [r, g, b]`")
    for k in ("contrast", "scale", "square"):
        if k in spec and (not isinstance(spec[k], int | float) or spec[k] <= 0):
            raise ValueError(f"{k} must be a number > 0")
    return spec


def _value_noise(rng: np.random.Generator, h: int, w: int, cell_px: float) -> np.ndarray:
    """Multi-octave value noise in [-1, 1], float32 (h, w), feature size ~ cell_px pixels, tileable."""
    import cv2

    out = np.zeros((h, w), np.float32)
    amp, total = 1.0, 0.0
    c = max(cell_px, 1.0)
    for _ in range(4):
        gh, gw = max(int(round(h / c)), 1), max(int(round(w / c)), 1)
        g = rng.uniform(-1, 1, (gh, gw)).astype(np.float32)
        g = np.pad(g, ((0, 1), (0, 1)), mode="wrap")  # tileable
        big = cv2.resize(g, (w + int(np.ceil(w / gw)), h + int(np.ceil(h / gh))), interpolation=cv2.INTER_CUBIC)
        out += amp * big[:h, :w]
        total += amp
        amp *= 0.5
        c /= 2
        if c < 1:
            break
    return out / total


def _poster(seed: int, h: int = 384, w: int = 512) -> np.ndarray:
    """A feature-rich synthetic poster: coloured rectangles, circles, lines and text on a light ground."""
    import cv2

    rng = np.random.default_rng(seed)
    img = np.full((h, w, 3), 235, np.uint8)
    for _ in range(40):
        col = tuple(int(c) for c in rng.integers(0, 255, 3))
        k = rng.integers(0, 4)
        x, y = int(rng.integers(0, w)), int(rng.integers(0, h))
        s = int(rng.integers(10, 90))
        if k == 0:
            cv2.rectangle(img, (x, y), (x + s, y + int(rng.integers(10, 90))), col, -1)
        elif k == 1:
            cv2.circle(img, (x, y), s // 2, col, -1)
        elif k == 2:
            cv2.line(img, (x, y), (int(rng.integers(0, w)), int(rng.integers(0, h))), col, int(rng.integers(2, 8)))
        else:
            pts = rng.integers(0, [w, h], (5, 2)).astype(np.int32)
            cv2.fillPoly(img, [pts], col)
    for i in range(6):
        txt = "".join(chr(int(c)) for c in rng.integers(65, 91, 8))
        cv2.putText(img, txt, (int(rng.integers(0, w - 200)), 40 + i * 60), cv2.FONT_HERSHEY_SIMPLEX, 1.2,
                    (20, 20, 20), 3, cv2.LINE_AA)
    return img


@lru_cache(maxsize=64)
def _photo(name: str) -> np.ndarray:
    import skimage.data as sd

    img = getattr(sd, name)()
    if img.ndim == 2:
        img = np.repeat(img[:, :, None], 3, axis=2)
    return np.ascontiguousarray(img[:, :, :3]).astype(np.uint8)


def make_texture(spec: dict[str, Any]) -> Texture:
    """Build a texture from a validated spec (see validate_spec / builtin_spec)."""
    import cv2

    kind = spec["kind"]
    tile = spec.get("tile")
    if kind in ("photo", "image"):
        if kind == "photo":
            img = _photo(spec["image"])
        else:
            raw = cv2.imread(spec["path"], cv2.IMREAD_COLOR)
            if raw is None:
                raise ValueError(f"cannot read image {spec['path']}")
            img = cv2.cvtColor(raw, cv2.COLOR_BGR2RGB)
        h, w = img.shape[:2]
        tw, th = (tile if tile else (1.0, h / w))
        return Texture(img, float(tw), float(th))
    if kind == "paint":
        c = np.array(spec["colour"], np.float32)
        img = np.broadcast_to(c.astype(np.uint8), (4, 4, 3)).copy()
        tw, th = tile if tile else (1.0, 1.0)
        return Texture(img, float(tw), float(th), featureless=True)
    if kind == "noise":
        tw, th = tile if tile else (1.0, 1.0)
        px_per_m = 256
        h, w = int(th * px_per_m), int(tw * px_per_m)
        rng = np.random.default_rng(int(spec.get("seed", 0)))
        n = _value_noise(rng, h, w, float(spec.get("scale", 0.05)) * px_per_m)
        c = np.array(spec.get("colour", [128, 128, 128]), np.float32)
        img = c[None, None, :] * (1.0 + float(spec.get("contrast", 0.3)) * n[:, :, None])
        return Texture(np.clip(img, 0, 255).astype(np.uint8), float(tw), float(th))
    if kind == "checker":
        sq = float(spec.get("square", 0.1))
        cols = spec.get("colours", [[30, 30, 30], [230, 230, 230]])
        px = 32
        img = np.empty((2 * px, 2 * px, 3), np.uint8)
        img[:px, :px] = img[px:, px:] = cols[0]
        img[:px, px:] = img[px:, :px] = cols[1]
        return Texture(img, 2 * sq, 2 * sq)
    if kind == "poster":
        img = _poster(int(spec.get("seed", 0)))
        tw, th = tile if tile else (1.0, 0.75)
        return Texture(img, float(tw), float(th))
    raise ValueError(f"unknown texture kind {kind!r}")


def texture_for(name: str, world_textures: dict[str, dict[str, Any]]) -> Texture:
    """Resolve a texture name: the world's own definitions first, then built-ins."""
    spec = world_textures[name] if name in world_textures else builtin_spec(name)
    return make_texture(spec)
