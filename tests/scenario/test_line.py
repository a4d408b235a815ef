"""A line as sections: identical results on every executor, resumable, retried, bad input refused."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from track_twin.core.errors import ConfigError, InputError
from track_twin.core.irregularity import IrregularityConfig, generate
from track_twin.scenario.executors import DaskExecutor, PoolExecutor, SerialExecutor
from track_twin.scenario.line import load_line, run_section, section_seed, sections_from_profile
from track_twin.scenario.line_run import SEGMENT_COLUMNS, run_line, segment_rows, write_segments_csv

ROOT = Path(__file__).resolve().parents[2]
#: few increments: two blocks of cycles and the final passage per section
CFG = {"prediction": {"delta_cycles": 5.0e5, "n_max": 1.0e6}}


def _profile(path: Path, length_m: float, start_m: float = 1000.0, seed: int = 3) -> Path:
    irr = IrregularityConfig.for_scenario({"seed": seed}, length_m=length_m, line_speed_kmh=300)
    p = generate(irr).profile
    np.savetxt(path, np.c_[p.x_m + start_m, p.level_m], delimiter=",", header="x_m,level_m", comments="")
    return path


@pytest.fixture(scope="module")
def small_line(tmp_path_factory):
    """4 sections of 40 m kept (10 m margins + 10 m overlap at each end): a 200 m profile."""
    d = tmp_path_factory.mktemp("line")
    prof = _profile(d / "profile.csv", 200.0)
    return sections_from_profile(str(prof), CFG, section_m=40.0, overlap_m=10.0, tail_m=10.0, seed=5)


@pytest.fixture(scope="module")
def serial_results(small_line, tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    run = run_line(small_line, out, SerialExecutor())
    assert not run.failed and len(run.computed) == len(small_line.sections)
    return run.results


def _same(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for i in a:
        for k in a[i]:
            np.testing.assert_array_equal(np.asarray(a[i][k]), np.asarray(b[i][k]), err_msg=f"{i} {k}")


def test_sections_cover_the_line_with_seeds_from_the_chainage(small_line):
    s = small_line.sections
    assert len(s) == 4
    assert s[0].keep_from_m == pytest.approx(1020.0) and s[-1].keep_to_m <= 1180.0 + 1e-6
    for a, b in zip(s, s[1:]):
        assert b.keep_from_m == pytest.approx(a.keep_to_m)  # kept parts tile the line
        assert a.run_to_m - a.keep_to_m == pytest.approx(10.0)
    # the seed is the section's own: not its index, nor the way the line was cut
    assert s[1].seed == section_seed(5, s[1].keep_from_m) != section_seed(5, s[1].keep_from_m + 0.001)
    assert section_seed(6, s[1].keep_from_m) != s[1].seed


def test_bit_for_bit_on_one_and_two_workers_and_dask(small_line, serial_results, tmp_path):
    with PoolExecutor(2) as ex:
        pool = run_line(small_line, tmp_path / "pool", ex)
    _same(serial_results, pool.results)
    pytest.importorskip("distributed")
    with DaskExecutor(2) as ex:
        dask = run_line(small_line, tmp_path / "dask", ex)
    _same(serial_results, dask.results)


def test_rerun_skips_finished_sections_and_a_failure_is_retried_then_reported(small_line, serial_results, tmp_path):
    calls = []

    def flaky(spec):
        calls.append(spec.index)
        if spec.index == 1:
            raise RuntimeError("disk on fire")
        if spec.index == 2 and calls.count(2) == 1:
            raise RuntimeError("transient")
        return run_section(spec)

    run = run_line(small_line, tmp_path, SerialExecutor(), task=flaky)
    assert run.failed == {1: "RuntimeError: disk on fire"}
    assert sorted(run.retried) == [1, 2] and calls.count(1) == 2
    assert sorted(run.results) == [0, 2, 3]
    _same({i: serial_results[i] for i in (0, 2, 3)}, run.results)
    again = run_line(small_line, tmp_path, SerialExecutor())
    assert sorted(again.skipped) == [0, 2, 3] and again.computed == [1]
    _same(serial_results, again.results)
    rows = segment_rows(small_line, again.results)
    path = write_segments_csv(tmp_path / "segments.csv", rows)
    head = path.read_text().splitlines()[0].split(",")
    assert tuple(head) == SEGMENT_COLUMNS
    # the asset export's table, its schema's columns first (the line run adds its own at the end)
    from track_twin.assets.conditions import SEGMENT_COLUMNS as ASSET_COLUMNS
    from track_twin.assets.schema import load_schema, parse_csv

    assert tuple(head[: len(ASSET_COLUMNS)]) == tuple(ASSET_COLUMNS)
    std = "\n".join(",".join(line.split(",")[: len(ASSET_COLUMNS)]) for line in path.read_text().splitlines())
    parsed = parse_csv(std + "\n", load_schema("segment_row"))
    assert parsed[0]["line_id"] == rows[0]["line_id"] and parsed[0]["source"] == "predicted"
    assert [(r["km_from"], r["km_to"]) for r in rows] == [(1.0, 1.2)]  # segments on the line's chainage, not the sections'
    assert all(r["sd_d1_mm"] > 0 and r["settlement_max_mm"] > 0 for r in rows)


def test_a_killed_dask_worker_costs_only_a_retry(small_line, serial_results, tmp_path):
    pytest.importorskip("distributed")
    with DaskExecutor(2) as ex:
        pids = list(ex.client.run(os.getpid).values())
        killed = []

        def killer():
            # kill one worker while the sections run (after the first has finished)
            t_end = time.time() + 60
            while time.time() < t_end and not list((tmp_path / "sections").glob("*.npz")):
                time.sleep(0.05)
            os.kill(pids[0], signal.SIGKILL)
            killed.append(pids[0])

        th = threading.Thread(target=killer, daemon=True)
        th.start()
        run = run_line(small_line, tmp_path, ex)
        th.join(5)
    assert killed
    assert not run.failed and sorted(run.results) == list(range(len(small_line.sections)))
    _same(serial_results, run.results)


def _cli(*args, cwd=None):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "track_twin", "line", "predict", *args], capture_output=True,
                          text=True, env=env, cwd=cwd, timeout=120)


def _line_yaml(path: Path, sections: str, profile: str | None = None) -> Path:
    head = "line: {name: L1, seed: 1, overlap_m: 10, tail_m: 10" + (f", profile: {profile}" if profile else "") + "}\n"
    path.write_text(head + "config: {prediction: {delta_cycles: 5.0e+5, n_max: 1.0e+6}}\nsections:\n" + sections)
    return path


@pytest.mark.parametrize("sections, message", [
    ("  - {from_km: 1.00, to_km: 1.05}\n  - {from_km: 1.04, to_km: 1.10}\n", "overlap"),
    ("  - {from_km: 1.10, to_km: 1.15}\n  - {from_km: 1.00, to_km: 1.05}\n", "not in chainage order"),
])
def test_bad_line_config_is_one_line(tmp_path, sections, message):
    with pytest.raises(ConfigError, match=message):
        load_line(_line_yaml(tmp_path / "l.yaml", sections))
    r = _cli(str(tmp_path / "l.yaml"), "--out", str(tmp_path / "o"))
    assert r.returncode == 1 and message in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_a_profile_not_covering_the_line_is_refused(tmp_path):
    _profile(tmp_path / "p.csv", 200.0)  # km 1.000-1.200
    y = _line_yaml(tmp_path / "l.yaml", "  - {from_km: 1.05, to_km: 1.10}\n  - {from_km: 1.10, to_km: 1.19}\n",
                   "p.csv")
    with pytest.raises(InputError, match="covers km 1.000-1.200"):
        load_line(y)
    r = _cli(str(y), "--out", str(tmp_path / "o"))
    assert r.returncode == 1 and "covers km" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_an_unreachable_scheduler_is_one_line_within_seconds(tmp_path):
    pytest.importorskip("distributed")
    _profile(tmp_path / "p.csv", 200.0)
    t0 = time.perf_counter()
    r = _cli("--profile", str(tmp_path / "p.csv"), "--out", str(tmp_path / "o"), "--scheduler", "tcp://127.0.0.1:9")
    assert time.perf_counter() - t0 < 30.0
    assert r.returncode == 1 and "cannot reach the Dask scheduler at tcp://127.0.0.1:9" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_line_config_sections_with_overrides_run_from_the_cli(tmp_path):
    """Generated profiles (no survey): each section its own seed and overrides; --json."""
    y = _line_yaml(tmp_path / "l.yaml", "  - {from_km: 1.00, to_km: 1.04}\n"
                   "  - {from_km: 1.04, to_km: 1.08, prediction: {n_max: 5.0e+5}}\n")
    r = _cli(str(y), "--out", str(tmp_path / "o"), "--json", "--quiet")
    assert r.returncode == 0, r.stderr
    import json

    out = json.loads(r.stdout)
    assert out["sections"] == 2 and out["computed"] == 2 and out["wall_time_s"] > 0
    assert (tmp_path / "o" / "segments.csv").exists() and (tmp_path / "o" / "line.png").stat().st_size > 0
    r2 = _cli(str(y), "--out", str(tmp_path / "o"), "--json", "--quiet")
    assert json.loads(r2.stdout)["skipped"] == 2


def test_every_section_runs_to_n_max_and_an_adaptive_step_is_refused(small_line, tmp_path):
    """One stop for the whole line: y_max (here reached in the first block) stops no section, so
    that all sections end at the same N; an adaptive ΔN (one schedule per section) is refused."""
    import dataclasses

    tight = {**CFG, "prediction": {**CFG["prediction"], "y_max": 1.0e-5}}
    spec = dataclasses.replace(small_line.sections[0], config=tight)
    r = run_section(spec)
    assert r["cycles"][-1] == 1.0e6 and r["tau_m"].max() > 1.0e-5
    adaptive = {"prediction": {"adaptive": True}}
    with pytest.raises(ConfigError, match="adaptive"):
        sections_from_profile(small_line.sections[0].profile, adaptive, section_m=40.0, overlap_m=10.0)
    y = _line_yaml(tmp_path / "l.yaml", "  - {from_km: 1.00, to_km: 1.04, prediction: {adaptive: true}}\n")
    with pytest.raises(ConfigError, match="section 0: `prediction.adaptive` must be false"):
        load_line(y)


def test_a_killed_pool_worker_costs_only_a_retry(small_line, serial_results, tmp_path):
    """kill -9 a local pool worker while it runs a section: that section is retried on a new
    worker, the other worker's section goes on, every result is there and unchanged."""
    with PoolExecutor(2) as ex:
        killed = []

        def killer():
            t_end = time.time() + 60
            while time.time() < t_end and not list((tmp_path / "sections").glob("*.npz")):
                time.sleep(0.02)
            while time.time() < t_end and not ex.busy_pids():
                time.sleep(0.01)
            pid = ex.busy_pids()[0]
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

        th = threading.Thread(target=killer, daemon=True)
        th.start()
        run = run_line(small_line, tmp_path, ex)
        th.join(5)
        assert killed and killed[0] not in ex.pids and ex.replaced == 1
    assert not run.failed and sorted(run.results) == list(range(len(small_line.sections)))
    # only the killed worker's section (none if it had just finished one when the signal came)
    assert len(run.retried) <= 1
    _same(serial_results, run.results)


