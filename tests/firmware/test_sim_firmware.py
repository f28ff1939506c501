"""Firmware in the loop: the unmodified ELF in simavr, spoken to over the harness's pty.

Needs `make -C firmware all harness`; skipped (with that reason) when the binaries are missing.
Figures are printed (run with -s to see them) and asserted against the safety requirements.
"""

from __future__ import annotations

import time

import pytest

import boardproto as bp
from firmware.simboard import SimBoard

TWO_PI = 6.283185307179586
TICKS = 360


def _wheel_speed(tels: list[bp.Telemetry], attr: str) -> float:
    """Mean wheel speed (rad/s) from cumulative counts over the given telemetry span."""
    a, b = tels[0], tels[-1]
    return TWO_PI * (getattr(b, attr) - getattr(a, attr)) / TICKS / ((b.time_ms - a.time_ms) / 1000.0)


def test_motors_off_at_start_up(tmp_path):
    with SimBoard(tmp_path) as board:
        board.wait_board_ms(1200)
        tels = board.telemetry()
        trace = board.trace()
    assert len(tels) >= 55, "telemetry should arrive at 50 Hz from reset"
    span_s = (tels[-1].time_ms - tels[0].time_ms) / 1000.0
    rate = (len(tels) - 1) / span_s
    print(f"\ntelemetry rate {rate:.1f} Hz over {span_s:.2f} s")
    assert 48.0 <= rate <= 52.0
    for t in tels:
        assert (t.pwm_left, t.pwm_right) == (0, 0)
        assert not t.flag(bp.ST_MOTORS_ENABLED)
        assert not t.flag(bp.ST_HOST_SEEN)
        assert (t.enc_left, t.enc_right) == (0, 0)
    assert all((pl, pr) == (0, 0) for _, pl, pr in trace.pwm), "the PWM registers must never leave 0"


def test_ir_values_arrive_in_telemetry(tmp_path):
    mv = [300, 900, 1500, 2100, 2700, 3300]
    with SimBoard(tmp_path, "--ir", ",".join(map(str, mv)), "--imu", "absent") as board:
        t = board.wait_telemetry(3)
    expected = [v * 1024 / 5000 for v in mv]
    print(f"\nIR ADC {t.ir} for {mv} mV")
    # simavr scales by 1023 where the ATmega uses 1024 (<= 1.1 counts apart below 5 V).
    assert all(abs(got - want) <= 1.5 for got, want in zip(t.ir, expected, strict=True)), (t.ir, expected)
    # No IMU on the bus: a status flag and zeros, while telemetry keeps flowing at rate.
    assert t.flag(bp.ST_IMU_MISSING)
    assert t.accel == (0, 0, 0) and t.gyro == (0, 0, 0)


def test_imu_values_arrive_when_present(tmp_path):
    with SimBoard(tmp_path, "--imu", "present", "--accel", "120,-340,16000", "--gyro", "-5,7,-900") as board:
        t = board.wait_for(lambda f: isinstance(f, bp.Telemetry) and not f.flag(bp.ST_IMU_MISSING))
        later = board.wait_telemetry(5)
    print(f"\nIMU accel {t.accel} gyro {t.gyro} at board time {t.time_ms} ms")
    assert t.accel == (120, -340, 16000) and t.gyro == (-5, 7, -900)
    assert t.time_ms <= 200, "the IMU should be awake and read within a few samples of reset"
    assert not later.flag(bp.ST_IMU_MISSING), "every 50 Hz read should succeed with the IMU present"


