"""One source per setting: the irregularity defaults of a scenario and its line speed.

The defaults a scenario adds to :class:`IrregularityConfig` (track length, scaling to the
intervention limit) come from the core (:meth:`IrregularityConfig.for_scenario`), and the line
speed is resolved once (:func:`track_twin.core.irregularity.line_speed_kmh`) and kept on the
scenario, from which the prediction and the sweep read it.
"""

from __future__ import annotations

import pytest

from track_twin.core.en13848 import QualityConfig, evaluate, limits_for
from track_twin.core.errors import ConfigError
from track_twin.core.irregularity import SCENARIO_SCALE_TO, IrregularityConfig, line_speed_kmh
from track_twin.scenario.assemble import build_scenario
from track_twin.scenario.prediction import build_prediction
from track_twin.scenario.speed_sweep import scenario_sweep

#: a 30 m track keeps the sweep's passages short
SHORT_RUN = {"start_x_m": 5.0, "end_x_m": 25.0, "monitor_x_m": [15.0]}


def test_scenario_defaults_come_from_the_core():
    cfg = IrregularityConfig.for_scenario(None, length_m=60.0, line_speed_kmh=250.0)
    assert cfg.scale_to == SCENARIO_SCALE_TO == "il"
    assert (cfg.length, cfg.line_speed_kmh, cfg.psd) == (60.0, 250.0, IrregularityConfig().psd)
    # the section wins over the scenario defaults, and a scale_value replaces the default
    # scale_to rather than clashing with it
    own = IrregularityConfig.for_scenario({"length": 30.0, "scale_value": 0.002}, length_m=60.0,
                                          line_speed_kmh=250.0)
    assert (own.length, own.scale_to, own.scale_value) == (30.0, None, 0.002)
    off = IrregularityConfig.for_scenario({"scale_to": None}, length_m=60.0, line_speed_kmh=250.0)
    assert off.scale_to is None and off.scale_value is None


def test_build_scenario_applies_the_core_defaults():
    sc = build_scenario({}, speed_kmh=250.0)
    assert sc.irregularity == IrregularityConfig.for_scenario(None, length_m=sc.track.config.length_m,
                                                              line_speed_kmh=250.0)
    # scaled to the intervention limit of the 250 km/h row: the D1 max (mean to peak) is the IL
    il = limits_for(250.0, QualityConfig()).il_m
    assert evaluate(sc.profile, sc.quality, 250.0).d1_max_m == pytest.approx(il, rel=1e-9)
    # a scenario with a scale_value in its section (and no scale_to) is scaled to that value
    sv = build_scenario({"irregularity": {"scale_value": 0.003}}, speed_kmh=250.0)
    assert sv.irregularity.scale_to is None
    assert evaluate(sv.profile, sv.quality, 250.0).d1_max_m == pytest.approx(0.003, rel=1e-9)
    assert build_scenario({}, smooth=True).irregularity is None


def test_line_speed_resolution_order():
    assert line_speed_kmh(None, 300.0) == 300.0
    assert line_speed_kmh({"line_speed_kmh": 250}, 300.0) == 250.0
    assert line_speed_kmh({"line_speed_kmh": 250}, 300.0, 160.0) == 160.0
    assert line_speed_kmh({"line_speed_kmh": None}, 300.0) == 300.0
    for bad in (0.0, -5.0, float("nan"), "fast", True):
        with pytest.raises(ConfigError, match="> 0 km/h") as info:
            line_speed_kmh({"line_speed_kmh": bad}, 300.0)
        assert "--" not in str(info.value)


def test_prediction_and_sweep_read_the_scenarios_line_speed():
    # no line speed in the config: the (first) traffic speed, the same in the scenario, the
    # scaling of its profile and the prediction's quality judgement
    cfg = {"prediction": {"traffic": [{"vehicle": "paper-quarter-bogie", "speed_kmh": 250.0}]}}
    setup = build_prediction(cfg)
    assert setup.line_speed_kmh == setup.base.line_speed_kmh == setup.base.irregularity.line_speed_kmh == 250.0
    assert setup.limits()["d1_max_m"]["intervention"] == limits_for(250.0, setup.base.quality).il_m
    # the config's line speed wins over the traffic speed everywhere
    cfg["irregularity"] = {"line_speed_kmh": 160.0}
    setup = build_prediction(cfg)
    assert setup.line_speed_kmh == setup.base.irregularity.line_speed_kmh == 160.0
    # a measured or smooth profile keeps the line speed for the quality judgement
    assert build_scenario({"irregularity": {"line_speed_kmh": 160.0}}, smooth=True).line_speed_kmh == 160.0
    # the sweep: its override, else the config's, else its highest speed
    _, desc = scenario_sweep({"track": {"length_m": 30.0}, "passage": SHORT_RUN},
                             speeds_kmh=[150.0, 200.0], realisations=1)
    assert desc["irregularity_line_speed_kmh"] == 200.0
    _, desc = scenario_sweep({"track": {"length_m": 30.0}, "passage": SHORT_RUN,
                              "irregularity": {"line_speed_kmh": 160.0}},
                             speeds_kmh=[150.0, 200.0], realisations=1, line_speed_kmh=180.0)
    assert desc["irregularity_line_speed_kmh"] == 180.0
