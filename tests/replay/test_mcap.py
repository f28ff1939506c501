"""MCAP recording and the log player over real Zenoh: round trip, timing, robot/clock, Foxglove views,
--start, --loop, refused keys and clear errors on bad files."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from collections import defaultdict

import numpy as np
import pytest
from mcap.reader import make_reader

from foxglove import Grid_pb2, PointCloud_pb2, PoseInFrame_pb2, RawImage_pb2
from replay.player import Player, RecordingError, ZenohSink, open_recording, replay_plan
from replay.recorder import Recorder
from runtime import codec
from runtime.bus import Role
from runtime.keys import Qos, RegistryError
from runtime.msgs import drive, sensors, slam, system
from runtime.msgs import map as mapmsg
from support.paths import REPO
from support.wait import holds_for, wait_for

pytestmark = pytest.mark.integration

# key -> (owner, message type)
OWNERS = {
    "robot/camera/rgbd": "camera_ingest",
    "robot/drive/odom": "motor_bridge",
    "robot/map/grid": "mapper",
    "robot/vslam/pose": "vslam",
    "robot/vslam/map_points": "vslam",
}


def make_msg(key: str, i: int):
    """A distinct message number i for `key` (small arrays keep the test lean)."""
    if key == "robot/camera/rgbd":
        m = sensors.RgbdFrame(depth_scale=0.001)
        m.header.frame_id, m.header.seq = "camera", i + 1
        m.header.stamp.FromNanoseconds(1_700_000_000_000_000_000 + i * 33_000_000)
        m.color.width, m.color.height, m.color.encoding, m.color.step = 32, 24, "rgb8", 96
        m.color.data = np.full((24, 32, 3), i % 256, np.uint8).tobytes()
        m.depth.width, m.depth.height, m.depth.encoding, m.depth.step = 32, 24, "16UC1", 64
        m.depth.data = (np.arange(24 * 32, dtype="<u2") + i).tobytes()
        return m
    if key == "robot/drive/odom":
        m = drive.Odometry()
        m.header.seq = i + 1
        return m
    if key == "robot/map/grid":
        m = mapmsg.OccupancyGrid(resolution=0.05, width=5, height=4)
        m.header.frame_id = "map"
        m.version.map_id, m.version.version, m.version.full_snapshot = "m", i + 1, i % 2 == 0
        m.origin.x, m.origin.y, m.origin.theta = -1.0, 0.5, 0.0
        m.layers.add(name="occupancy").data.CopyFrom(codec.to_ndarray((np.arange(20, dtype=np.uint8) + i).reshape(4, 5)))
        m.layers.add(name="cost").data.CopyFrom(codec.to_ndarray(np.full((4, 5), 7, np.uint8)))
        return m
    if key == "robot/vslam/pose":
        m = slam.VslamPose(state=slam.TRACKING_STATE_OK)
        m.header.frame_id = "map"
        m.pose_map_base.position.x = 0.1 * i
        m.pose_map_base.orientation.w = 1.0
        return m
    if key == "robot/vslam/map_points":
        m = slam.MapPoints(total=3)
        m.version.map_id, m.version.version, m.version.full_snapshot = "m", i + 1, True
        m.positions.CopyFrom(codec.to_ndarray(np.arange(9, dtype=np.float32).reshape(3, 3) + i))
        return m
    raise KeyError(key)


def robotctl(*args, timeout=30.0):
    return subprocess.run([sys.executable, "-m", "robotctl", *args], capture_output=True, text=True, timeout=timeout,
                          cwd=REPO)


class Observer:
    """Every sample on the replayed keys and robot/clock, stamped on arrival."""

    def __init__(self, bus, key_list):
        self.bus = bus
        self.lock = threading.Lock()
        self.samples: list[tuple[float, str, str, bytes]] = []
        for k in [*key_list, "robot/clock"]:
            bus.subscribe_raw(k, self._on)

    def _on(self, key, enc, data):
        with self.lock:
            self.samples.append((time.monotonic(), key, enc, data))

    def by_key(self):
        out = defaultdict(list)
        with self.lock:
            for t, k, e, d in self.samples:
                out[k].append((t, e, d))
        return out

    def count(self) -> int:
        with self.lock:
            return sum(1 for s in self.samples if s[1] != "robot/clock")

    def wait_count(self, n: int, timeout: float = 20.0) -> None:
        wait_for(lambda: self.count() >= n, timeout=timeout, what=f"{n} replayed messages (got {self.count()})")

    def wait_clock_at(self, t_ns: int, timeout: float = 10.0) -> None:
        """Until robot/clock has carried recorded time t_ns."""
        def seen() -> bool:
            with self.lock:
                return any(system.Clock.FromString(d).time.ToNanoseconds() >= t_ns
                           for _t, k, _e, d in self.samples if k == "robot/clock")
        wait_for(seen, timeout=timeout, what=f"robot/clock to reach {t_ns}")


def recorded(path):
    """(key, log_time_ns, payload) of our channels, in log-time order."""
    with open(path, "rb") as f:
        return [(c.topic, m.log_time, m.data) for _s, c, m in make_reader(f).iter_messages()
                if not c.topic.startswith("foxglove/")]


def check_replay(obs: Observer, rec_msgs, sent, rate: float) -> float:
    """Byte-identical, in order per key, timing preserved; returns the worst timing error [s]."""
    got = obs.by_key()
    for key, payloads in sent.items():
        assert [d for _t, _e, d in got[key]] == payloads, f"{key}: replayed payloads differ from the published ones"
        assert {e for _t, e, _d in got[key]} == {codec.encoding_for(type(make_msg(key, 0)))}
    # Timing through Zenoh (printed, not asserted: it depends on the machine's load; the player's own
    # pacing is tested exactly by test_player_paces_by_log_time). Per key, since Zenoh does not order
    # samples across keys.
    log_times = defaultdict(list)
    for k, lt, _d in rec_msgs:
        log_times[k].append(lt)
    late = []
    for key in sent:
        offsets = [a - x / 1e9 / rate for (a, _e, _d), x in zip(got[key], log_times[key], strict=True)]
        late += [o - min(offsets) for o in offsets]  # relative to the key's most punctual sample
    arrivals = sorted(a for k, lst in got.items() if k != "robot/clock" for a, _e, _d in lst)
    # robot/clock: the recorded time at each message, in order
    clock = [codec.decode(d, system.Clock, e) for _t, e, d in got["robot/clock"]]
    times = [c.time.ToNanoseconds() for c in clock]
    assert all(c.source == "player" and c.rate == rate for c in clock)
    assert {lt for _k, lt, _d in rec_msgs} <= set(times)
    assert min(times) >= rec_msgs[0][1] and max(times) <= rec_msgs[-1][1]
    assert times == sorted(times)
    wall = arrivals[-1] - arrivals[0]
    print(f"rate {rate:g}: lateness median {1000 * float(np.median(late)):.1f} ms, max {1000 * max(late):.1f} ms "
          f"over {len(late)} messages; robot/clock {len(clock) / max(wall, 1e-9):.0f} Hz")
    return max(late)


def test_record_then_replay_round_trip_at_rate_1_and_4(stack, tmp_path):
    out = tmp_path / "run.mcap"
    pubs = {}
    for key, owner in OWNERS.items():
        pubs[key] = stack.bus(owner, Role.SERVICE).publisher(key, type(make_msg(key, 0)))
    log = open(tmp_path / "record.log", "w")  # noqa: SIM115
    recp = subprocess.Popen([sys.executable, "-m", "robotctl", "record", "--keys", "robot/camera/**", "robot/drive/odom",
                             "robot/map/*", "robot/vslam/**", "robot/vslam/pose", "--out", str(out), "--connect", stack.endpoint],
                            stdout=log, stderr=subprocess.STDOUT, cwd=REPO, env=dict(os.environ, PYTHONUNBUFFERED="1"))
    try:
        log_text = lambda: (tmp_path / "record.log").read_text()  # noqa: E731
        wait_for(lambda: "recording" in log_text() or recp.poll() is not None, timeout=15, what="the recorder")
        assert recp.poll() is None, log_text()
        wait_for(lambda: all(p.matched() for p in pubs.values()), what="the recorder's subscriptions")
        rng = np.random.default_rng(3)
        sent = defaultdict(list)
        keys_cycle = list(OWNERS)
        n_per_key = 10
        for i in range(n_per_key * len(keys_cycle)):
            key = keys_cycle[i % len(keys_cycle)]
            msg = make_msg(key, i // len(keys_cycle))
            pubs[key].put(msg)
            sent[key].append(codec.encode(msg))
            time.sleep(float(rng.uniform(0.01, 0.04)))
        n_sent = n_per_key * len(keys_cycle)
        wait_for(lambda: f"{n_sent} msgs" in log_text(), what=f"a progress line with all {n_sent} messages")
        recp.send_signal(signal.SIGINT)
        assert recp.wait(10) == 0
    finally:
        if recp.poll() is None:
            recp.kill()
        log.close()
    text = (tmp_path / "record.log").read_text()
    assert "Traceback" not in text
    assert "msgs" in text and "recorded 50 messages" in text, text  # progress lines, then the summary

    rec = open_recording(out)  # finished cleanly by Ctrl-C: summary and footer present
    assert {k: rec.channels[k].messages for k in OWNERS} == {k: n_per_key for k in OWNERS}
    assert rec.channels["foxglove/robot/camera/rgbd/color"].schema == "foxglove.RawImage"
    assert rec.channels["foxglove/robot/map/grid"].messages == n_per_key // 2  # full snapshots only
    assert "robot_description" in rec.metadata and rec.metadata["robotstack"]["stack_version"]
    rec_msgs = recorded(out)
    for key in OWNERS:
        assert [d for k, _lt, d in rec_msgs if k == key] == sent[key]

    # rate 1, the Player on a Zenoh session
    obs_bus = stack.bus("observer")
    obs = Observer(obs_bus, list(OWNERS))
    player = Player(out, ZenohSink(stack.bus("player", Role.TOOL).session), rate=1.0)  # waits for subscribers
    t = time.monotonic()
    player.play()
    play_wall = time.monotonic() - t
    obs.wait_count(50)
    obs.wait_clock_at(rec_msgs[-1][1])
    err1 = check_replay(obs, rec_msgs, sent, 1.0)
    assert play_wall >= rec.duration - 0.01, (play_wall, rec.duration)  # it waits out the recording

    # rate 4 through the robotctl verb
    obs_bus.close()
    obs = Observer(stack.bus("observer4"), list(OWNERS))
    r = robotctl("replay", str(out), "--rate", "4", "--connect", stack.endpoint)
    assert r.returncode == 0, r.stderr
    assert "replayed 50 messages" in r.stdout
    obs.wait_count(50)
    obs.wait_clock_at(rec_msgs[-1][1])
    err4 = check_replay(obs, rec_msgs, sent, 4.0)
    got = obs.by_key()
    span4 = max(t for k in OWNERS for t, _e, _d in got[k]) - min(t for k in OWNERS for t, _e, _d in got[k])
    span1 = (rec_msgs[-1][1] - rec_msgs[0][1]) / 1e9
    assert span4 < 0.5 * span1  # faster than rate 1 (the exact pacing: test_player_paces_by_log_time)
    print(f"recorded span {span1:.3f} s, replayed at rate 4 in {span4:.3f} s; lateness max: rate 1 "
          f"{err1 * 1000:.1f} ms, rate 4 {err4 * 1000:.1f} ms")


def write_log(path, keys_, n: int, dt: float, extra=()):
    """A recording made with the Recorder core: n messages per key, dt seconds apart."""
    t0 = 1_700_000_000_000_000_000
    with Recorder(path) as r:
        for i in range(n):
            for j, key in enumerate(keys_):
                m = make_msg(key, i)
                r.write(key, codec.encoding_for(m), codec.encode(m), t0 + int(i * dt * 1e9) + j)
        for key, enc, data, lt in extra:
            r.write(key, enc, data, t0 + lt)
    return t0


class CapturingSink:
    """A sink that stamps each publish with the monotonic clock: the player's own schedule, no transport."""

    def __init__(self):
        self.calls: list[tuple[float, str, bytes]] = []

    def publish(self, key, encoding, payload, qos):
        self.calls.append((time.monotonic(), key, payload))


