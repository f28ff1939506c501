"""Camera extrinsic calibration (report 6.1): height, pitch and roll from the floor, the sheet as a check.

Pure. The floor is the main plane of the depth (report: "extract the main plane, corresponding to the
floor"): a RANSAC plane over the points of one or more frames, among planes whose normal is within
`max_tilt` of the current description's (so a wall is never taken for the floor), refined by least squares.
Its normal n (optical frame, pointing up) gives the pitch (eq. 14, phi = acos |n_y| for zero roll; in
general pitch = asin(-n_z), roll = atan2(-n_x, -n_y)) and its distance the camera's height. The floor
cannot show the yaw nor the x, y of the camera on the base: they are kept.

The report's calibration sheet then checks the result: a rectangle of known size laid on the floor at a
known place in base_link; its four corners are found on the colour image (the outline of the bright, pale
quadrilateral, corners refined to sub-pixel; the report used a FAST detector), its centre (where the
diagonals cross) is taken from the depth, and eq. (17), t = p^R - R p^C, gives the camera's position from that one known point. The check
reports how far t lies from the floor's answer (height) and from the description (x, y), and the sheet's
size as measured against its true size.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from runtime.camera import CameraModel
from runtime.robot import PoseRPY
from vision.floor import FloorConfig, FloorFit, fit_floor, mount_matrix, mount_rpy, plane_from_mount

CALIBRATION_FLOOR = FloorConfig(band=0.25, band_per_m=0.15, max_range=2.0, inlier_tol=0.006,
                                max_tilt=math.radians(20.0), max_height_change=0.15, min_points=500,
                                iterations=400, stride=2, score_points=4000)


class CalibrationError(ValueError):
    """The frames cannot calibrate the camera; the message says why."""


@dataclass(frozen=True)
class SheetCheck:
    found: bool
    message: str
    corners_px: np.ndarray | None = None  # (4, 2)
    centre_camera: np.ndarray | None = None  # p^C [m]
    t_base_camera: np.ndarray | None = None  # eq. (17) [m]
    height_error: float = float("nan")  # t_z minus the floor's height [m]
    xy_error: float = float("nan")  # |t_xy - description's x, y| [m]
    size_measured: tuple[float, float] = (float("nan"), float("nan"))  # [m], longer side first


@dataclass(frozen=True)
class Calibration:
    pose_base: PoseRPY  # the new mount (height, pitch, roll from the floor; x, y, yaw kept)
    previous: PoseRPY
    floor: FloorFit
    frames: int
    sheet: SheetCheck | None = None

    def to_dict(self) -> dict:
        p, q = self.pose_base, self.previous
        out = {"height_m": round(p.z, 4), "pitch_rad": round(p.pitch, 5), "roll_rad": round(p.roll, 5),
               "pitch_deg": round(math.degrees(p.pitch), 3), "roll_deg": round(math.degrees(p.roll), 3),
               "previous": {"height_m": q.z, "pitch_rad": q.pitch, "roll_rad": q.roll},
               "floor_inliers": self.floor.inliers, "floor_rms_m": round(self.floor.rms, 5), "frames": self.frames}
        if self.sheet is not None:
            s = self.sheet
            out["sheet"] = {"found": s.found, "message": s.message}
            if s.found:
                out["sheet"].update({"t_base_camera_m": [round(float(v), 4) for v in s.t_base_camera],
                                     "height_error_m": round(s.height_error, 4), "xy_error_m": round(s.xy_error, 4),
                                     "size_m": [round(v, 4) for v in s.size_measured]})
        return out


def calibrate(depths: list[np.ndarray], camera: CameraModel, rng: np.random.Generator,
              rgb: np.ndarray | None = None, sheet_size: tuple[float, float] | None = None,
              sheet_at: tuple[float, float] | None = None) -> Calibration:
    """Height, pitch and roll of the camera from depth frames [m] (0 = no return) of a robot standing on a
    flat floor; `camera` carries the intrinsics and the current mount. With `rgb`, `sheet_size` (width,
    length [m]) and `sheet_at` (its centre in base_link [m]) the sheet method checks the result."""
    if not depths:
        raise CalibrationError("no depth frames")
    pts = []
    for d in depths:
        if d.shape != (camera.height, camera.width):
            raise CalibrationError(f"depth is {d.shape[1]}x{d.shape[0]}, the camera {camera.width}x{camera.height}")
        pts.append(camera.backproject(d))
    P = np.concatenate(pts, axis=0)  # stacked frames: more points of the same floor
    if np.isfinite(P[..., 2]).mean() < 0.05:
        raise CalibrationError("the frames have (almost) no depth")
    prior = plane_from_mount(camera.T_base_camera)
    fit = fit_floor(P, prior, rng, CALIBRATION_FLOOR)
    if not fit.refined:
        raise CalibrationError(f"no floor plane within {math.degrees(CALIBRATION_FLOOR.max_tilt):.0f} deg of the "
                               f"described mount ({fit.candidates} candidate points, {fit.inliers} on a plane): "
                               "is the floor in view?")
    prev = mount_rpy(camera.T_base_camera)
    plane = fit.plane
    new = PoseRPY(x=prev.x, y=prev.y, z=plane.h, roll=plane.roll, pitch=plane.pitch, yaw=prev.yaw)
    check = None
    if rgb is not None and sheet_size is not None and sheet_at is not None:
        check = sheet_check(rgb, depths[-1], camera, mount_matrix(new), sheet_size, sheet_at)
    return Calibration(new, prev, fit, len(depths), check)


def find_sheet(rgb: np.ndarray, min_area: int = 200) -> np.ndarray | None:
    """The four corners (4, 2) [px] of the largest bright, pale quadrilateral of the image, or None."""
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV_FULL)
    v = hsv[..., 2].astype(np.int32)
    thr = max(160, int(np.percentile(v, 90)) - 10)
    mask = ((hsv[..., 1] < 50) & (v >= thr)).astype(np.uint8)
    mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    cs, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    best = None
    H, W = mask.shape
    for c in sorted(cs, key=cv2.contourArea, reverse=True)[:5]:
        if cv2.contourArea(c) < min_area:
            break
        x, y, w, h = cv2.boundingRect(c)
        if x <= 0 or y <= 0 or x + w >= W or y + h >= H:
            continue  # cut by the border (or the pale room above the walls): not a whole sheet
        approx = cv2.approxPolyDP(c, 0.03 * cv2.arcLength(c, True), True)
        if len(approx) == 4 and cv2.isContourConvex(approx):
            best = approx.reshape(4, 2).astype(np.float32)
            break
    if best is None:
        return None
    grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 0.01)
    return cv2.cornerSubPix(grey, best.reshape(-1, 1, 2), (3, 3), (-1, -1), crit).reshape(4, 2)


def sheet_check(rgb: np.ndarray, depth: np.ndarray, camera: CameraModel, T_base_camera: np.ndarray,
                sheet_size: tuple[float, float], sheet_at: tuple[float, float]) -> SheetCheck:
    """Report 6.1, eq. (17): the camera's position from the sheet's centre, against the floor's answer."""
    corners = find_sheet(rgb)
    if corners is None:
        return SheetCheck(False, "no calibration sheet (a bright, pale rectangle on the floor) in view")
    # the centre of a rectangle seen in perspective: where its diagonals cross (not the corners' mean)
    a, b, c, d = (np.append(p, 1.0) for p in corners.astype(np.float64))
    x = np.cross(np.cross(a, c), np.cross(b, d))
    centre_px = x[:2] / x[2] if abs(x[2]) > 1e-9 else corners.mean(axis=0)
    u, v = (int(round(x)) for x in centre_px)
    win = depth[max(v - 2, 0):v + 3, max(u - 2, 0):u + 3]
    z = win[win > 0]
    if len(z) == 0:
        return SheetCheck(False, "no depth at the sheet's centre", corners)
    zc = float(np.median(z))
    pc = np.array([(centre_px[0] - camera.cx) / camera.fx * zc, (centre_px[1] - camera.cy) / camera.fy * zc, zc])
    R = T_base_camera[:3, :3]
    p_r = np.array([sheet_at[0], sheet_at[1], 0.0])
    t = p_r - R @ pc  # eq. (17)
    # the sheet's corners on the floor plane (from the new mount) give its size
    from vision.shape import pixels_to_plane

    xy = pixels_to_plane(corners.astype(np.float64), camera.K(), T_base_camera, 0.0)
    sides = [float(np.hypot(*(xy[(i + 1) % 4] - xy[i]))) for i in range(4)]
    a, b = 0.5 * (sides[0] + sides[2]), 0.5 * (sides[1] + sides[3])
    size = (max(a, b), min(a, b))
    want = (max(sheet_size), min(sheet_size))
    if not all(abs(m - w) < 0.3 * w for m, w in zip(size, want, strict=True)):
        return SheetCheck(False, f"a pale quadrilateral of {size[0]:.3f} x {size[1]:.3f} m is not the "
                          f"{want[0]:.3f} x {want[1]:.3f} m sheet", corners)
    return SheetCheck(True, "sheet found", corners, pc, t, float(t[2] - T_base_camera[2, 3]),
                      float(np.hypot(t[0] - T_base_camera[0, 3], t[1] - T_base_camera[1, 3])), size)


