"""Camera extrinsic calibration: the simulated mount changed by a few degrees is recovered from the floor."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys

import cv2
import numpy as np
import pytest
from vision_helpers import CAM, capture, world

from runtime.robot import DEFAULT_ROBOT_YAML, PoseRPY, load_robot
from vision.calibration import CalibrationError, calibrate, find_sheet, write_pose_base
from vision.floor import mount_matrix, mount_rpy
from vision.shape import plane_homography

DESCRIBED = mount_rpy(CAM.T_base_camera)
TRUE = PoseRPY(x=DESCRIBED.x, y=DESCRIBED.y, z=DESCRIBED.z + 0.012, roll=math.radians(1.5),
               pitch=DESCRIBED.pitch + math.radians(3.0), yaw=DESCRIBED.yaw)
SHEET, SHEET_AT = (0.21, 0.297), (0.75, 0.05)


def with_sheet(rgb: np.ndarray, T_true: np.ndarray) -> np.ndarray:
    """A sheet of paper on the floor (zero thickness: depth unchanged), drawn through the true mount."""
    w, l_ = SHEET
    c = np.array([[SHEET_AT[0] - l_ / 2, SHEET_AT[1] - w / 2], [SHEET_AT[0] + l_ / 2, SHEET_AT[1] - w / 2],
                  [SHEET_AT[0] + l_ / 2, SHEET_AT[1] + w / 2], [SHEET_AT[0] - l_ / 2, SHEET_AT[1] + w / 2]])
    H = plane_homography(CAM.K(), T_true, 0.0)
    p = np.column_stack([c, np.ones(4)]) @ H.T
    px = p[:, :2] / p[:, 2:]
    out = rgb.copy()
    cv2.fillPoly(out, [np.round(px * 16).astype(np.int32)], (232, 230, 226), cv2.LINE_AA, 4)
    return out


@pytest.fixture(scope="module")
def frames():
    T_true = mount_matrix(TRUE)
    w = world([], floor="floor_grey", wall_at=2.5)
    shots = [capture(w, seed=i, T_base_camera=T_true) for i in range(3)]
    return T_true, [d for _, d in shots], with_sheet(shots[-1][0], T_true)


def test_height_pitch_and_roll_are_recovered_from_the_floor(frames):
    T_true, depths, rgb = frames
    cal = calibrate(depths, CAM, np.random.default_rng(0), rgb, SHEET, SHEET_AT)
    p = cal.pose_base
    assert abs(p.pitch - TRUE.pitch) < math.radians(0.15), math.degrees(p.pitch - TRUE.pitch)
    assert abs(p.roll - TRUE.roll) < math.radians(0.15), math.degrees(p.roll - TRUE.roll)
    assert abs(p.z - TRUE.z) < 0.003
    assert (p.x, p.y, p.yaw) == (DESCRIBED.x, DESCRIBED.y, DESCRIBED.yaw)  # the floor cannot see them
    assert cal.previous == DESCRIBED and cal.frames == 3
    # the sheet check (report eq. 17) agrees: the camera's position from one known floor point
    s = cal.sheet
    assert s.found, s.message
    assert abs(s.height_error) < 0.01 and s.xy_error < 0.015
    assert s.size_measured == pytest.approx((0.297, 0.21), abs=0.01)


def test_no_floor_in_view_is_an_error():
    w = world([], wall_at=0.45)
    _, d = capture(w)
    with pytest.raises(CalibrationError, match="floor"):
        calibrate([d], CAM, np.random.default_rng(0))
    with pytest.raises(CalibrationError, match="no depth"):
        calibrate([np.zeros_like(d)], CAM, np.random.default_rng(0))


def test_no_sheet_is_reported_not_invented(frames):
    _, depths, _ = frames
    rgb, _ = capture(world([], floor="floor_grey", wall_at=2.5))
    cal = calibrate(depths, CAM, np.random.default_rng(0), rgb, SHEET, SHEET_AT)
    assert not cal.sheet.found and "no calibration sheet" in cal.sheet.message
    assert find_sheet(rgb) is None


def test_the_robot_description_keeps_its_comments(tmp_path):
    p = tmp_path / "robot.yaml"
    shutil.copy(DEFAULT_ROBOT_YAML, p)
    before = p.read_text()
    write_pose_base(p, TRUE)
    after = p.read_text()
    r = load_robot(p)
    assert r.camera.pose_base.z == pytest.approx(TRUE.z, abs=1e-4)
    assert r.camera.pose_base.pitch == pytest.approx(TRUE.pitch, abs=1e-5)
    assert r.camera.pose_base.roll == pytest.approx(TRUE.roll, abs=1e-5)
    assert r.camera.pose_base.x == DESCRIBED.x and r.drive == load_robot(DEFAULT_ROBOT_YAML).drive
    comments = [ln for ln in before.splitlines() if ln.strip().startswith("#")]
    assert comments == [ln for ln in after.splitlines() if ln.strip().startswith("#")]
    assert "# rad, positive = looking down" in after  # the pitch line's own comment
    assert len(before.splitlines()) == len(after.splitlines())


def test_robotctl_calibrate_camera_from_files(frames, tmp_path):
    T_true, depths, rgb = frames
    robot = tmp_path / "robot.yaml"
    shutil.copy(DEFAULT_ROBOT_YAML, robot)
    files = []
    for i, d in enumerate(depths):
        f = tmp_path / f"d{i}.png"
        cv2.imwrite(str(f), np.round(d * 1000).astype(np.uint16))
        files.append(str(f))
    cv2.imwrite(str(tmp_path / "rgb.png"), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    r = subprocess.run([sys.executable, "-m", "robotctl", "calibrate", "camera", "--robot", str(robot), "--depth",
                        *files, "--rgb", str(tmp_path / "rgb.png"), "--sheet", "0.21,0.297", "--sheet-at", "0.75,0.05",
                        "--json"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["written"] and out["sheet"]["found"]
    assert abs(out["pitch_rad"] - TRUE.pitch) < math.radians(0.15)
    assert load_robot(robot).camera.pose_base.pitch == pytest.approx(out["pitch_rad"], abs=1e-5)
    bad = subprocess.run([sys.executable, "-m", "robotctl", "calibrate", "camera", "--robot", str(robot), "--depth",
                          str(tmp_path / "rgb.png")], capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "not a 16-bit depth PNG" in bad.stderr