@pytest.mark.parametrize("rate", [1.0, 4.0])
def test_player_paces_by_log_time(tmp_path, rate):
    """Every message goes out in log-time order and never before its time (recorded offset / rate)."""
    path = tmp_path / "paced.mcap"
    keys_ = ["robot/drive/odom", "robot/vslam/pose", "robot/camera/rgbd"]
    t0 = write_log(path, keys_, 12, 0.04)
    rec = [(k, lt, d) for k, lt, d in recorded(path)]
    sink = CapturingSink()
    start = time.monotonic()
    st = Player(path, sink, rate=rate).play()
    msgs = [(t, k, d) for t, k, d in sink.calls if k != "robot/clock"]
    assert [(k, d) for _t, k, d in msgs] == [(k, d) for k, _lt, d in rec]  # log-time order across keys
    early = [(lt - t0) / 1e9 / rate - (t - start) for (t, _k, _d), (_k2, lt, _d2) in zip(msgs, rec, strict=True)]
    assert max(early) < 0.002, f"a message went out {1000 * max(early):.1f} ms before its time"
    assert st.sent == len(rec) and st.clock >= len(rec)


def test_foxglove_views_decode_with_foxglove_classes(tmp_path):
    path = tmp_path / "fox.mcap"
    write_log(path, list(OWNERS), 4, 0.05)
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        names = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
        msgs = defaultdict(list)
        for s, c, m in reader.iter_messages():
            assert s.encoding == "protobuf" and c.message_encoding == "protobuf"
            msgs[c.topic].append(m.data)
    assert summary.chunk_indexes and all(ci.compression == "zstd" for ci in summary.chunk_indexes)
    assert names["foxglove/robot/camera/rgbd/color"] == names["foxglove/robot/camera/rgbd/depth"] == "foxglove.RawImage"
    assert names["foxglove/robot/map/grid"] == "foxglove.Grid"
    assert names["foxglove/robot/vslam/pose"] == "foxglove.PoseInFrame"
    assert names["foxglove/robot/vslam/map_points"] == "foxglove.PointCloud"
    assert names["robot/camera/rgbd"] == "robot.sensors.v1.RgbdFrame"

    frame = make_msg("robot/camera/rgbd", 0)
    color = RawImage_pb2.RawImage.FromString(msgs["foxglove/robot/camera/rgbd/color"][0])
    depth = RawImage_pb2.RawImage.FromString(msgs["foxglove/robot/camera/rgbd/depth"][0])
    assert (color.encoding, color.width, color.height, color.step, color.frame_id) == ("rgb8", 32, 24, 96, "camera")
    assert color.data == frame.color.data and color.timestamp == frame.header.stamp
    assert (depth.encoding, depth.step) == ("16UC1", 64) and depth.data == frame.depth.data

    assert len(msgs["foxglove/robot/map/grid"]) == 2  # messages 0 and 2 are full snapshots
    grid = Grid_pb2.Grid.FromString(msgs["foxglove/robot/map/grid"][0])
    assert (grid.column_count, grid.cell_stride, grid.row_stride) == (5, 2, 10)
    assert [(f.name, f.offset, f.type) for f in grid.fields] == [("occupancy", 0, 1), ("cost", 1, 1)]
    cells = np.frombuffer(grid.data, np.uint8).reshape(4, 5, 2)
    assert (cells[..., 0] == np.arange(20).reshape(4, 5)).all() and (cells[..., 1] == 7).all()
    assert grid.cell_size.x == 0.05 and grid.pose.position.x == -1.0 and grid.pose.orientation.w == 1.0

    pose = PoseInFrame_pb2.PoseInFrame.FromString(msgs["foxglove/robot/vslam/pose"][3])
    assert pose.frame_id == "map" and pose.pose.position.x == pytest.approx(0.3)
    cloud = PointCloud_pb2.PointCloud.FromString(msgs["foxglove/robot/vslam/map_points"][1])
    assert cloud.point_stride == 12 and [f.name for f in cloud.fields] == ["x", "y", "z"]
    assert (np.frombuffer(cloud.data, "<f4").reshape(3, 3) == np.arange(9).reshape(3, 3) + 1).all()

    # the player never republishes the views
    plan, _refused = replay_plan(open_recording(path))
    assert set(plan) == set(OWNERS)


