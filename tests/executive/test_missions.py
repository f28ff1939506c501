"""The mission queue core: order, states, typed refusals, e-stop, restart recovery, persistence round trip."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from executive.missions import (
    Cause,
    CommandError,
    MissionKind,
    MissionQueue,
    MissionSpec,
    MissionState,
    QueueLimits,
    Rejected,
)

G = MissionSpec(x=1.0, y=2.0)


def rejected(fn, *a) -> Rejected:
    with pytest.raises(Rejected) as e:
        fn(*a)
    return e.value


def test_missions_run_in_the_order_accepted():
    q = MissionQueue()
    for i, mid in enumerate(["c", "a", "b"]):
        q.submit(mid, MissionSpec(x=float(i)), now=i)
    assert [m.id for m in q.queued()] == ["c", "a", "b"]
    assert [q.queue_position(m) for m in q.queued()] == [1, 2, 3]
    m = q.start_next(10.0)
    assert m.id == "c" and m.state is MissionState.ACTIVE and m.started == 10.0
    assert q.start_next(11.0) is None  # one at a time
    q.finish("c", MissionState.SUCCEEDED, Cause.REACHED, "goal reached", 12.0)
    assert q.start_next(13.0).id == "a"
    q.cancel("b", 14.0)
    q.finish("a", MissionState.FAILED, Cause.NO_PROGRESS, "no progress", 15.0)
    assert q.start_next(16.0) is None
    assert [(m.id, m.state, m.cause) for m in q.finished()] == [
        ("c", MissionState.SUCCEEDED, Cause.REACHED), ("a", MissionState.FAILED, Cause.NO_PROGRESS),
        ("b", MissionState.CANCELED, Cause.CANCELED)]


def test_defaults_and_normalisation():
    q = MissionQueue()
    m, created = q.submit("g", MissionSpec(x=1, y=1, theta=7.0, has_theta=True), 0.0)
    assert created and m.spec.tolerance_xy == 0.15 and m.spec.tolerance_theta == 0.5
    assert m.spec.theta == pytest.approx(7.0 - 2 * math.pi)
    assert m.spec.min_map_points is None  # the executive's default lambda
    m2, _ = q.submit("h", MissionSpec(x=1, y=1, theta=3.0), 0.0)
    assert m2.spec.theta == 0.0  # no heading asked: ignored


def test_empty_id_gets_a_uuid():
    q = MissionQueue()
    m, _ = q.submit("", G, 0.0)
    assert len(m.id) == 36 and q.get(m.id) is m


@pytest.mark.parametrize("spec, error, words", [
    (MissionSpec(x=math.nan), CommandError.INVALID, "x must be finite"),
    (MissionSpec(y=math.inf), CommandError.INVALID, "y must be finite"),
    (MissionSpec(x=5000.0), CommandError.INVALID, "beyond"),
    (MissionSpec(tolerance_xy=-1.0), CommandError.INVALID, "tolerance_xy"),
    (MissionSpec(tolerance_xy=50.0), CommandError.INVALID, "tolerance_xy"),
    (MissionSpec(tolerance_theta=4.0), CommandError.INVALID, "tolerance_theta"),
    (MissionSpec(min_map_points=-3), CommandError.INVALID, "min_map_points"),
    (MissionSpec(kind=MissionKind.EXPLORE), CommandError.UNSUPPORTED, "explore"),
])
def test_invalid_submissions_are_refused_with_a_typed_error(spec, error, words):
    q = MissionQueue()
    e = rejected(q.submit, "m", spec, 0.0)
    assert e.error is error and words in e.reason
    assert q.missions() == [] and q.revision == 0  # nothing changed


@pytest.mark.parametrize("bad", ["a b", "x" * 129, "tab\there", "nl\n"])
def test_bad_ids_are_refused(bad):
    assert rejected(MissionQueue().submit, bad, G, 0.0).error is CommandError.INVALID


def test_duplicate_ids_and_idempotent_retry():
    q = MissionQueue()
    m, created = q.submit("m", G, 0.0)
    rev = q.revision
    again, created2 = q.submit("m", G, 1.0)
    assert again is m and created and not created2 and q.revision == rev
    assert rejected(q.submit, "m", MissionSpec(x=9.0), 2.0).error is CommandError.DUPLICATE_ID


def test_cancel_refusals():
    q = MissionQueue()
    assert rejected(q.cancel, "nope", 0.0).error is CommandError.UNKNOWN_ID
    q.submit("m", G, 0.0)
    q.cancel("m", 1.0)
    e = rejected(q.cancel, "m", 2.0)
    assert e.error is CommandError.FINISHED and "canceled" in e.reason


def test_busy_when_the_queue_is_full():
    q = MissionQueue(QueueLimits(max_queued=2))
    q.submit("a", G, 0)
    q.submit("b", G, 0)
    assert rejected(q.submit, "c", G, 0).error is CommandError.BUSY
    q.start_next(1)  # a is active: one place frees up
    q.submit("c", G, 2)


def test_estop_fails_the_active_mission_cancels_the_queued_and_refuses_submissions():
    q = MissionQueue()
    q.submit("a", G, 0)
    q.submit("b", G, 0)
    q.start_next(1)
    q.progress("a", 2, phase="following")
    ended = q.estop(True, 3.0, "e-stop engaged by test")
    assert [(m.id, m.state, m.cause) for m in ended] == [("a", MissionState.FAILED, Cause.ESTOP),
                                                         ("b", MissionState.CANCELED, Cause.ESTOP)]
    assert "phase following" in q.get("a").reason
    assert rejected(q.submit, "c", G, 4.0).error is CommandError.ESTOP_ENGAGED
    q.estop(False, 5.0)
    q.submit("c", G, 6.0)
    assert q.start_next(7.0).id == "c"


def test_start_next_waits_while_the_estop_is_engaged():
    q = MissionQueue()
    q.estop(True, 0.0)
    assert q.start_next(1.0) is None


def test_recover_after_a_restart_never_drives_on():
    q = MissionQueue()
    for mid in "abc":
        q.submit(mid, G, 0.0)
    q.start_next(1.0)
    q.finish("a", MissionState.SUCCEEDED, Cause.REACHED, "reached", 2.0)
    q.start_next(3.0)
    q.progress("b", 3.5, phase="proximity_exploration", replans=2)
    q2 = MissionQueue.from_dict(q.to_dict())
    assert q2.active.id == "b" and q2.active.replans == 2
    ended = q2.recover(10.0)
    assert [(m.id, m.state, m.cause) for m in ended] == [("b", MissionState.FAILED, Cause.RESTARTED),
                                                         ("c", MissionState.CANCELED, Cause.RESTARTED)]
    assert q2.active is None and q2.start_next(11.0) is None
    assert q2.get("a").state is MissionState.SUCCEEDED  # the history survives
    assert q2.revision > q.revision
    m, _ = q2.submit("d", G, 12.0)
    assert m.sequence == 4  # sequence numbers go on, never reused


def test_progress_only_on_the_active_mission_and_only_known_fields():
    q = MissionQueue()
    q.submit("a", G, 0)
    assert not q.progress("a", 1, phase="x")  # queued
    q.start_next(1)
    rev = q.revision
    assert q.progress("a", 2, replans=1) and q.revision == rev + 1
    assert not q.progress("a", 3, replans=1) and q.revision == rev + 1
    with pytest.raises(KeyError):
        q.progress("a", 4, state="succeeded")


def test_history_is_bounded_oldest_first():
    q = MissionQueue(QueueLimits(history=3))
    for i in range(6):
        q.submit(f"m{i}", G, i)
        q.cancel(f"m{i}", i)
    assert [m.id for m in q.finished()] == ["m3", "m4", "m5"]


def test_from_dict_refuses_bad_data():
    with pytest.raises(ValueError, match="version"):
        MissionQueue.from_dict({"version": 7})
    q = MissionQueue()
    q.submit("a", G, 0)
    d = q.to_dict()
    d["missions"][0]["state"] = "flying"
    with pytest.raises(ValueError, match=r"missions\[0\]"):
        MissionQueue.from_dict(d)
    del d["next_sequence"]
    with pytest.raises(ValueError):
        MissionQueue.from_dict(d)


ops = st.lists(st.tuples(st.sampled_from(["submit", "cancel", "start", "finish", "estop", "release", "restart"]),
                         st.integers(0, 5)), max_size=40)


@settings(max_examples=150, deadline=None)
@given(ops)
def test_invariants_under_any_sequence_of_operations(seq):
    """At most one active mission; it is always the lowest sequence not yet finished before it started;
    order of starts = order of acceptance; the queue survives a round trip through to_dict."""
    q = MissionQueue(QueueLimits(max_queued=4, history=50))
    started: list[int] = []
    t = 0.0
    for op, i in seq:
        t += 1.0
        mid = f"m{i}"
        try:
            if op == "submit":
                q.submit(mid, MissionSpec(x=float(i)), t)
            elif op == "cancel":
                q.cancel(mid, t)
            elif op == "start":
                m = q.start_next(t)
                if m is not None:
                    started.append(m.sequence)
            elif op == "finish" and q.active is not None:
                q.finish(q.active.id, MissionState.SUCCEEDED, Cause.REACHED, "ok", t)
            elif op == "estop":
                q.estop(True, t)
            elif op == "release":
                q.estop(False, t)
            elif op == "restart":
                q = MissionQueue.from_dict(q.to_dict(), q.limits)
                q.recover(t)
        except Rejected:
            pass
        assert sum(m.state is MissionState.ACTIVE for m in q.missions()) <= 1
        assert started == sorted(started)
        seqs = [m.sequence for m in q.missions()]
        assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)
        assert MissionQueue.from_dict(q.to_dict()).to_dict() == q.to_dict()
