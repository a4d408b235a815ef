"""The prediction loop with each carry-over model (``prediction.carry_over``): convergence in
ΔN as the default's (tests/scenario/test_prediction.py), and ``predict --carry-over all``.

``paper`` is run to N = 4e5: beyond, its sleeper-to-sleeper settlement differences feed the
dynamic force without the rail's bending to smooth them and the run diverges (docs/settlement.md);
``voids`` on a 20 m section to N = 2e5, because its passages over hanging sleepers run in the
numpy loop (about 20 times slower than the kernel).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from track_twin.cli import main
from track_twin.core.errors import ConfigError
from track_twin.scenario.prediction import build_prediction

FAR = 0.1  # y_max out of reach: the runs stop at N_max and compare at the same N


def run(carry_over, n_max, dn, **extra):
    cfg = {"prediction": {"y_max": FAR, "n_max": n_max, "delta_cycles": dn}, **extra}
    setup = build_prediction(cfg, carry_over=carry_over)
    return setup, setup.run()


@pytest.mark.slow
def test_paper_converges_in_delta_n_second_order():
    """The paper's carry-over feeds settlement back into the force more strongly than bending
    (no bending to smooth sleeper-to-sleeper differences), so ΔN = 50 000 is not yet within
    2 % of ΔN/2 on this case (measured 3.2 %); ΔN = 25 000 is (measured 0.9 % against
    12 500), the changes shrink by ~4 per halving (second order, measured 3.6), and adaptive
    ΔN (0.25 mm per block) is within 1 % of the 12 500 run (measured 0.3 %, 15 passages)."""
    runs = {dn: run("paper", 4e5, dn)[1] for dn in (50_000.0, 25_000.0, 12_500.0)}
    a, b, c = (runs[dn].max_settlement_m for dn in (50_000.0, 25_000.0, 12_500.0))
    assert all(r.load_cycles == 4e5 for r in runs.values())
    assert abs(c / b - 1) < 0.02
    assert abs(b - a) / abs(c - b) > 3.0
    ad = build_prediction({"prediction": {"y_max": FAR, "n_max": 4e5, "adaptive": True}},
                          carry_over="paper").run()
    assert abs(ad.max_settlement_m / c - 1) < 0.01 and ad.passages < runs[12_500.0].passages
    # and it is not bending's answer: the carry-over matters on this profile
    _, bend = run("bending", 4e5, 25_000.0)
    assert abs(b / bend.max_settlement_m - 1) > 0.05


@pytest.mark.slow
def test_voids_halving_delta_n_and_hanging_sleepers_appear():
    extra = {"passage": {"end_x_m": 30.0}}
    sa, a = run("voids", 2e5, 50_000.0, **extra)
    _, b = run("voids", 2e5, 25_000.0, **extra)
    assert a.load_cycles == b.load_cycles == 2e5
    assert abs(b.max_settlement_m / a.max_settlement_m - 1) < 0.02
    # the uneven settlement leaves sleepers hanging: the voids were used by the passages
    assert sa._voids, "no rest state with a void: the test would not exercise the voids loop"
    last = sa.respond(0, a.records[-1].level_m)
    assert last.backend.endswith("-voids") and np.any(last.void_m > 0)
    # the law's d is the compression beyond the void, less than the sleeper's travel there
    travel = last.final_state["sleeper_travel_max_m"]
    hang = last.void_m > 0
    np.testing.assert_array_equal(last.sleeper_deflection_max_m[hang],
                                  np.maximum(travel[hang] - last.void_m[hang], 0.0))
    assert np.all(last.sleeper_deflection_max_m[hang] < travel[hang])
    np.testing.assert_array_equal(last.sleeper_deflection_max_m[~hang], travel[~hang])


def test_voids_without_voids_is_bending():
    """Before any void opens the voids carry-over is bending's: a uniform settlement gives the
    same rail line, and so does a smooth one (1e-12 of the settlement: shortening the ballast
    spring and moving the subgrade's ground end are the same statics for a massless ballast node)."""
    setup = build_prediction({}, carry_over="voids")
    bend = build_prediction({})
    ns = setup.sleeper_x_m.size
    for tau in (np.full(ns, 2e-3), 1e-3 * (1 + np.sin(2 * np.pi * setup.sleeper_x_m / 30.0))):
        a, b = setup.settlement_to_level(tau), bend.settlement_to_level(tau)
        np.testing.assert_allclose(a, b, atol=1e-12 * np.max(tau))
    assert not setup._voids


def test_bad_carry_over_is_a_config_error():
    with pytest.raises(ConfigError, match="carry_over"):
        build_prediction({"prediction": {"carry_over": "glue"}})


def test_predict_carry_over_all_cli(tmp_path, capsys):
    cfg = tmp_path / "short.yaml"
    cfg.write_text("prediction:\n  n_max: 1e5\npassage:\n  end_x_m: 20.0\n")
    rc = main(["predict", "--config", str(cfg), "--carry-over", "all", "--json", "--quiet",
               "--out", str(tmp_path / "out")])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    rows = {r["carry_over"]: r for r in out["runs"]}
    assert set(rows) == {"paper", "bending", "voids"}
    for r in rows.values():
        assert r["load_cycles"] == 1e5 and r["max_contact_force_end_n"] > 0
        assert 0 < r["max_settlement_m"] < 5e-3
    assert (tmp_path / "out" / "carry_over.png").stat().st_size > 0
    assert (tmp_path / "out" / "voids" / "settlement.csv").stat().st_size > 0