def test_pid_reaches_commanded_wheel_speed(tmp_path):
    # The harness's true motor dead zones (40/42) differ from the feed-forward (45/47), as on a robot.
    target_l, target_r = 6.0, 3.0
    with SimBoard(tmp_path, "--deadzone", "40,42") as board:
        extra = board.drive_steady(target_l, target_r, seconds=2.5)
        tels = board.telemetry()
    late = [t for t in tels if t.time_ms >= tels[-1].time_ms - 1000]  # the last second
    wl, wr = _wheel_speed(late, "enc_left"), _wheel_speed(late, "enc_right")
    err_l, err_r = (wl - target_l) / target_l, (wr - target_r) / target_r
    print(f"\nPID settled: left {wl:.3f} rad/s ({100 * err_l:+.2f}%), right {wr:.3f} rad/s ({100 * err_r:+.2f}%)"
          f" ({extra} extensions of 0.5 s for a starved host)")
    assert abs(err_l) < 0.02 and abs(err_r) < 0.02
    assert all(t.flag(bp.ST_MOTORS_ENABLED) for t in late)
    assert late[-1].pwm_left > 45 and late[-1].pwm_right > 47


def test_turn_in_place_drives_wheels_in_opposite_directions(tmp_path):
    """Negative set-points: direction pins, negative feed-forward and reverse quadrature decoding."""
    with SimBoard(tmp_path) as board:
        extra = board.drive_steady(-4.0, 4.0, seconds=2.0, steady_ms=1600)
        tels = board.telemetry()
    late = [t for t in tels if t.time_ms >= tels[-1].time_ms - 800]
    wl, wr = _wheel_speed(late, "enc_left"), _wheel_speed(late, "enc_right")
    print(f"\nturn in place: left {wl:.3f} rad/s, right {wr:.3f} rad/s (commanded -4 / +4, {extra} extensions)")
    assert abs(wl + 4.0) < 0.08 and abs(wr - 4.0) < 0.08
    assert late[-1].pwm_left < -45 and late[-1].pwm_right > 47
    assert late[-1].enc_left < 0 < late[-1].enc_right


def test_watchdog_stops_motors_within_200ms(tmp_path):
    with SimBoard(tmp_path) as board:
        board.drive(5.0, 5.0, seconds=1.0)
        last_seq = board.seq
        acted = board.wait_for(lambda f: isinstance(f, bp.Telemetry) and f.last_cmd_seq == last_seq)
        board.wait_board_ms(acted.time_ms + 800)  # watchdog, then the wheels coast down
        tels = board.telemetry()
        trace = board.trace()
    t_last_cmd = trace.rx[-1][0]  # sim time the last host bytes entered the AVR's UART
    stops = [t for t, pl, pr in trace.pwm if t > t_last_cmd and (pl, pr) == (0, 0)]
    assert stops, "PWM never returned to 0 after the commands stopped"
    latency_ms = 1000 * (stops[0] - t_last_cmd)
    print(f"\nwatchdog stop {latency_ms:.1f} ms after the last command (sim time)")
    assert latency_ms <= 200.0
    assert latency_ms >= 100.0, "stopped too early: the motors must run while commands keep coming"
    final = tels[-1]
    assert final.flag(bp.ST_WATCHDOG_TRIPPED) and not final.flag(bp.ST_MOTORS_ENABLED)
    assert final.last_cmd_seq == last_seq
    assert (final.pwm_left, final.pwm_right) == (0, 0)
    # The wheels coast down: the last 0.2 s of telemetry shows no more encoder motion.
    tail = [t for t in tels if t.time_ms >= final.time_ms - 200]
    assert tail[0].enc_left == final.enc_left and tail[0].enc_right == final.enc_right


def _corrupt_frames(seq: int) -> dict[str, bytes]:
    good = bp.encode_wheel_command(seq, 8.0, 8.0)
    raw = bytearray(bp.cobs_decode(good[:-1]))
    raw[5] ^= 0x20  # a body bit: CRC now stale
    return {
        "crc": bp.cobs_encode(bytes(raw)) + b"\x00",
        "version": bp.encode_raw(0x01, seq, b"\x40\x1f\x40\x1f", version=2),
        "unknown_type": bp.encode_raw(0x7E, seq, b"\x40\x1f\x40\x1f"),
        "length": bp.encode_raw(0x01, seq, b"\x40\x1f\x40\x1f\x00\x00"),
        "cobs": good[:-4] + b"\x00",  # truncated: last code byte overruns
    }


