"""Every sensor quantity the importer accepts is predicted: the rail above a sleeper and its
rail seat against the passage's own envelopes, and a synthetic run with rail sensors replayed
with its truth leaves the noise of each quantity."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from track_twin.field.sensor_model import PREDICTED_QUANTITIES, sensor_response
from track_twin.field.sensors import QUANTITIES
from track_twin.scenario.field_simulation import NOISE_KEYS, SimulationSettings, simulate_run
from track_twin.scenario.prediction import build_prediction


def test_every_importable_quantity_is_predicted():
    assert set(PREDICTED_QUANTITIES) == set(QUANTITIES) == set(NOISE_KEYS)


def test_rail_and_rail_seat_histories_against_the_passage_envelopes():
    """One axle, one sample per step: the peak of the predicted rail displacement is the
    passage's rail-deflection envelope at the sleeper's node (the same DOF, to rounding); the
    peak rail-seat load is the envelope the stepping loop computes from its own velocities,
    within 0.5 % (measured: 0.05 and 0.24 %): the prediction's velocities are central
    differences of the displacements, not the integrator's, and the pad damping is a few % of
    the load."""
    scn = build_prediction({}).base
    fs = 1.0 / scn.integration.dt_s
    xs = [40.2, 45.0]
    res = dataclasses.replace(scn, passage=scn.passage.replace(monitor_x_m=tuple(xs))).run(scn.profile.level_m)
    track = scn.track
    sl = [int(np.argmin(np.abs(track.sleeper_x_m - x))) for x in xs]
    pred = sensor_response(scn, scn.profile.level_m, scn.passage.speed_m_s, [0.0], xs,
                           ["rail_displacement", "rail_displacement"], fs)
    w_env = res.rail_deflection_max_m[track.sleeper_node[sl]]
    assert np.allclose(pred.max(axis=1), w_env, rtol=1e-9, atol=0.0)
    load = sensor_response(scn, scn.profile.level_m, scn.passage.speed_m_s, [0.0], xs,
                           ["rail_seat_load", "rail_seat_load"], fs)
    assert np.allclose(load.max(axis=1), res.rail_seat_load_max_n[sl], rtol=5e-3, atol=0.0)
    # the sleeper's own history is unchanged by the rail's being monitored beside it
    disp = sensor_response(scn, scn.profile.level_m, scn.passage.speed_m_s, [0.0], xs,
                           ["sleeper_displacement"] * 2, fs)
    assert np.allclose(disp.max(axis=1), res.sleeper_deflection_max_m[sl], rtol=1e-9)
    # the pad is compressed: the rail moves down more than the sleeper under the wheel
    assert np.all(pred.max(axis=1) > disp.max(axis=1))


@pytest.fixture(scope="module")
def rail_run():
    settings = SimulationSettings(seed=3, days=6, trains_per_day=3, increments=1)
    return simulate_run(dataclasses.replace(settings, rail_sensors=True)), simulate_run(settings)


def test_rail_sensors_leave_the_rest_of_the_run_as_it_was(rail_run):
    with_rail, without = rail_run
    assert list(with_rail.sensors.table.ids) == list(without.sensors.table.ids) + ["R01", "P01", "P02"]
    for a, b in zip(with_rail.sensors.passages, without.sensors.passages):
        assert np.array_equal(a.samples[:5], b.samples)
    assert with_rail.truth["alpha_si"] == without.truth["alpha_si"]
    assert {"rail_displacement_m", "rail_seat_load_n"} <= set(with_rail.truth["noise"])


def test_truth_replay_leaves_the_noise_of_every_quantity(rail_run):
    """The run replayed with its truth: RMS residual / sigma within 0.8-1.25 for every sensor of
    every passage (rail displacement and rail-seat load included); the default model leaves
    clearly more at the voided sleeper's rail sensors."""
    from track_twin.bag.measured import MeasuredRun
    from track_twin.scenario.replay import model_from_config, model_from_truth, replay

    run, _ = rail_run
    measured = MeasuredRun(run.surveys, run.sensors, run.events)
    res = replay(measured, model_from_truth(run.truth))
    sigma = {q: run.truth["noise"][k] for q, k in NOISE_KEYS.items()}
    ratios = {(p.passage, s.sensor_id): s.rms_error / sigma[s.quantity] for p in res.passages for s in p.sensors}
    assert len(res.passages) >= 2 and {q for p in res.passages for q in (s.quantity for s in p.sensors)} == set(QUANTITIES)
    assert all(0.8 <= r <= 1.25 for r in ratios.values()), ratios
    wrong = replay(measured, model_from_config(run.truth["config"]))
    worst = {s.sensor_id: s.rms_error / sigma[s.quantity] for s in wrong.passages[0].sensors}
    assert worst["R01"] > 3.0 and worst["P01"] > 3.0, worst
