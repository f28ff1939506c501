"""libboardcore.so over ctypes: the same core as the ELF, driven with a motor model in Python."""

from __future__ import annotations

import math

import pytest

import boardproto as bp
from firmware.fwpaths import FIRMWARE

LIB = FIRMWARE / "build" / "libboardcore.so"


@pytest.fixture
def core():
    if not LIB.exists():
        pytest.skip(f"{LIB} missing: run `make -C firmware standin` (host-test builds it too)")
    from boardproto.boardcore import BoardCore, load

    with BoardCore(load(LIB)) as c:
        yield c


class Wheel:
    def __init__(self, deadzone: float) -> None:
        self.deadzone, self.omega, self.angle = deadzone, 0.0, 0.0

    def run(self, pwm: int, dt: float) -> None:
        for _ in range(10):
            mag = abs(pwm) - self.deadzone
            ss = math.copysign(12.0 * mag / (255 - self.deadzone), pwm) if mag > 0 else 0.0
            self.omega += (ss - self.omega) * (dt / 10) / 0.08
            self.angle += self.omega * dt / 10

    @property
    def ticks(self) -> int:
        return math.floor(self.angle / (2 * math.pi) * 360)


def test_core_closes_the_loop_and_speaks_the_protocol(core):
    left, right = Wheel(40), Wheel(42)
    reader = bp.FrameReader()
    tels: list[bp.Telemetry] = []
    for k in range(200):  # 2 s
        if k < 150 and k % 5 == 0:
            core.feed(bp.encode_wheel_command(k, -4.0, 4.0))
        pl, pr = core.pwm()
        left.run(pl, 0.01)
        right.run(pr, 0.01)
        core.step(10, left.ticks, right.ticks, ir=(1, 2, 3, 4, 5, 6))
        tels += [f for f in reader.feed(core.take_tx()) if isinstance(f, bp.Telemetry)]
        if k == 140:
            assert abs(left.omega + 4.0) < 0.1 and abs(right.omega - 4.0) < 0.1
    assert len(tels) == 100 and sum(reader.errors.values()) == 0
    assert tels[-1].ir == (1, 2, 3, 4, 5, 6) and tels[-1].flag(bp.ST_IMU_MISSING)
    assert core.pwm() == (0, 0) and tels[-1].flag(bp.ST_WATCHDOG_TRIPPED)
    assert tels[-1].enc_left == left.ticks
