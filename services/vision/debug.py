"""The debug image: a frame with every detection's outline, label and probability drawn on it."""

from __future__ import annotations

import cv2
import numpy as np

from replay.world import COLOURS as RGB_OF
from vision.core import FrameResult


def draw(rgb: np.ndarray, result: FrameResult, scale: int = 2) -> np.ndarray:
    """RGB (H*scale, W*scale, 3) uint8: outlines in the detected colour, label, probability and range; the
    frame's status when it gave no detections."""
    img = cv2.resize(rgb, (rgb.shape[1] * scale, rgb.shape[0] * scale), interpolation=cv2.INTER_NEAREST)
    for d in result.detections:
        col = tuple(int(v) for v in RGB_OF.get(d.colour, (255, 0, 255)))
        if len(d.contour):
            cv2.polylines(img, [(d.contour * scale).astype(np.int32).reshape(-1, 1, 2)], True, (255, 0, 255), 2)
        x, y, w, h = d.bbox
        text = f"{d.label} {d.probability:.2f} {d.range:.2f}m"
        org = (int(x * scale), max(int(y * scale) - 6, 12))
        cv2.putText(img, text, org, cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 3, cv2.LINE_AA)
        cv2.putText(img, text, org, cv2.FONT_HERSHEY_SIMPLEX, 0.45, col, 1, cv2.LINE_AA)
    status = result.status if result.status == "ok" else f"{result.status}: {result.reason}"
    if result.floor is not None and result.floor.refined:
        status += f"  floor h={result.floor.plane.h:.3f} m pitch={np.degrees(result.floor.plane.pitch):.1f} deg"
    cv2.putText(img, status, (6, img.shape[0] - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 3, cv2.LINE_AA)
    cv2.putText(img, status, (6, img.shape[0] - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
    return img
