"""The one goal-state enum covers mission.proto's GoalState both ways."""

from __future__ import annotations

from runtime.goals import STATE_FROM_PB, STATE_TO_PB, GoalState
from runtime.msgs import mission


def test_every_proto_state_but_unspecified_has_its_rest_name_and_back():
    named = {v.number for v in mission.GoalState.DESCRIPTOR.values if not v.name.endswith("UNSPECIFIED")}
    assert set(STATE_FROM_PB) == named
    assert all(STATE_TO_PB[STATE_FROM_PB[n]] == n for n in named)
    assert {mission.GoalState.Name(n).removeprefix("GOAL_").lower() for n in named} == {s.value for s in GoalState}
    assert [s for s in GoalState if s.finished] == [GoalState.SUCCEEDED, GoalState.FAILED, GoalState.CANCELED]
