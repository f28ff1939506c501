"""Tracker parameters (ORB-SLAM2's defaults where it has one), validated on construction."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields


@dataclass(frozen=True)
class VslamConfig:
    """What the tracker does, and how strictly. Distances in metres, pixel values at 640x480 (scaled with the image).

    n_features, scale_factor, n_levels: ORB over the pyramid (1000, 1.2, 8 as ORB-SLAM).
    fast_threshold_min: FAST threshold of the detector (ORB-SLAM's minThFAST, 7).
    grid_cell_px: cell of the feature distribution at level 0 (30 px, as ORB-SLAM's extractor), scaled per level.
    lost_threshold: tracking is LOST with fewer associated map points (inliers after pose optimisation) than this (30).
    init_min_points: features with depth needed to start a map (500 as ORB-SLAM; scaled by image area).
    depth_min, depth_max: valid depth [m]; th_depth: "close" points for the keyframe test [m] (ORB-SLAM: 40 * baseline).
    baseline: virtual stereo baseline of the RGB-D residual u_r = u - fx * baseline / z [m] (0.075, as ORB-SLAM's settings).
    th_high, nn_ratio: descriptor distance limit and ratio test of the searches (100, 0.8 as ORB-SLAM).
    motion_window_px: search radius around the predicted position for the last frame's points (7 px for RGB-D).
    local_window: th of the local-map search (1; 3 right after a relocalisation).
    max_local_keyframes: size of the local map in keyframes (80 in ORB-SLAM; fewer keep Python fast).
    keyframe_max_frames: a keyframe at least this often (frames; ORB-SLAM: the camera rate).
    ref_ratio: new keyframe when the inliers fall below this fraction of the reference keyframe's tracked points (0.75).
    keyframe_min_inliers: no keyframe from a frame with fewer inliers (ORB-SLAM: more than 15). Raising it (75) keeps
        loose poses at the edge of a featureless view out of the map, but made the maze loop lose tracking: kept at 16.
    keyframe_peak: the keyframe test's reference count is at least this times the most inliers a frame has had
        since the last keyframe (0: ORB-SLAM's count alone, the reference keyframe's points seen by 2 keyframes).
        Without local mapping's fusion a new keyframe's own points keep one observation until the next keyframe,
        so in an in-place turn into unseen space that count was the few old points (153 of a 944-point keyframe
        in paper_env2) and the next keyframe came only when the inliers fell below 100 (tracked close points).
        1 keeps a turn's count above about half (twice the keyframes). Off: ORB-SLAM's count alone makes keyframes
        late everywhere, so the associated count is a saw-tooth (up to ~575 right after a keyframe, half that
        before the next one) that the MAM cannot follow (bench-mam-validation's full model: 11.0 % of the mean
        count with 0, 9.3 % with 1), but 1 doubles the map and the time per frame (bench-vslam, ours: 15-25 ms
        -> 23-43 ms median under load; ATE 0.012-0.056 -> 0.010-0.034 m): off.
    keyframe_drop: a frame whose inliers fall under this fraction of the last frame's makes a keyframe (0: off; not
        ORB-SLAM's rule). Turning onto a view the map does not hold, the count can collapse within two frames,
        faster than the keyframe test's reference follows it (paper_env1 seed 7, a look-back near the corner:
        399 -> 327 -> 257 -> 117 -> 23 = LOST, no keyframe since the 104 of four frames before); a keyframe at 117
        makes the untracked features with depth points while the next frame still overlaps this one.
    ratio_forget: forgetting factor of each map point's second pair of counts (Map.vis_decay, found_decay): each
        time the point is predicted visible both are multiplied by it, then 1 is added to visible and, if the point
        was found, to found (1: the cumulative counts again). The MAM weighs a point by their ratio: the cumulative
        ratio (ORB-SLAM's GetFoundRatio) is not stationary, old points are found far less often than their lifetime
        ratio says and fresh ones more often (services/mam/README.md); bench-mam-validation's full model, MAE of
        the mean count: 11.0 % cumulative, 8.9 % with 0.95 (offline replay; 0.9: 9.6 %). Bookkeeping only: tracking
        does not use it. In (0, 1].
    cull_min_ratio, cull_min_obs: map-point culling (found / visible < 0.25, or fewer than 3 keyframes two keyframes on).
    cull_keep_found: a point tracking has found in at least this many frames is not culled for having one keyframe
        (0: ORB-SLAM's rule alone). Without local mapping's fusion a point gets a second keyframe only when a
        keyframe's own frame matches it; in a turn the keyframes come after the view has moved on, and ORB-SLAM's
        rule erased points found in 10 or more frames (276 of 635 at one keyframe of paper_env1 seed 1): seen
        views the MAM then predicts empty. 3 doubled the map and brought paper_env1 seed 1 to the goal, but the
        paper_env2 detour (320 px, no odometry) lost 253 frames (0 with 0): such a point is left out of local BA
        (one observation) and keeps its keyframe's drift. Off until that is solved and benched.
    ba_window, ba_fixed_max, ba_iterations: local BA over the newest keyframe and up to ba_window - 1 covisible
        ones (free), the other keyframes observing their points (fixed, at most ba_fixed_max), that many iterations.
    max_time_gap: a larger gap between frames [s] drops the motion model (the prior widens the search).
    reloc_min_inliers: inliers a relocalisation needs after the local-map check (ORB-SLAM: 50; 100 here: a pose
        held by a few dozen points at the edge of the view is loose, and the map points the next keyframe makes from it).
    reloc_min_found_ratio: without odometry, a relocalisation also needs this fraction of the covisible map points
        predicted in view found (a repeated poster alone does not relocalise).
    reloc_max_dist, reloc_max_angle: with odometry, a relocalised pose must lie this close to the dead-reckoned one
        [m] + 5 % of the distance driven while lost, [rad].
    recover_below: a frame whose predicted pose finds fewer than this times lost_threshold inliers is tried again
        from the last pose with wide windows and by descriptor matching and PnP (ORB-SLAM's TrackReferenceKeyFrame);
        so is one with fewer than recover_drop times the last frame's (a wrong prediction finds a few dozen points
        near a wrong pose rather than none), and one without a prior (after a relocalisation or a time gap).
    reloc_max_speed, reloc_max_turn_rate: without odometry, a relocalised pose must lie within reloc_max_dist +
        reloc_max_speed * t [m] and reloc_max_angle + reloc_max_turn_rate * t [rad] of the last tracked pose, t the
        seconds since it (the robot's limits, 0.3 m/s and 1 rad/s, with a margin).
    planar_prior_weight, planar_sigma_z, planar_sigma_tilt: the absolute planar-motion prior of the pose
        optimisation and the local BA (the robot drives on a flat floor: the camera's height in `map` [m] and its
        roll and pitch [rad] are the robot description's, within these sigmas; weight 0: off). Without it a map
        tilts and sinks (0.45 m, 9 deg after the corners of paper_env1's detour).
    """

    n_features: int = 1000
    scale_factor: float = 1.2
    n_levels: int = 8
    fast_threshold_min: int = 7
    grid_cell_px: float = 30.0
    search_cell_px: float = 16.0
    lost_threshold: int = 30
    init_min_points: int = 500
    depth_min: float = 0.35
    depth_max: float = 4.5
    th_depth: float = 3.0
    baseline: float = 0.075
    th_high: int = 100
    nn_ratio: float = 0.8
    motion_window_px: float = 7.0
    local_window: float = 1.0
    max_local_keyframes: int = 30
    keyframe_max_frames: int = 20
    ref_ratio: float = 0.75
    keyframe_min_inliers: int = 16
    keyframe_peak: float = 0.0
    keyframe_drop: float = 0.5
    ratio_forget: float = 0.95
    cull_min_ratio: float = 0.25
    cull_min_obs: int = 3
    cull_keep_found: int = 0
    max_time_gap: float = 1.0
    depth_tol_abs: float = 0.10
    depth_tol_rel: float = 0.05
    reloc_min_inliers: int = 100
    reloc_max_dist: float = 0.5
    reloc_max_angle: float = math.radians(20)
    recover_below: float = 1.5
    recover_drop: float = 0.5
    reloc_max_speed: float = 0.5
    reloc_max_turn_rate: float = 1.5
    reloc_max_candidates: int = 5
    reloc_min_found_ratio: float = 0.1
    ba_window: int = 10
    ba_fixed_max: int = 10
    ba_iterations: int = 10
    odom_prior_weight: float = 1.0
    odom_sigma_xy: float = 0.0015
    odom_sigma_xy_rel: float = 0.025
    odom_sigma_yaw: float = 0.0015
    odom_sigma_yaw_rel: float = 0.025
    odom_sigma_yaw_per_m: float = 0.01
    odom_sigma_z: float = 0.005
    odom_sigma_tilt: float = 0.01
    planar_prior_weight: float = 0.0
    planar_sigma_z: float = 0.02
    planar_sigma_tilt: float = 0.01

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise ValueError(f"VslamConfig.{f.name} must be a finite number, got {v!r}")
            if v < 0:
                raise ValueError(f"VslamConfig.{f.name} must be >= 0, got {v!r}")
        if self.scale_factor <= 1.0:
            raise ValueError(f"VslamConfig.scale_factor must be > 1, got {self.scale_factor}")
        if not 1 <= self.n_levels <= 12 or not isinstance(self.n_levels, int):
            raise ValueError(f"VslamConfig.n_levels must be an integer in [1, 12], got {self.n_levels!r}")
        if self.n_features < 50:
            raise ValueError(f"VslamConfig.n_features must be >= 50, got {self.n_features}")
        if not self.depth_min < self.depth_max:
            raise ValueError("VslamConfig.depth_min must be < depth_max")
        if not 0 < self.ratio_forget <= 1:
            raise ValueError(f"VslamConfig.ratio_forget must be in (0, 1], got {self.ratio_forget}")
        if not 0 < self.nn_ratio <= 1:
            raise ValueError("VslamConfig.nn_ratio must be in (0, 1]")
        if self.lost_threshold < 1:
            raise ValueError("VslamConfig.lost_threshold must be >= 1")
