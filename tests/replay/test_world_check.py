"""The world check: in both paper worlds the distance-optimal route loses visual tracking near the
corner because of what the camera sees, and a feature-aware route does not.

320 x 240 frames (the stack's resolution; `python -m replay.world_check` gives the 640 x 480 figures),
poses every 0.1 m / 5 deg (downsampled from 5 cm / 3 deg to keep this test short); ORB 1000 features,
ratio-test matches between consecutive frames.
"""

import math

import cv2
import pytest

from replay.world_check import check_world

cv2.setNumThreads(1)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper_env1", "paper_env2"])
def test_shortest_route_loses_tracking_and_feature_aware_route_does_not(name):
    r = check_world(name, width=320, step=0.1, turn_step=math.radians(5), seed=0)
    s, f = r["shortest"], r["feature_aware"]
    print(name, r)
    # the shortest route: fewer than 30 matches (ORB-SLAM2's loss rule), close to the corner
    assert s["min_matches"] < 30
    assert s["min_matches_corner_dist_m"] < 1.0
    assert s["frames_below_30_matches"] >= 2
    # the feature-aware route keeps plenty in view all the way
    assert f["min_matches"] > 60
    assert f["frames_below_30_matches"] == 0
    # and it is a detour: longer than the shortest route
    assert f["length_m"] > r["shortest_length_m"]


@pytest.mark.slow
def test_the_loss_comes_from_the_plain_wall():
    """Control: paint the wall the robot faces at the turn with a photo texture instead, and the
    shortest route keeps its matches near the corner. Nothing else about the world changes."""
    from replay.world import WORLDS_DIR, parse_world

    text = (WORLDS_DIR / "paper_env1.yaml").read_text()
    plain = "texture: paint_beige}     # outer wall: FEATURELESS"
    assert plain in text
    w = parse_world(text.replace(plain, "texture: wall_gravel}"), "paper_env1_textured.yaml")
    near = check_world("paper_env1", width=320, step=0.1, turn_step=math.radians(5), world=w,
                       routes=("shortest",), within_m=1.5)
    plain_run = check_world("paper_env1", width=320, step=0.1, turn_step=math.radians(5),
                            routes=("shortest",), within_m=1.5)
    print(near["shortest"], plain_run["shortest"])
    assert plain_run["shortest"]["min_matches"] < 30
    assert near["shortest"]["min_matches"] > 60
