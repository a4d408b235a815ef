"""Speed sweep: aggregation over realisations (core), the scenario sweep, JSON and figures."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest

from track_twin.cli.api import to_json
from track_twin.core.errors import ConfigError
from track_twin.core.sweep import run_sweep
from track_twin.scenario.assemble import build_scenario
from track_twin.scenario.figures import save
from track_twin.scenario.speed_sweep import daf_figure, force_history_figure, scenario_sweep, sweep_figure


def _fake(speed_kmh, seed, ok=True):
    """A stand-in PassageResult whose numbers encode (speed, seed)."""
    t = np.linspace(0.0, 1.0, 11)
    F = 100.0 * (1.0 + 0.001 * speed_kmh * (1 + seed) * np.sin(6 * t))[:, None]
    F[3] = 0.0 if seed == 1 else F[3]
    return SimpleNamespace(
        vehicle="fake", static_wheel_loads_n=np.array([100.0]), wheel_x_m=10 + t[:, None],
        contact_force_n=F, dynamic_amplification=float(F.max() / 100.0),
        contact_loss_s=np.array([0.1 * (seed == 1)]), sleeper_deflection_max_m=np.array([1e-3 * seed, 2e-3]),
        success=ok, message="ok" if ok else "contact Newton did not converge at step 7", wall_time_s=0.5,
    )


def test_run_sweep_aggregates_over_realisations():
    calls = []
    res = run_sweep(lambda v, s: _fake(v, s), [100, 200], [0, 1, 2],
                    progress=lambda d, n, note: calls.append((d, n)))
    assert calls == [(i, 6) for i in range(1, 7)]
    daf = res.dynamic_amplification
    assert daf.shape == (2, 3)
    expected = np.array([[_fake(v, s).dynamic_amplification for s in (0, 1, 2)] for v in (100, 200)])
    np.testing.assert_allclose(daf, expected)
    np.testing.assert_allclose(res.daf_envelope, expected.max(axis=1))
    np.testing.assert_allclose(res.daf_mean, expected.mean(axis=1))
    rows = res.per_speed()
    assert rows[0]["min_contact_force_n"]["envelope"] == 0.0  # seed 1 loses contact
    assert rows[1]["contact_loss_s"]["envelope"] == pytest.approx(0.1)
    assert rows[0]["max_sleeper_deflection_m"]["envelope"] == pytest.approx(2e-3)
    # histories: the first realisation at each speed
    np.testing.assert_allclose(res.histories[1]["force_n"], _fake(200, 0).contact_force_n[:, 0])
    assert res.wall_time_s == pytest.approx(3.0)
    json.loads(to_json(res.to_dict()))


def test_run_sweep_keeps_failures_as_status():
    res = run_sweep(lambda v, s: _fake(v, s, ok=(s != 1)), [100], [0, 1])
    assert np.isnan(res.dynamic_amplification[0, 1]) and np.isfinite(res.dynamic_amplification[0, 0])
    assert res.failures == ["100 km/h, seed 1: contact Newton did not converge at step 7"]
    assert res.daf_envelope[0] == res.dynamic_amplification[0, 0]
    assert json.loads(to_json(res.to_dict()))["per_speed"][0]["dynamic_amplification"]["values"][1] is None


@pytest.mark.parametrize("speeds, seeds, words", [
    ([], [0], "at least one speed"), ([100, -1], [0], "> 0 km/h"), ([100, 100], [0], "distinct"),
    ([100], [], "at least one realisation"), ([100], [0, 0], "distinct"), ([100], [-1], ">= 0"),
])
def test_run_sweep_bad_input(speeds, seeds, words):
    with pytest.raises(ConfigError, match=words):
        run_sweep(lambda v, s: _fake(v, s), speeds, seeds)


@pytest.fixture(scope="module")
def small():
    return scenario_sweep(speeds_kmh=[240, 320], realisations=2)


def test_scenario_sweep_is_the_scenario_run(small):
    res, desc = small
    assert res.vehicle == "quarter-bogie" and list(res.seeds) == [0, 1]
    assert desc["irregularity_line_speed_kmh"] == 320 and "seeds 0..1" in desc["irregularity"]
    # each entry is the passage of build_scenario with that seed and speed, the profile scaled
    # for the sweep's line speed: the same track at every speed
    for i, v in enumerate((240, 320)):
        for j, seed in enumerate((0, 1)):
            cfg = {"irregularity": {"seed": seed, "line_speed_kmh": 320}}
            r = build_scenario(cfg, speed_kmh=v).run()
            assert res.dynamic_amplification[i, j] == r.dynamic_amplification
            assert res.max_sleeper_deflection_m[i, j] == np.max(r.sleeper_deflection_max_m)
    # realisations differ, and the faster passage amplifies more (the paper's trend)
    assert res.dynamic_amplification[0, 0] != res.dynamic_amplification[0, 1]
    assert res.daf_envelope[1] > res.daf_envelope[0] > 1.2
    assert res.histories[0]["x_m"][0] == pytest.approx(10.0) and res.histories[0]["x_m"][-1] == pytest.approx(80.0)


def test_scenario_sweep_bad_input():
    with pytest.raises(ConfigError, match="realisations"):
        scenario_sweep(speeds_kmh=[200], realisations=0)
    with pytest.raises(ConfigError, match="`speeds_kmh` must be > 0 km/h"):
        scenario_sweep(speeds_kmh=[0.0])
    with pytest.raises(ConfigError, match="tram"):
        scenario_sweep(speeds_kmh=[200], vehicle="tram")


def test_figures(small, tmp_path):
    res, _ = small
    for fig, name in ((daf_figure(res), "a.png"), (force_history_figure(res, [320]), "b.png"),
                      (sweep_figure(res), "c.png")):
        p = save(fig, tmp_path / name)
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 10_000
    ax = daf_figure(res).axes[0]
    envelope = [ln for ln in ax.get_lines() if ln.get_label() == "envelope (max)"][0]
    np.testing.assert_allclose(envelope.get_ydata(), res.daf_envelope)