def test_corrupted_frames_are_counted_and_not_acted_upon(tmp_path):
    rounds = 25
    with SimBoard(tmp_path) as board:
        for i in range(rounds):
            for wire in _corrupt_frames(100 + i).values():
                board.send(wire)
            time.sleep(0.02)
        t = board.wait_telemetry(3)
        trace_before = board.trace()
        # The same link then accepts a valid command: the rejections above were not a dead line.
        seq = board.command(2.0, 2.0)
        ok = board.wait_for(lambda f: isinstance(f, bp.Telemetry) and f.pwm_left > 0, timeout=2)
    print(
        f"\nafter {rounds} x 5 bad frames: crc={t.err_crc} cobs={t.err_cobs} version={t.err_version} "
        f"length={t.err_length} unknown_type={t.err_type}"
    )
    assert (t.err_crc, t.err_cobs, t.err_version, t.err_length, t.err_type) == (rounds,) * 5
    assert (t.pwm_left, t.pwm_right) == (0, 0)
    assert not t.flag(bp.ST_MOTORS_ENABLED) and not t.flag(bp.ST_HOST_SEEN)
    assert t.last_cmd_seq == 0
    assert all((pl, pr) == (0, 0) for _, pl, pr in trace_before.pwm)
    assert ok.last_cmd_seq == seq and ok.flag(bp.ST_MOTORS_ENABLED)


def test_corrupted_command_never_overrides_valid_one(tmp_path):
    """Interleave valid 2 rad/s commands with corrupted 8 rad/s ones: the wheel follows 2 rad/s."""
    with SimBoard(tmp_path) as board:
        end_ms = board.wait_telemetry().time_ms + 2000
        while board.board_ms() < end_ms:
            board.command(2.0, 2.0)
            for wire in _corrupt_frames(board.next_seq()).values():
                board.send(wire)
            time.sleep(0.05)
        tels = board.telemetry()
    late = [t for t in tels if t.time_ms >= tels[-1].time_ms - 800]
    wl = _wheel_speed(late, "enc_left")
    print(f"\nwheel at {wl:.3f} rad/s with corrupted 8 rad/s frames interleaved")
    assert abs(wl - 2.0) < 0.1
    assert late[-1].err_crc > 20


@pytest.mark.parametrize("bad_watchdog", [250])
def test_ping_and_config_over_the_wire(tmp_path, bad_watchdog):
    with SimBoard(tmp_path, "--imu", "absent") as board:
        board.send(bp.encode_ping(board.next_seq(), 0xC0FFEE))
        pong = board.wait_for(lambda f: isinstance(f, bp.Pong))
        assert pong.nonce == 0xC0FFEE
        bad = bp.Config.from_si(board.next_seq(), 8.0, 150.0, 0.0, watchdog_ms=bad_watchdog)
        board.send(bp.encode_config(bad))
        t = board.wait_for(lambda f: isinstance(f, bp.Telemetry) and f.rejected == 1)
        assert not t.flag(bp.ST_CONFIG_APPLIED)
        good = bp.Config.from_si(board.next_seq(), 8.0, 150.0, 0.0, deadband_left=60, watchdog_ms=60)
        board.send(bp.encode_config(good))
        t = board.wait_for(lambda f: isinstance(f, bp.Telemetry) and f.last_cmd_seq == good.seq)
        assert t.flag(bp.ST_CONFIG_APPLIED)
        # The shorter watchdog now applies: a single command runs the motors for < 60 + 10 ms.
        board.command(3.0, 3.0)
        board.wait_board_ms(board.board_ms() + 500)
        trace = board.trace()
    t_cmd = trace.rx[-1][0]
    on = [t for t, pl, _pr in trace.pwm if t >= t_cmd and pl > 0]
    off = [t for t, pl, pr in trace.pwm if t > t_cmd and (pl, pr) == (0, 0)]
    assert on and off
    latency_ms = 1000 * (off[0] - t_cmd)
    print(f"\nconfigured 60 ms watchdog stopped after {latency_ms:.1f} ms")
    assert 50.0 <= latency_ms <= 75.0