def test_a_pool_worker_that_dies_fails_only_its_own_task():
    from track_twin.scenario.executors import WorkerLost

    with PoolExecutor(2) as ex:
        a, b = ex.submit(time.sleep, 30.0), ex.submit(time.sleep, 30.0)
        t_end = time.time() + 20
        while len(ex.busy_pids()) < 2 and time.time() < t_end:
            time.sleep(0.01)
        victim = ex.busy_pids()[0]
        t0 = time.perf_counter()
        os.kill(victim, signal.SIGKILL)
        done, _ = ex.wait_first([a, b])
        assert time.perf_counter() - t0 < 10.0
        (lost,) = done
        with pytest.raises(WorkerLost, match=f"worker process {victim} died"):
            lost.result()
        other = b if lost is a else a
        assert not other.done()  # the other worker's task goes on
        assert ex.submit(abs, -3).result(timeout=20) == 3  # on the new worker
        assert victim not in ex.pids and len(ex.pids) == 2 and ex.replaced == 1


def test_the_line_figure_gives_dates_when_the_sections_share_a_traffic(small_line, serial_results, tmp_path):
    from track_twin.scenario.line_run import line_figure, line_traffic

    rows = segment_rows(small_line, serial_results)
    assert line_traffic(serial_results) is None  # no traffic rate in the config: cycles only
    dated = {i: {**r, "traffic_rate": 2.0e4, "start_date": "2026-01-01"} for i, r in serial_results.items()}
    assert line_traffic(dated) == (2.0e4, "2026-01-01")
    assert line_traffic({**dated, 0: serial_results[0]}) is None  # not shared: no one date axis
    path = line_figure(rows, tmp_path / "line.png", traffic=line_traffic(dated))
    assert path.stat().st_size > 10_000
