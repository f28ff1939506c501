"""Training the vision model from labelled pictures (`robotctl vision train DIR`), and the model file.

DIR holds a folder per label: `<colour>_<shape>` (`red_cube`, `orange_hollow_star`, `light_green_cylinder`)
or just `<colour>` for pictures that only teach colour. A picture is a colour image (`NAME.png` or `.jpg`,
from the robot's camera: the robot description's intrinsics, at any size with its aspect ratio), with
optionally beside it `NAME_depth.png` (16-bit depth in millimetres, 0 = no return, registered to colour)
and `NAME_mask.png` (non-zero on the labelled object's pixels). The colour model (report 6.3.3: Gaussians on
H and S per colour, 50 pictures per object in the report) is fitted on the mask's pixels, or without a mask
on the largest saturated blob of the picture. The shape model needs depth: the recognizer's own candidates
are measured on each picture and the one covering the mask (or, without a mask, the largest one of the
label's colour) gives that shape's descriptor.

The model file is JSON (a few kilobytes): the colour Gaussians and gates, the shape classes' Gaussians, and
what it was trained from. `python -m vision.simdata DIR` writes such a folder from the simulator.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from runtime.camera import CameraModel
from vision import shape as sh
from vision.colour import COLOURS, ColourModel, to_hsv, train_colour_model
from vision.core import Frame, Measured, Recognizer, VisionConfig, VisionModel

MODEL_FORMAT = "robotstack-vision-model"
MODEL_VERSION = 1
IMAGE_EXTS = (".png", ".jpg", ".jpeg")
DEFAULT_MODEL = Path(__file__).resolve().parent / "models" / "sim.json"


class TrainingError(ValueError):
    """The training folder cannot give a model; the message says why."""


class ModelError(ValueError):
    """A model file is missing or invalid."""


@dataclass
class Picture:
    label: str
    colour: str
    shape: str | None
    rgb: np.ndarray
    depth: np.ndarray | None = None  # [m], 0 = no return
    mask: np.ndarray | None = None
    path: str = ""
    tilt: float = 0.0


def parse_label(name: str) -> tuple[str, str | None]:
    """(colour, shape or None) of a folder name; TrainingError if it starts with no known colour."""
    for c in sorted(COLOURS, key=len, reverse=True):
        if name == c:
            return c, None
        if name.startswith(c + "_") and len(name) > len(c) + 1:
            return c, name[len(c) + 1:]
    raise TrainingError(f"folder {name!r}: a label is <colour> or <colour>_<shape>, colours: {', '.join(COLOURS)}")


def load_pictures(root: Path) -> list[Picture]:
    """Every picture under root/<label>/; TrainingError naming the file for anything unreadable."""
    root = Path(root)
    if not root.is_dir():
        raise TrainingError(f"{root} is not a folder")
    out = []
    for d in sorted(p for p in root.iterdir() if p.is_dir()):
        colour, shape = parse_label(d.name)
        for f in sorted(d.iterdir()):
            if f.suffix.lower() not in IMAGE_EXTS or f.stem.endswith(("_depth", "_mask")):
                continue
            bgr = cv2.imread(str(f), cv2.IMREAD_COLOR)
            if bgr is None:
                raise TrainingError(f"{f}: not a readable image")
            pic = Picture(d.name, colour, shape, cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), path=str(f))
            dp = f.with_name(f.stem + "_depth.png")
            if dp.exists():
                raw = cv2.imread(str(dp), cv2.IMREAD_UNCHANGED)
                if raw is None or raw.dtype != np.uint16 or raw.shape != bgr.shape[:2]:
                    raise TrainingError(f"{dp}: depth must be a 16-bit PNG in mm of the colour image's size")
                pic.depth = raw.astype(np.float32) / 1000.0
            mp = f.with_name(f.stem + "_mask.png")
            if mp.exists():
                raw = cv2.imread(str(mp), cv2.IMREAD_GRAYSCALE)
                if raw is None or raw.shape != bgr.shape[:2]:
                    raise TrainingError(f"{mp}: mask must be an image of the colour image's size")
                pic.mask = raw > 0
            out.append(pic)
    if not out:
        raise TrainingError(f"{root}: no pictures (expected {root}/<label>/NAME.png)")
    return out


def save_picture(folder: Path, name: str, rgb: np.ndarray, depth_m: np.ndarray | None = None,
                 mask: np.ndarray | None = None) -> None:
    """Write a picture in the training layout (NAME.png, NAME_depth.png in mm, NAME_mask.png)."""
    folder.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(folder / f"{name}.png"), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    if depth_m is not None:
        mm = np.clip(np.round(depth_m * 1000.0), 0, 65535).astype(np.uint16)
        cv2.imwrite(str(folder / f"{name}_depth.png"), mm)
    if mask is not None:
        cv2.imwrite(str(folder / f"{name}_mask.png"), mask.astype(np.uint8) * 255)


def object_pixels(pic: Picture, s_min: int = 60, v_min: int = 40) -> np.ndarray:
    """(N, 3) HSV pixels of the labelled object: the mask eroded by a pixel, or the largest saturated blob."""
    hsv = to_hsv(pic.rgb)
    if pic.mask is not None:
        m = cv2.erode(pic.mask.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
        if m.sum() < 10:
            m = pic.mask
        return hsv[m]
    sat = ((hsv[..., 1] >= s_min) & (hsv[..., 2] >= v_min)).astype(np.uint8)
    n, lab, st, _ = cv2.connectedComponentsWithStats(sat, connectivity=8)
    if n <= 1:
        return np.zeros((0, 3), np.uint8)
    i = 1 + int(np.argmax(st[1:, cv2.CC_STAT_AREA]))
    return hsv[lab == i]


def _cand_mask(m: Measured, shape: tuple[int, int]) -> np.ndarray:
    full = np.zeros(shape, bool)
    h, w = m.cand.mask.shape
    full[m.cand.y0:m.cand.y0 + h, m.cand.x0:m.cand.x0 + w] = m.cand.mask
    return full


def match_candidate(pic: Picture, measured: list[Measured]) -> Measured | None:
    """The candidate of the labelled object: best overlap with the mask (IoU >= 0.3), else the largest of its colour."""
    if not measured:
        return None
    if pic.mask is not None:
        best, best_iou = None, 0.3
        for m in measured:
            cm = _cand_mask(m, pic.mask.shape)
            iou = float((cm & pic.mask).sum()) / max(float((cm | pic.mask).sum()), 1.0)
            if iou >= best_iou:
                best, best_iou = m, iou
        return best
    mine = [m for m in measured if max(m.colour_probabilities, key=m.colour_probabilities.get) == pic.colour]
    return max(mine, key=lambda m: m.pixels) if mine else None


@dataclass
class TrainingReport:
    pictures: int = 0
    colour_pixels: dict[str, int] = field(default_factory=dict)
    shape_samples: dict[str, int] = field(default_factory=dict)
    unmatched: int = 0
    colour_accuracy: float = float("nan")  # of the candidates' colour vote, on the training pictures
    shape_accuracy_holdout: float = float("nan")  # shape of held-out pictures (a model fitted without them)
    label_accuracy_holdout: float = float("nan")

    def to_dict(self) -> dict:
        return {k: (round(v, 4) if isinstance(v, float) and math.isfinite(v) else v) for k, v in self.__dict__.items()}


def train(pictures: list[Picture], camera: CameraModel, config: VisionConfig | None = None, holdout: float = 0.2,
          seed: int = 0, progress=None) -> tuple[VisionModel, TrainingReport]:
    """Fit the colour model, measure every picture with depth, fit the shape model; report held-out accuracy."""
    rep = TrainingReport(pictures=len(pictures))
    samples: dict[str, list[np.ndarray]] = {}
    for p in pictures:
        px = object_pixels(p)
        if len(px):
            samples.setdefault(p.colour, []).append(px)
    missing = [c for c, v in samples.items() if sum(len(x) for x in v) < 10]
    if not samples or missing:
        raise TrainingError(f"too few object pixels for {missing or 'any colour'}")
    colour = train_colour_model(samples)
    rep.colour_pixels = {c: colour.colours[c].pixels for c in colour.names}
    rec = Recognizer(VisionModel(colour, None), config, np.random.default_rng(seed))
    X, labels, pic_colours, votes = [], [], [], []
    z_tops: dict[str, list[float]] = {}
    shaped = [p for p in pictures if p.shape is not None and p.depth is not None]
    for i, p in enumerate(shaped):
        cam = camera.scaled(p.rgb.shape[1], p.rgb.shape[0]) if (camera.width, camera.height) != \
            (p.rgb.shape[1], p.rgb.shape[0]) else camera
        _, measured = rec.measure(Frame(p.rgb, p.depth, cam, p.tilt))
        m = match_candidate(p, measured)
        if progress is not None and (i + 1) % 100 == 0:
            progress(i + 1, len(shaped))
        if m is None:
            rep.unmatched += 1
            continue
        X.append(m.features)
        labels.append(p.shape)
        pic_colours.append(p.colour)
        votes.append(max(m.colour_probabilities, key=m.colour_probabilities.get))
        z = m.features[sh.INDEX["z_top"]] if math.isfinite(m.features[sh.INDEX["z_top"]]) else m.z_sparse
        if math.isfinite(z):
            z_tops.setdefault(p.shape, []).append(float(z))
    if not X:
        raise TrainingError("no picture with depth gave a candidate: the shape model needs labelled RGB-D pictures "
                            "(NAME.png with NAME_depth.png)")
    X = np.array(X)
    counts = {s: labels.count(s) for s in sorted(set(labels))}
    few = [s for s, n in counts.items() if n < 5]
    if few:
        raise TrainingError(f"too few measured pictures for shapes {few} (at least 5 each)")
    rep.shape_samples = counts
    rep.colour_accuracy = float(np.mean([a == b for a, b in zip(votes, pic_colours, strict=True)]))
    hollow = {s: s.startswith("hollow_") for s in counts}
    zt = {s: float(np.median(z_tops[s])) if s in z_tops else float("nan") for s in counts}
    if holdout > 0:
        rng = np.random.default_rng(seed)
        test = rng.random(len(X)) < holdout
        if test.any() and (~test).sum() > 0 and all(labels.count(s) >= 5 for s in counts):
            tr_labels = [lab for lab, t in zip(labels, test, strict=True) if not t]
            if set(tr_labels) == set(counts):
                m0 = sh.fit_shape_model(X[~test], tr_labels, hollow, zt)
                pred = [max(pr, key=pr.get) for pr in (m0.probabilities(x) for x in X[test])]
                truth = [lab for lab, t in zip(labels, test, strict=True) if t]
                ok = np.array([a == b for a, b in zip(pred, truth, strict=True)])
                rep.shape_accuracy_holdout = float(ok.mean())
                col_ok = np.array([v == c for v, c, t in zip(votes, pic_colours, test, strict=True) if t])
                rep.label_accuracy_holdout = float((ok & col_ok).mean())
    shape_model = sh.fit_shape_model(X, labels, hollow, zt)
    meta = {"pictures": len(pictures), "shape_samples": counts,
            "image_size": [int(shaped[0].rgb.shape[1]), int(shaped[0].rgb.shape[0])] if shaped else None}
    return VisionModel(colour, shape_model, meta), rep


def model_to_dict(model: VisionModel) -> dict:
    return {"format": MODEL_FORMAT, "version": MODEL_VERSION, "colour": model.colour.to_dict(),
            "shape": model.shape.to_dict() if model.shape is not None else None, "meta": model.meta}


def save_model(model: VisionModel, path: Path) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(model_to_dict(model), indent=1) + "\n")


def load_model(path: Path | str) -> VisionModel:
    """Read a model file; ModelError with the reason for a missing, foreign or stale file."""
    path = Path(path)
    try:
        d = json.loads(path.read_text())
    except FileNotFoundError:
        raise ModelError(f"no vision model at {path} (train one: robotctl vision train DIR --out {path})") from None
    except (OSError, json.JSONDecodeError) as e:
        raise ModelError(f"{path}: not a vision model ({e})") from None
    if not isinstance(d, dict) or d.get("format") != MODEL_FORMAT:
        raise ModelError(f"{path}: not a vision model (format {d.get('format') if isinstance(d, dict) else None!r})")
    if d.get("version") != MODEL_VERSION:
        raise ModelError(f"{path}: model version {d.get('version')}, this code reads {MODEL_VERSION}; retrain")
    try:
        colour = ColourModel.from_dict(d["colour"])
        shape = sh.ShapeModel.from_dict(d["shape"]) if d.get("shape") else None
    except (KeyError, TypeError, ValueError) as e:
        raise ModelError(f"{path}: invalid model: {e}") from None
    if shape is None:
        raise ModelError(f"{path}: the model has no shape part (train it on pictures with depth)")
    return VisionModel(colour, shape, d.get("meta", {}))
