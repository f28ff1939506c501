"""Physics of the simulated robot: motors, dead-band, encoders, exact arcs, collisions, determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from replay.geometry import FootprintChecker, Obstacles, footprint_corners, points_in_polygons
from replay.imu import ImuParams
from replay.ir import IrNoise
from replay.physics import Physics, PhysicsParams, StartInCollision, steady_wheel_speed
from runtime.robot import load_robot

ROBOT = load_robot()
R = ROBOT.drive.wheel_radius
B = ROBOT.drive.base_width
M = ROBOT.drive.ticks_per_rev
WMAX = ROBOT.drive.max_wheel_speed
TAU = PhysicsParams().motor_time_constant


def rect(x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=float)


def room(half: float = 1.0, t: float = 0.05) -> list[np.ndarray]:
    """Four thick walls enclosing the square [-half, half]^2."""
    return [rect(-half - t, -half - t, half + t, -half), rect(-half - t, half, half + t, half + t),
            rect(-half - t, -half, -half, half), rect(half, -half, half + t, half)]


def ideal(walls=(), objects=(), seed: int = 0, robot=ROBOT, **kw) -> Physics:
    params = kw.pop("params", PhysicsParams.ideal())
    return Physics(robot, list(walls), objects, rng=np.random.default_rng(seed), params=params,
                   ir_noise=IrNoise(0.0, 0.0), imu_params=ImuParams.ideal(), **kw)


def wheel_angle(omega_ss: float, t: float, tau: float = TAU) -> float:
    """Angle [rad] of a first-order motor started from rest with steady speed omega_ss after t [s]."""
    return omega_ss * (t - tau * (1.0 - math.exp(-t / tau)))


def run(ph: Physics, pwm_l: float, pwm_r: float, duration: float, dt: float = 0.001) -> None:
    for _ in range(round(duration / dt)):
        ph.step(dt, pwm_l, pwm_r)


# ---------------------------------------------------------------------------------- motors


def test_pwm_150_for_2s_gives_steady_speed_and_ticks():
    ph = ideal()
    run(ph, 150, 151, 2.0)  # (151 - 47) / 208 == (150 - 45) / 210: both wheels at the same speed
    expect = (150 - 45) / (255 - 45) * WMAX
    wl, wr = ph.wheel_speeds()
    assert wl == pytest.approx(expect, rel=1e-6)
    assert wr == pytest.approx(expect, rel=1e-6)
    x, y, th = ph.true_pose()
    assert abs(y) < 1e-9 and abs(th) < 1e-9
    distance = x  # straight line: each wheel travelled the robot's distance
    assert distance == pytest.approx(R * wheel_angle(expect, 2.0), rel=1e-9)
    for ticks in ph.encoder_counts():
        assert isinstance(ticks, int)
        assert abs(ticks - distance / (2 * math.pi * R) * M) <= 1.0


def test_motor_reaches_63_percent_after_one_time_constant():
    ph = ideal()
    run(ph, 255, 255, TAU)
    assert ph.wheel_speeds()[0] == pytest.approx(WMAX * (1 - math.exp(-1)), rel=1e-3)


@pytest.mark.parametrize("pwm_l, pwm_r", [(45, 47), (-45, -47), (30, -20), (0, 0), (45, 0)])
def test_pwm_at_or_below_deadband_does_not_move(pwm_l, pwm_r):
    ph = ideal()
    run(ph, pwm_l, pwm_r, 1.0)
    assert ph.true_pose() == (0.0, 0.0, 0.0)
    assert ph.encoder_counts() == (0, 0)
    assert ph.wheel_speeds() == (0.0, 0.0)


def test_deadbands_differ_per_wheel():
    ph = ideal()
    run(ph, 46, 46, 1.0)  # above the left dead-band (45), below the right one (47)
    wl, wr = ph.wheel_speeds()
    assert wl == pytest.approx(WMAX / 210, rel=1e-3) and wr == 0.0
    assert ph.encoder_counts()[0] > 0 and ph.encoder_counts()[1] == 0


@given(st.floats(-400, 400), st.sampled_from([45, 47]))
def test_steady_speed_is_zero_inside_deadband_and_saturates(pwm, db):
    w = steady_wheel_speed(pwm, db, 255, WMAX)
    if abs(pwm) <= db:
        assert w == 0.0
    else:
        assert math.copysign(1.0, w) == math.copysign(1.0, pwm)
        assert 0.0 < abs(w) <= WMAX
    assert steady_wheel_speed(255, db, 255, WMAX) == WMAX


# ------------------------------------------------------------------ kinematics (noise off)


def exact_arc(dl: float, dr: float) -> tuple[float, float, float]:
    """Pose from (0, 0, 0) after wheel travels dl, dr on one constant-curvature arc (ICC form)."""
    th = (dr - dl) / B
    if abs(th) < 1e-12:
        return 0.5 * (dl + dr), 0.0, 0.0
    rc = 0.5 * B * (dr + dl) / (dr - dl)
    return rc * math.sin(th), rc * (1.0 - math.cos(th)), th


def test_turn_in_place():
    ph = ideal()
    run(ph, -150, 151, 1.0)
    phi = wheel_angle(6.0, 1.0)
    x, y, th = ph.true_pose()
    assert abs(x) < 1e-12 and abs(y) < 1e-12
    assert th == pytest.approx(math.remainder(2 * R * phi / B, 2 * math.pi), abs=1e-9)
    assert th > 0  # right wheel forward turns counter-clockwise


@settings(max_examples=25, deadline=None)
@given(pwm_l=st.integers(-255, 255), pwm_r=st.integers(-255, 255), duration=st.floats(0.05, 2.0),
       dt=st.sampled_from([0.001, 0.004, 0.01]))
def test_constant_pwm_follows_exact_arc(pwm_l, pwm_r, duration, dt):
    # both motors share the time constant and start at rest, so their speed ratio is constant and the
    # path is a single arc, whatever dt: the integration must be exact
    ph = ideal()
    n = round(duration / dt)
    run(ph, pwm_l, pwm_r, n * dt, dt)
    T = n * dt
    dl = R * wheel_angle(steady_wheel_speed(pwm_l, 45, 255, WMAX), T)
    dr = R * wheel_angle(steady_wheel_speed(pwm_r, 47, 255, WMAX), T)
    ex, ey, eth = exact_arc(dl, dr)
    x, y, th = ph.true_pose()
    assert x == pytest.approx(ex, abs=1e-7)
    assert y == pytest.approx(ey, abs=1e-7)
    assert math.remainder(th - eth, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)


def test_true_deviations_change_ground_travel_not_ticks():
    nominal = ideal()
    true = ideal(robot=load_robot(overrides={"drive": {"wheel_radius": 0.051, "base_width": 0.21}}))
    run(nominal, -150, 151, 1.0)
    run(true, -150, 151, 1.0)
    assert true.encoder_counts() == nominal.encoder_counts()
    assert true.true_pose()[2] == pytest.approx(nominal.true_pose()[2] * (0.051 / 0.05) * (0.20 / 0.21), rel=1e-9)
    # the same through the constructor's deviations, merged over the nominal description
    merged = ideal(deviations={"drive": {"wheel_radius": 0.051, "base_width": 0.21}})
    run(merged, -150, 151, 1.0)
    assert merged.true_pose() == true.true_pose()
    assert merged.robot.drive.ticks_per_rev == M and ROBOT.drive.wheel_radius == R


def test_systematic_slip_curves_a_straight_command():
    ph = ideal(params=PhysicsParams.ideal(slip_left=0.02))
    run(ph, 150, 151, 1.0)
    phi = wheel_angle(6.0, 1.0)
    assert ph.true_pose()[2] == pytest.approx(-0.02 * R * phi / B, rel=1e-9)  # left travels further: turns right


@settings(max_examples=30, deadline=None)
@given(st.lists(st.tuples(st.integers(-255, 255), st.integers(-255, 255), st.integers(1, 200)), min_size=1, max_size=6))
def test_encoder_counts_are_floor_of_wheel_angle(cmds):
    ph = ideal()
    tick = 2 * math.pi / M
    for pl, pr, n in cmds:
        for _ in range(n):
            ph.step(0.002, pl, pr)
        for count, phi in zip(ph.encoder_counts(), ph.wheel_angles(), strict=True):
            assert count * tick <= phi + 1e-12 < (count + 1) * tick


def test_slip_noise_is_small_and_seeded():
    a = Physics(ROBOT, [], rng=np.random.default_rng(5))
    b = Physics(ROBOT, [], rng=np.random.default_rng(5))
    c = Physics(ROBOT, [], rng=np.random.default_rng(6))
    for ph in (a, b, c):
        run(ph, 150, 151, 2.0)
    assert a.true_pose() == b.true_pose()
    assert a.true_pose() != c.true_pose()
    # same encoders as without noise, ground travel within a few per cent of it
    ref = ideal()
    run(ref, 150, 151, 2.0)
    assert a.encoder_counts() == ref.encoder_counts()
    assert a.true_pose()[0] == pytest.approx(ref.true_pose()[0], rel=0.03)
    assert a.true_pose()[0] != ref.true_pose()[0]


# ------------------------------------------------------------------------------ collisions


def test_driving_into_a_wall_stops_and_reports_once():
    ph = ideal(room(1.0))
    run(ph, 150, 151, 4.0)
    x, y, th = ph.true_pose()
    half = ROBOT.footprint.length / 2
    assert x == pytest.approx(1.0 - half, abs=1e-3) and x <= 1.0 - half
    ev = ph.collisions()
    assert len(ev) == 1
    assert ev[0].what == "wall:3"
    assert ev[0].contact[0] == pytest.approx(1.0, abs=1e-3) and abs(ev[0].contact[1]) < 0.12
    assert ph.in_contact and ph.wheel_speeds() == (0.0, 0.0)
    ticks = ph.encoder_counts()
    run(ph, 150, 151, 1.0)  # keeps pushing: stalled, no new event
    assert ph.collisions() == []
    assert ph.true_pose()[0] <= 1.0 - half
    assert max(abs(a - b) for a, b in zip(ph.encoder_counts(), ticks, strict=True)) <= 1
    run(ph, -150, -151, 0.5)  # back off: free again
    assert not ph.in_contact and ph.true_pose()[0] < 0.9 - half
    run(ph, 150, 151, 2.0)
    assert len(ph.collisions()) == 1


def test_objects_block_and_thin_walls_are_not_tunnelled():
    from replay.world import WorldObject

    cube = WorldObject("cube_0", "cube", "red", 0.05, 0.5, 0.0, 0.0, False)
    ph = ideal(room(1.0), [cube])
    run(ph, 255, 255, 2.0, dt=0.01)
    ev = ph.collisions()
    assert [e.what for e in ev] == ["object:cube_0"]
    assert ph.true_pose()[0] == pytest.approx(0.475 - 0.115, abs=1e-3)
    # full speed, 50 ms steps (3 cm per step) against a 1 cm wall
    thin = ideal([rect(0.4, -1.0, 0.41, 1.0)])
    run(thin, 255, 255, 2.0, dt=0.05)
    assert thin.true_pose()[0] < 0.4 - 0.115 + 1e-6
    assert len(thin.collisions()) == 1


def test_start_in_collision_raises():
    with pytest.raises(StartInCollision):
        ideal(room(1.0), start=(0.95, 0.0, 0.0))


def overlaps(x: float, y: float, th: float, obs: Obstacles, grow: float = 0.0) -> bool:
    """Independent overlap test of the footprint (grown by `grow` [m] on each side): edge crossings,
    or a vertex of one inside the other."""
    fp = ROBOT.footprint
    hl, hw = fp.length / 2 + grow, fp.width / 2 + grow
    P = footprint_corners(x, y, th, hl, hw)
    for poly in obs.polygons:
        Q = np.asarray(poly)
        for i in range(4):
            p1, p2 = P[i], P[(i + 1) % 4]
            for j in range(len(Q)):
                q1, q2 = Q[j], Q[(j + 1) % len(Q)]
                r, e, w = p2 - p1, q2 - q1, q1 - p1
                den = r[0] * e[1] - r[1] * e[0]
                if abs(den) < 1e-15:
                    continue
                s_ = (w[0] * e[1] - w[1] * e[0]) / den
                t_ = (w[0] * r[1] - w[1] * r[0]) / den
                if 1e-9 < s_ < 1 - 1e-9 and 1e-9 < t_ < 1 - 1e-9:
                    return True
        if points_in_polygons(P.mean(axis=0, keepdims=True), Q, np.roll(Q, -1, axis=0), np.zeros(len(Q), int), 1)[0, 0]:
            return True
        c, s = math.cos(th), math.sin(th)
        lx = (Q[:, 0] - x) * c + (Q[:, 1] - y) * s
        ly = -(Q[:, 0] - x) * s + (Q[:, 1] - y) * c
        if np.any((np.abs(lx) < hl - 1e-9) & (np.abs(ly) < hw - 1e-9)):
            return True
    return False


def test_independent_overlap_check_sees_overlaps():
    obs = Obstacles(room(1.0))
    assert not overlaps(0.0, 0.0, 0.3, obs)
    assert overlaps(0.9, 0.0, 0.0, obs)  # front crosses the right wall
    assert overlaps(1.05, 0.3, 0.0, Obstacles([rect(0.9, 0.0, 1.2, 0.6)]))  # footprint inside a big block
    assert overlaps(0.0, 0.0, 1.0, Obstacles([rect(0.0, 0.0, 0.02, 0.02)]))  # small object under it


CLUTTER = room(1.0) + [rect(0.2, 0.2, 0.45, 0.3), np.array([[-0.6, -0.2], [-0.3, -0.5], [-0.25, -0.45], [-0.55, -0.15]]),
                       np.array([[0.3, -0.6], [0.6, -0.4], [0.35, -0.3]])]


@settings(max_examples=200, deadline=None)
@given(st.floats(-1.2, 1.2), st.floats(-1.2, 1.2), st.floats(-math.pi, math.pi))
def test_checker_agrees_with_independent_overlap_test(x, y, th):
    # sandwich: a slightly shrunk footprint overlapping implies a contact, which implies a slightly
    # grown one overlaps (the two tests may differ only within 1e-7 m of touching)
    obs = Obstacles(CLUTTER)
    chk = FootprintChecker(obs, ROBOT.footprint.length, ROBOT.footprint.width)
    hit = chk.check(x, y, th) is not None
    if overlaps(x, y, th, obs, grow=-1e-7):
        assert hit
    if hit:
        assert overlaps(x, y, th, obs, grow=1e-7)
        assert chk.clearance(x, y, th) == 0.0
    else:
        # and the clearance is a true free distance: growing each side by c / sqrt(2) keeps every
        # point of the grown footprint within c of the original, so it must not touch
        c = chk.clearance(x, y, th)
        assert c > 0
        assert not overlaps(x, y, th, obs, grow=min(c, 0.2) * 0.999 / math.sqrt(2) - 1e-7)


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**31), cmds=st.lists(st.tuples(st.integers(-255, 255), st.integers(-255, 255),
                                                          st.integers(5, 150)), min_size=1, max_size=8))
def test_robot_never_ends_inside_an_obstacle(seed, cmds):
    ph = Physics(ROBOT, CLUTTER, rng=np.random.default_rng(seed), start=(-0.3, 0.3, 0.7))
    obs = Obstacles(CLUTTER)
    for pl, pr, n in cmds:
        for _ in range(n):
            ph.step(0.01, pl, pr)
        assert not overlaps(*ph.true_pose(), obs)
    for e in ph.collisions():
        assert not overlaps(*e.pose, obs)


# ----------------------------------------------------------------------------- determinism


def scripted(ph: Physics, read_every: int) -> list:
    out = []
    for i in range(1500):
        ph.step(0.001, 180 if i < 900 else -120, 120 if i < 600 else 200)
        if i % read_every == 0:
            out.append((ph.ir_voltages().tolist(), ph.imu().accel.tolist()))
    return out


def test_deterministic_for_a_seed_and_independent_of_read_rate():
    mk = lambda seed: Physics(ROBOT, CLUTTER, rng=np.random.default_rng(seed), start=(-0.3, 0.3, 0.7))  # noqa: E731
    a, b, c, d = mk(11), mk(11), mk(11), mk(12)
    ra, rb = scripted(a, 20), scripted(b, 20)
    scripted(c, 7)
    rd = scripted(d, 20)
    assert ra == rb
    assert a.true_pose() == b.true_pose() and a.encoder_counts() == b.encoder_counts()
    assert a.true_pose() == c.true_pose()  # sensor reads do not perturb the trajectory
    assert rd != ra and d.true_pose() != a.true_pose()


def test_from_a_shipped_world_and_input_checks():
    from replay.world import load_world, shipped_worlds

    world = load_world(shipped_worlds()[0])
    ph = Physics.from_world(world, ROBOT, rng=np.random.default_rng(0))
    assert ph.true_pose() == pytest.approx(world.start)
    run(ph, 150, 151, 0.5, dt=0.01)
    assert ph.true_pose()[0] > world.start[0]
    with pytest.raises(ValueError):
        ph.step(0.0, 100, 100)
    with pytest.raises(ValueError):
        ph.step(0.01, float("nan"), 100)
    with pytest.raises(StartInCollision):
        ph.teleport(*world.wall_polygons()[0].mean(axis=0), 0.0)
    ph.teleport(world.start[0], world.start[1], 1.0)
    assert ph.true_pose() == pytest.approx((world.start[0], world.start[1], 1.0)) and ph.wheel_speeds() == (0.0, 0.0)
