"""`track-twin run --posterior`: the graph publishes the forecast band of a calibrated posterior.

One real run of the short scenario (3 increments) with an ensemble of 20 draws of a posterior
calibrated on a synthetic campaign of this section: the band topics are recorded once per
increment (and at the start), the 50 % line is the median of the calibration's own rates
(:func:`track_twin.calibration.forecast.draw_rates`) for the same draws and the recorded passage
deflections and ΔN, the bands are ordered, and the monitor's band is the per-draw rule on the
draws' D1 max.  A posterior of another section is refused in one line before the graph starts.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from track_twin.bag import BagReader

from test_graph import SHORT, _write_config, launch  # noqa: F401 - the fixture is used by name

SIZE, SEED = 20, 5


@pytest.fixture(scope="module")
def posterior_file(tmp_path_factory):
    """A converged posterior of this 90 m section from `calibrate` on a synthetic campaign (≈ 8 s:
    a factor per 30 sleepers keeps the Hessian small)."""
    from track_twin.calibration import calibrate
    from track_twin.cli.api import to_json
    from track_twin.scenario.calibration_inputs import calibration_data, synthetic_campaign

    surveys, events, _ = synthetic_campaign(11, n_surveys=3)
    data = calibration_data(surveys, events)
    post = calibrate(data, cell_sleepers=30, n_samples=400, seed=1)
    assert post.converged
    path = tmp_path_factory.mktemp("posterior") / "posterior.json"
    path.write_text(to_json({**post.summary(data), "posterior": post.to_dict()}))
    return path


def test_run_publishes_the_band_of_the_posteriors_draws(launch, ros_procs, tmp_path, posterior_file):  # noqa: F811
    from track_twin.calibration.ensemble import Ensemble, choose_draws
    from track_twin.calibration.forecast import draw_rates

    cfg = _write_config(tmp_path / "short.yaml", SHORT)
    bag = tmp_path / "bag"
    p, out = launch(cfg, bag, "--posterior", str(posterior_file), "--ensemble-size", str(SIZE),
                    "--ensemble-seed", str(SEED), "--timeout", "60", "--json")
    rc = p.wait(timeout=60)  # bound: 60 s (≈ 13 s on an idle 2-core machine)
    stdout, stderr = ros_procs.output(p)
    assert rc == 0, stderr[-3000:]
    summary = json.loads(stdout)
    assert summary["ensemble"]["ensemble_size"] == SIZE and summary["ensemble"]["seed"] == SEED
    with BagReader(bag) as r:
        bands = [m.decode() for m in r.messages("/track/settlement_band")]
        qbands = [m.decode() for m in r.messages("/track/quality_band")]
        settlements = [m.decode() for m in r.messages("/track/settlement")]
        responses = {m.iteration: m for m in (x.decode() for x in r.messages("/track/response"))}
    assert [b.iteration for b in bands] == [0, 1, 2, 3] == [q.iteration for q in qbands]
    ens = Ensemble.load(posterior_file, bands[0].sleeper_x_m, SIZE, SEED)
    draws = choose_draws(400, SIZE, SEED)
    assert list(bands[-1].draw_index) == draws.tolist()
    # the calibration's rates for the same draws, the recorded deflections and the loop's ΔN
    tau = np.zeros((SIZE, len(bands[0].sleeper_x_m)))
    for b, s in zip(bands[1:], settlements):
        assert s.iteration == b.iteration and s.delta_cycles == b.delta_cycles > 0
        d = np.asarray(responses[b.iteration - 1].sleeper_deflection_max_m)
        tau += b.delta_cycles * draw_rates(ens.posterior, d, draws)
        p05, p50, p95 = (np.asarray(v) for v in (b.settlement_p05_m, b.settlement_p50_m, b.settlement_p95_m))
        np.testing.assert_allclose(p50, np.median(tau, axis=0), rtol=1e-9, atol=0)
        np.testing.assert_allclose(b.draw_settlement_max_m, tau.max(axis=1), rtol=1e-9, atol=0)
        assert np.all(p05 <= p50) and np.all(p50 <= p95) and np.any(p05 < p95)
        sd = [np.asarray(v) for v in (b.segment_sd_p05_m, b.segment_sd_p50_m, b.segment_sd_p95_m)]
        assert len(sd[1]) == len(b.segment_start_m) >= 1 and np.all(sd[0] <= sd[1]) and np.all(sd[1] <= sd[2])
    assert max(bands[-1].settlement_p50_m) > 1e-4  # it settled: 3 increments of 50 000 cycles
    # the monitor's band: the quantiles of the draws' D1 max, the limits the run's, dates ordered
    lim = summary["intervention_limit_m"], summary["alert_limit_m"]
    for b, q in zip(bands, qbands):
        assert (q.intervention_limit_m, q.alert_limit_m) == lim and q.ensemble_size == SIZE
        np.testing.assert_allclose([q.d1_max_p05_m, q.d1_max_p50_m, q.d1_max_p95_m],
                                   np.quantile(b.draw_d1_max_m, [0.05, 0.5, 0.95]), rtol=1e-12)
        c = [q.cycles_to_intervention_limit_p05, q.cycles_to_intervention_limit_p50, q.cycles_to_intervention_limit_p95]
        fin = [v for v in c if math.isfinite(v)]
        assert fin == sorted(fin)
        dates = [q.date_intervention_limit_p05, q.date_intervention_limit_p50, q.date_intervention_limit_p95]
        assert [bool(d) for d in dates] == [math.isfinite(v) for v in c]
    # the paper's irregularity starts at IL (scaled to it): every draw has reached it at N = 0,
    # as the nominal line has
    q = qbands[-1]
    assert q.draws_reaching_intervention_limit == SIZE and q.cycles_to_intervention_limit_p50 == 0.0
    assert q.date_intervention_limit_p50 == summary["date_intervention_limit"] == "2030-01-01"
    # the report's band is the last recorded one
    band = summary["ensemble"]["band"]
    assert band["settlement_max_m"]["median"] == max(bands[-1].settlement_p50_m)
    assert band["intervention_limit"]["date"]["median"] == "2030-01-01" and band["draws_reaching_intervention_limit"] == SIZE


def test_a_posterior_of_another_section_is_refused_before_the_graph_starts(ros_procs, tmp_path, posterior_file):
    doc = json.loads(Path(posterior_file).read_text())
    doc["factor"]["sleeper_chainage_m"] = doc["factor"]["sleeper_chainage_m"][:-10]
    bad = tmp_path / "other.json"
    bad.write_text(json.dumps(doc))
    cfg = _write_config(tmp_path / "short.yaml", SHORT)
    p = ros_procs.start("-m", "track_twin", "run", "--config", str(cfg), "--bag", str(tmp_path / "b"),
                        "--posterior", str(bad), name="bad")
    assert p.wait(timeout=30) == 1
    _, err = ros_procs.output(p)
    assert err.strip() == (f"track-twin run: error: posterior file {bad}: its factor field has 141 sleepers, "
                           "the run's section 151: calibrate on this section")
    assert not (tmp_path / "b").exists()  # nothing started, no bag
