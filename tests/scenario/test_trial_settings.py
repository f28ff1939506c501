"""A trial's own service settings (`robotctl scenario run --set SERVICE.FIELD=VALUE`): parsed, checked before any
trial starts, given to the service's settings over the scenario's values, and echoed in the parameters."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import pytest

from scenario.trial import SettingError, TrialConfig, check_settings, parse_setting, service_settings


def test_parse_reads_the_value_as_a_yaml_scalar():
    assert parse_setting("executive.route_progress=true") == ("executive", "route_progress", True)
    assert parse_setting("planner.occlusion=false") == ("planner", "occlusion", False)
    assert parse_setting(" vslam.keyframe_peak = 1") == ("vslam", "keyframe_peak", 1)
    assert parse_setting("executive.floor_wait=2.5") == ("executive", "floor_wait", 2.5)
    assert parse_setting("mapper.name=a=b") == ("mapper", "name", "a=b")


@pytest.mark.parametrize("text", ["executive.route_progress", "route_progress=true", ".x=1", "executive.=1",
                                  "executive.x=", "executive.x=[1, 2]", "executive.x={a: 1}"])
def test_a_malformed_setting_says_what_is_expected(text):
    with pytest.raises(SettingError, match="--set"):
        parse_setting(text)


def test_a_setting_reaches_its_service_over_the_scenario_values_and_is_echoed():
    cfg = TrialConfig(proximity_floor=100, settings=(("executive", "route_progress", True),
                                                     ("executive", "proximity_floor", 120),
                                                     ("vslam", "lost_threshold", 25)))
    check_settings(cfg)
    _, ex, missing = service_settings(cfg, "executive", seed=3)
    assert ex.route_progress is True and ex.proximity_floor == 120 and ex.seed == 3 and not missing
    _, vs, _ = service_settings(cfg, "vslam", seed=4)
    assert vs.lost_threshold == 25 and vs.local_ba == "inline"  # the scenario's own values stay
    _, plain, _ = service_settings(TrialConfig(), "executive", seed=3)
    assert plain.route_progress is False and plain.proximity_floor == 100
    assert cfg.params()["settings"] == {"executive.route_progress": True, "executive.proximity_floor": 120,
                                        "vslam.lost_threshold": 25}


def test_an_unknown_service_or_field_fails_before_any_trial():
    with pytest.raises(SettingError, match="no service 'vision'"):
        check_settings(TrialConfig(settings=(("vision", "x", 1),)))
    with pytest.raises(SettingError, match="ExecutiveSettings has no field 'route_progres'.*route_progress"):
        check_settings(TrialConfig(settings=(("executive", "route_progres", True),)))
    check_settings(dataclasses.replace(TrialConfig(), settings=()))


def test_the_cli_refuses_a_bad_setting_with_exit_code_2():
    robotctl = str(Path(sys.executable).with_name("robotctl"))
    p = subprocess.run([robotctl, "scenario", "run", "--world", "paper_env1", "--set", "executive.nope=1"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "ExecutiveSettings has no field 'nope'" in p.stderr, p.stderr