def test_start_skips_and_loop_repeats_over_zenoh(stack, tmp_path):
    path = tmp_path / "odom.mcap"
    t0 = write_log(path, ["robot/drive/odom"], 10, 0.05)  # 0 .. 0.45 s
    obs = Observer(stack.bus("observer"), ["robot/drive/odom"])
    sink = ZenohSink(stack.bus("player", Role.TOOL).session)
    Player(path, sink, start=0.2).play()
    obs.wait_count(6)
    holds_for(lambda: obs.count() == 6, 0.2, what="exactly the 6 messages after --start")
    got = obs.by_key()
    seqs = [drive.Odometry.FromString(d).header.seq for _t, _e, d in got["robot/drive/odom"]]
    assert seqs == [5, 6, 7, 8, 9, 10]  # messages at 0.2 .. 0.45 s
    clock = [system.Clock.FromString(d).time.ToNanoseconds() for _t, _e, d in got["robot/clock"]]
    assert min(clock) >= t0 + 200_000_000

    # the sink still knows the first observer: let it go, so the player waits for the second one
    obs.bus.close()
    wait_for(lambda: not any(p.matching_status.matching for p in sink._pubs.values()),
             what="the player's publishers to forget the first observer")
    obs2 = Observer(stack.bus("observer2"), ["robot/drive/odom"])
    player = Player(path, sink, rate=2.0, loop=True)
    threading.Timer(0.6, player.stop).start()  # a pass takes 0.225 s: two full loops and a part
    st = player.play()
    obs2.wait_count(10 * st.loops)
    seqs = [drive.Odometry.FromString(d).header.seq for _t, _e, d in obs2.by_key()["robot/drive/odom"]]
    assert st.loops >= 2 and len(seqs) >= 20
    assert seqs[:20] == list(range(1, 11)) * 2


