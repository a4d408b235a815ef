"""3D scenarios: vehicle names, the rails' profiles from each source, the 2D model's input."""

from __future__ import annotations

import numpy as np
import pytest

from track_twin.core.errors import ConfigError
from track_twin.core.profile import Profile, write_profile_csv
from track_twin.field.survey import Survey, write_survey_csv
from track_twin.scenario.assemble3d import (RIGHT_SEED_OFFSET, build_scenario_3d, vehicle_2d_of, vehicle_3d,
                                            vehicle_3d_names)

CFG = {"track": {"length_m": 42.0}, "passage": {"start_x_m": 10.0, "end_x_m": 32.0, "monitor_x_m": [20.0]}}


def test_vehicle_names():
    assert vehicle_3d_names()[0] == "ice3-3d" and "moving-force" not in vehicle_3d_names()
    v, CH = vehicle_3d({}, "half-bogie", "ice3")
    assert v.name == "half-bogie-3d" and v.n_contacts == 4 and CH > 1e10
    assert vehicle_2d_of("ice3-3d") == ("half-vehicle", "ice3")
    assert vehicle_2d_of("quarter-bogie") == ("quarter-bogie", None)
    with pytest.raises(ConfigError, match="unknown 3D vehicle"):
        vehicle_3d({}, "tram")


def test_generated_rails_are_independent_draws_scaled_alike():
    s = build_scenario_3d(CFG, vehicle="quarter-bogie")
    left, right = s.profiles
    assert not np.allclose(left.level_m, right.level_m)
    # each rail scaled to the same D1 target, so their amplitudes are alike
    assert 0.5 < np.std(right.level_m) / np.std(left.level_m) < 2.0
    assert f"seed {RIGHT_SEED_OFFSET}" in s.profile_source
    # the 2D scenario runs on the mean of the rails
    assert np.allclose(s.scenario_2d.profile.level_m, 0.5 * (left.level_m + right.level_m))
    same = build_scenario_3d(CFG, vehicle="quarter-bogie", same_rails=True)
    assert same.profiles[0] is same.profiles[1]
    assert np.array_equal(same.scenario_2d.profile.level_m, same.profiles[0].level_m)


def test_one_line_profile_gives_both_rails(tmp_path):
    x = np.arange(0.0, 42.01, 0.1)
    path = tmp_path / "p.csv"
    write_profile_csv(path, Profile(x, 1e-3 * np.sin(x)))
    s = build_scenario_3d(CFG, vehicle="quarter-bogie", irregularity_csv=str(path))
    assert s.profiles[0] is s.profiles[1]
    assert any("same level" in n for n in s.notes)


def test_survey_with_one_rail_is_used_on_both(tmp_path):
    x = np.arange(0.0, 42.01, 0.25)
    path = tmp_path / "s.csv"
    write_survey_csv(path, Survey(x, 1e-3 * np.sin(x / 3), None, line_id="L", track_id="1"))
    s = build_scenario_3d(CFG, vehicle="quarter-bogie", irregularity_csv=str(path))
    assert s.profiles[0] is s.profiles[1]
    assert any("left rail only" in n for n in s.notes)


def test_survey_rails_are_left_and_right(tmp_path):
    x = np.arange(0.0, 42.01, 0.25)
    path = tmp_path / "s.csv"
    write_survey_csv(path, Survey(x, 1e-3 * np.sin(x / 3), -1e-3 * np.sin(x / 3), line_id="L", track_id="1"))
    s = build_scenario_3d(CFG, vehicle="quarter-bogie", irregularity_csv=str(path))
    left, right = s.profiles
    assert np.allclose(left.level_m, -right.level_m) and np.max(np.abs(left.level_m)) > 5e-4
    # their mean is flat: the 2D model sees no irregularity of a pure cross-level
    assert np.max(np.abs(s.scenario_2d.profile.level_m)) < 1e-12
