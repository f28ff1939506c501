"""The picture behind GET /map.png: the mapper's grid (mapper.mapfile.render) with the path and the robot.

Pixel (col, row) of a picture at `scale` pixels per cell is at x = origin_x + col / scale * resolution,
y = origin_y + (height - row / scale) * resolution in `map` (row 0 is the largest y), as GET /map says.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from mapper import mapfile

LAYERS = ("occupancy", "thick", "cost")  # occupancy is the base picture; thick and cost shade it
PATH_BGR = (0, 160, 255)
ROBOT_BGR = (40, 40, 220)


def to_pixel(x: float, y: float, origin: tuple[float, float], resolution: float, height: int,
             scale: int) -> tuple[int, int]:
    col = (x - origin[0]) / resolution * scale
    row = (height - (y - origin[1]) / resolution) * scale
    return int(round(col)), int(round(row))


def render_png(layers: dict[str, np.ndarray], origin: tuple[float, float], resolution: float, thick_at: int,
               chosen: tuple[str, ...] = LAYERS, scale: int = 4, path: list[tuple[float, float]] = (),
               robot: tuple[float, float, float] | None = None, robot_radius: float = 0.115) -> bytes:
    """PNG bytes of the grid with the `chosen` layers, the path (polyline) and the robot (disc + heading)."""
    occ = layers["occupancy"]
    img = mapfile.render(occ, layers.get("thick") if "thick" in chosen else None,
                         layers.get("cost") if "cost" in chosen else None, thick_at or 7, scale=scale)
    img = np.ascontiguousarray(img)
    h = occ.shape[0]
    if len(path) >= 2:
        pts = np.array([to_pixel(x, y, origin, resolution, h, scale) for x, y in path], np.int32)
        cv2.polylines(img, [pts.reshape(-1, 1, 2)], False, PATH_BGR, max(1, scale // 2), cv2.LINE_AA)
    if robot is not None and all(map(math.isfinite, robot)):
        x, y, th = robot
        c = to_pixel(x, y, origin, resolution, h, scale)
        r = max(2, int(round(robot_radius / resolution * scale)))
        cv2.circle(img, c, r, ROBOT_BGR, max(1, scale // 2), cv2.LINE_AA)
        tip = to_pixel(x + math.cos(th) * robot_radius * 1.6, y + math.sin(th) * robot_radius * 1.6, origin,
                       resolution, h, scale)
        cv2.line(img, c, tip, ROBOT_BGR, max(1, scale // 2), cv2.LINE_AA)
    ok, buf = cv2.imencode(".png", img)
    if not ok:
        raise ValueError("PNG encoding failed")
    return buf.tobytes()