def test_player_refuses_unregistered_and_wrong_type_keys(tmp_path):
    path = tmp_path / "mixed.mcap"
    odom = codec.encode(make_msg("robot/drive/odom", 0))
    write_log(path, ["robot/drive/odom"], 3, 0.01, extra=[
        ("robot/not/registered", codec.encoding_for(drive.Odometry), odom, 10),
        ("robot/vslam/pose", codec.encoding_for(drive.Odometry), odom, 11),  # registered as VslamPose
        ("robot/clock", codec.encoding_for(system.Clock), system.Clock().SerializeToString(), 12),
    ])

    class Capture:
        def __init__(self):
            self.keys = []

        def publish(self, key, encoding, payload, qos):
            self.keys.append(key)

        def close(self):
            pass

    cap = Capture()
    player = Player(path, cap)
    assert set(player.refused) == {"robot/not/registered", "robot/vslam/pose", "robot/clock"}
    assert "not registered" in player.refused["robot/not/registered"]
    assert "robot.slam.v1.VslamPose" in player.refused["robot/vslam/pose"]
    player.play()
    assert set(cap.keys) == {"robot/drive/odom", "robot/clock"} and cap.keys.count("robot/drive/odom") == 3


def _bad_files(tmp_path):
    good = tmp_path / "good.mcap"
    write_log(good, ["robot/drive/odom", "robot/vslam/pose"], 50, 0.01)
    data = good.read_bytes()
    (tmp_path / "truncated.mcap").write_bytes(data[: len(data) // 2])
    junk = bytearray(data)
    junk[-200:-20] = b"\xff" * 180  # summary and footer overwritten
    (tmp_path / "corrupt.mcap").write_bytes(bytes(junk))
    (tmp_path / "text.mcap").write_text("this is not a recording\n" * 10)


@pytest.mark.parametrize("name, expect", [
    ("missing.mcap", "no such file"),
    ("truncated.mcap", "truncated or corrupt"),
    ("corrupt.mcap", "corrupt"),
    ("text.mcap", "not an MCAP file"),
])
def test_bad_recording_is_a_clear_error(tmp_path, name, expect):
    _bad_files(tmp_path)
    with pytest.raises(RecordingError, match=expect):
        open_recording(tmp_path / name)
    if name in ("truncated.mcap", "text.mcap"):  # and through the verb: a message, no traceback
        r = robotctl("replay", str(tmp_path / name), "--connect", "tcp/127.0.0.1:9")
        assert r.returncode == 1
        assert expect in r.stderr and "Traceback" not in r.stderr + r.stdout


def test_corrupt_chunk_stops_the_replay_with_a_clear_error(tmp_path):
    path = tmp_path / "chunk.mcap"
    write_log(path, ["robot/drive/odom"], 2000, 0.0001)  # several chunks, 0.2 s
    data = bytearray(path.read_bytes())
    rec = open_recording(path)
    with open(path, "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    assert len(chunks) >= 1
    mid = chunks[-1].chunk_start_offset + chunks[-1].chunk_length // 2
    data[mid:mid + 64] = bytes(64)  # inside the last chunk's compressed data
    path.write_bytes(bytes(data))
    assert open_recording(path).messages == rec.messages  # the summary is intact

    class Count:
        n = 0

        def publish(self, key, encoding, payload, qos):
            Count.n += key != "robot/clock"

        def close(self):
            pass

    with pytest.raises(RecordingError, match="corrupt"):
        Player(path, Count(), rate=20.0).play()
    assert Count.n < 2000


def test_zenoh_sink_refuses_unregistered_keys(stack):
    sink = ZenohSink(stack.bus("player", Role.TOOL).session)
    with pytest.raises(RegistryError, match="not registered"):
        sink.publish("robot/not/registered", codec.encoding_for(drive.Odometry), b"", Qos.LATEST)
    with pytest.raises(RegistryError):
        sink.publish("robot/planner/plan", codec.encoding_for(drive.Odometry), b"", Qos.RELIABLE)  # a queryable


def test_record_refuses_sim_without_evaluator(tmp_path):
    r = robotctl("record", "--keys", "sim/truth/pose", "--out", str(tmp_path / "x.mcap"), "--connect",
                 "tcp/127.0.0.1:9")
    assert r.returncode == 2 and "--evaluator" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "x.mcap").exists()