_FIELD = re.compile(r"^(?P<indent>\s+)(?P<key>x|y|z|roll|pitch|yaw):\s*(?P<val>[^#\s]+)(?P<rest>\s*(#.*)?)$")


def write_pose_base(path: Path, pose: PoseRPY) -> str:
    """Write camera.pose_base's z, pitch and roll into a robot description YAML, keeping its comments and
    layout; returns the new text. CalibrationError when the file has no camera.pose_base block."""
    text = Path(path).read_text()
    lines = text.splitlines(keepends=True)
    in_camera = in_pose = False
    pose_indent = None
    done = set()
    values = {"z": pose.z, "pitch": pose.pitch, "roll": pose.roll}
    for i, line in enumerate(lines):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        indent = len(line) - len(line.lstrip())
        if indent == 0:
            in_camera = stripped.startswith("camera:")
            in_pose = False
            continue
        if in_camera and stripped.startswith("pose_base:"):
            in_pose, pose_indent = True, indent
            continue
        if in_pose:
            if indent <= pose_indent:
                in_pose = False
                continue
            m = _FIELD.match(line.rstrip("\n"))
            if m and m.group("key") in values:
                k = m.group("key")
                digits = 4 if k == "z" else 5
                lines[i] = f"{m.group('indent')}{k}: {values[k]:.{digits}f}{m.group('rest')}\n"
                done.add(k)
    missing = set(values) - done
    if missing:
        raise CalibrationError(f"{path}: camera.pose_base has no line for {', '.join(sorted(missing))}")
    new = "".join(lines)
    Path(path).write_text(new)
    return new
