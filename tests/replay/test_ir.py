"""IR sensors: the shipped tables, beam ray casting against walls and objects, noise, ADC."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from replay.imu import ImuParams
from replay.ir import IR_TABLE_DIR, IrArray, IrNoise, IrTable, IrTableError, adc_from_voltage, voltage_from_adc
from replay.physics import Physics, PhysicsParams
from replay.world import WorldObject
from runtime.robot import load_robot

ROBOT = load_robot()
SENSORS = {s.name: (i, s) for i, s in enumerate(ROBOT.ir_sensors)}
G120 = IrTable.for_model("GP2D120")
G12 = IrTable.for_model("GP2D12")


def wall_x(x: float) -> np.ndarray:
    """A 10 cm thick wall whose face is the line x = x [m], 4 m long."""
    return np.array([[x, -2.0], [x + 0.1, -2.0], [x + 0.1, 2.0], [x, 2.0]])


def physics(walls, objects=(), noise=None, seed=0, start=(0.0, 0.0, 0.0)) -> Physics:
    return Physics(ROBOT, walls, objects, rng=np.random.default_rng(seed), start=start,
                   params=PhysicsParams.ideal(), ir_noise=noise or IrNoise(0.0, 0.0), imu_params=ImuParams.ideal())


# ---------------------------------------------------------------------------------- tables


#: An independent published table of the GP2D120 (MikroElektronika, "Robotics experiment with PIC
#: microcontroller", table 5-1): output voltage [V] -> measured distance, rounded to whole cm.
GP2D120_PUBLISHED = [(0.4, 32), (0.5, 26), (0.6, 22), (0.7, 19), (0.8, 16), (0.9, 14), (1.0, 13), (1.1, 12),
                     (1.2, 11), (1.3, 10), (1.4, 9), (1.5, 8), (1.6, 8), (1.7, 7), (1.8, 7), (1.9, 6), (2.0, 6),
                     (2.1, 6), (2.2, 5), (2.3, 5), (2.4, 5), (2.5, 5), (2.6, 4)]


def v(t: IrTable, cm: float) -> float:
    return float(t.voltage_at(cm / 100))


def test_tables_have_header_and_the_datasheets_typical_values():
    for model in ("GP2D120", "GP2D12"):
        assert (IR_TABLE_DIR / f"{model}.csv").read_text().splitlines()[0] == "distance_cm,voltage_v"
    # electro-optical tables of the data sheets: Vo at the far end of the range, and the output change over it
    assert v(G120, 30) == pytest.approx(0.40, abs=0.02) and v(G120, 4) - v(G120, 30) == pytest.approx(2.25, abs=0.05)
    assert v(G12, 80) == pytest.approx(0.40, abs=0.02) and v(G12, 10) - v(G12, 80) == pytest.approx(2.0, abs=0.1)
    assert G120.peak_distance == pytest.approx(0.03) and 0.08 <= G12.peak_distance <= 0.10


@pytest.mark.parametrize("table,near,far", [(G120, 4, 30), (G12, 10, 80)], ids=["GP2D120", "GP2D12"])
def test_tables_are_monotone_over_their_rated_range(table, near, far):
    cm = np.linspace(near, far, 500)
    volts = np.array([v(table, c) for c in cm])
    assert np.all(np.diff(volts) < 0), "the output must fall strictly with distance over the rated range"
    k = int(np.argmax(table.voltage))  # and in the file: rising below the peak, strictly falling after it
    assert k > 2 and np.all(np.diff(table.voltage[: k + 1]) > 0) and np.all(np.diff(table.voltage[k:]) < 0)


def test_gp2d120_agrees_with_an_independent_published_table():
    by_cm: dict[int, list[float]] = {}
    for volt, cm in GP2D120_PUBLISHED:
        by_cm.setdefault(cm, []).append(volt)
    for cm, volts in by_cm.items():
        if 4 <= cm <= 30:  # its rated range; the published table rounds to whole cm, so compare the centre
            centre = (min(volts) + max(volts)) / 2
            assert v(G120, cm) == pytest.approx(centre, abs=0.1), (cm, centre, v(G120, cm))


@given(st.floats(0.0, 1.0))
def test_distance_at_inverts_the_falling_branch(d):
    for t in (G120, G12):
        dd = min(max(d, t.peak_distance), t.far_distance)
        assert float(t.distance_at(t.voltage_at(dd))) == pytest.approx(dd, abs=1e-9)


def test_malformed_tables_are_refused(tmp_path):
    bad = tmp_path / "X.csv"
    bad.write_text("# comment\n1,2\n")
    with pytest.raises(IrTableError, match="header"):
        IrTable.load(bad)
    bad.write_text("distance_cm,voltage_v\n1,1.0\n2,2.0\n3,1.5\n4,1.6\n")
    with pytest.raises(IrTableError, match="fall strictly"):
        IrTable.load(bad)
    bad.write_text("distance_cm,voltage_v\n1,1.0\nx,2.0\n")
    with pytest.raises(IrTableError, match=r"X.csv:3"):
        IrTable.load(bad)


def test_adc_is_10_bit_at_5_volt():
    codes = adc_from_voltage(np.array([-0.1, 0.0, 1.0, 2.5, 4.999, 5.0, 6.0]))
    assert codes.tolist() == [0, 0, 205, 512, 1023, 1023, 1023]
    assert voltage_from_adc(np.array([1023]))[0] == 5.0


# ------------------------------------------------------------------------------- ray casting


@settings(max_examples=40, deadline=None)
@given(st.floats(0.005, 0.95))
def test_front_sensor_sees_wall_at_table_voltage(d):
    # the sensor core alone: a wall closer than the footprint's front (9.5 cm) is fine here
    i, s = SENSORS["front"]
    j, _ = SENSORS["rear"]
    ir = IrArray(ROBOT.ir_sensors, [wall_x(s.x + d)])
    r = ir.ranges(0.0, 0.0, 0.0)
    v = ir.typical_voltages(r)
    if d <= G12.far_distance:
        assert r[i] == pytest.approx(d, abs=1e-9)
        assert v[i] == pytest.approx(float(G12.voltage_at(d)), abs=1e-8)
    else:
        assert math.isinf(r[i])
        assert v[i] == G12.far_voltage
    # the rear sensor looks the other way: nothing
    assert math.isinf(r[j]) and v[j] == G12.far_voltage
    if d > 0.1:  # and the same through the physics' readers
        ph = physics([wall_x(s.x + d)])
        assert np.array_equal(ph.ir_ranges(), r) and np.array_equal(ph.ir_voltages(), v)


@settings(max_examples=20, deadline=None)
@given(d=st.floats(0.02, 0.35), theta=st.floats(-math.pi, math.pi))
def test_side_sensors_see_wall_when_rotated(d, theta):
    # wall parallel to the robot's left side at distance d from the left sensors, in any heading
    i, s = SENSORS["left_front"]
    j, _ = SENSORS["left_rear"]
    c, sn = math.cos(theta), math.sin(theta)
    n = np.array([-sn, c])  # robot's left
    t = np.array([c, sn])
    p0 = n * (s.y + d)
    wall = np.array([p0 - 2 * t, p0 + 2 * t, p0 + 2 * t + 0.1 * n, p0 - 2 * t + 0.1 * n])
    ph = physics([wall], start=(0.0, 0.0, theta))
    expect = d if d <= G120.far_distance else math.inf
    assert ph.ir_ranges()[[i, j]] == pytest.approx([expect, expect], abs=1e-9)
    assert ph.ir_voltages()[[i, j]] == pytest.approx([float(G120.voltage_at(d))] * 2, abs=1e-8)


def test_out_of_range_gives_far_value_with_noise():
    noise = IrNoise(0.015, 0.004)
    ph = physics([], noise=noise, seed=3)
    vs = []
    for _ in range(2000):
        ph.step(0.001, 0, 0)
        vs.append(ph.ir_voltages())
    vs = np.array(vs)
    far = np.array([G120.far_voltage] * 4 + [G12.far_voltage] * 2)
    sigma = noise.relative * far + noise.absolute
    assert np.all(np.abs(vs.mean(axis=0) - far) < 4 * sigma / math.sqrt(len(vs)))
    assert np.all(np.abs(vs.std(axis=0) / sigma - 1.0) < 0.1)
    # a reading is cached within a step and consistent with its ADC codes
    assert np.array_equal(ph.ir_voltages(), ph.ir_voltages())
    assert np.array_equal(ph.adc_values(), adc_from_voltage(ph.ir_voltages()))
    # the board reads by ADC channel; a description listing the sensors in another order
    shuffled = load_robot(overrides={"ir_sensors": [s.model_dump() for s in ROBOT.ir_sensors[::-1]]})
    ph2 = Physics(shuffled, [wall_x(0.3)], rng=np.random.default_rng(0), ir_noise=IrNoise(0.0, 0.0))
    ph1 = physics([wall_x(0.3)])
    assert np.array_equal(ph2.adc_by_channel(), ph1.adc_by_channel())
    assert np.array_equal(ph2.adc_values()[::-1], ph1.adc_values())


def test_wall_at_d_gives_table_value_within_noise():
    i, s = SENSORS["front"]
    noise = IrNoise(0.015, 0.004)
    ph = physics([wall_x(s.x + 0.30)], noise=noise, seed=4)
    vs = []
    for _ in range(500):
        ph.step(0.001, 0, 0)
        vs.append(ph.ir_voltages()[i])
    v0 = float(G12.voltage_at(0.30))
    sig = noise.relative * v0 + noise.absolute
    assert abs(np.mean(vs) - v0) < 4 * sig / math.sqrt(len(vs))
    assert np.max(np.abs(np.array(vs) - v0)) < 5 * sig


def test_objects_seen_only_where_they_reach_the_beam():
    i, s = SENSORS["front"]  # beam at z = 0.12 m
    low = WorldObject("low", "cube", "red", 0.10, 0.30, 0.0, 0.0, False)
    tall = WorldObject("tall", "cube", "red", 0.20, 0.30, 0.0, 0.0, False)
    ball = WorldObject("ball", "ball", "blue", 0.20, 0.40, 0.0, 0.0, False)  # section radius at 0.12 m
    assert math.isinf(physics([], [low]).ir_ranges()[i])
    assert physics([], [tall]).ir_ranges()[i] == pytest.approx(0.30 - 0.10 - s.x, abs=1e-9)
    r_sec = math.sqrt(0.1**2 - (0.12 - 0.1) ** 2)
    assert physics([], [ball]).ir_ranges()[i] == pytest.approx(0.40 - r_sec - s.x, abs=2e-3)
