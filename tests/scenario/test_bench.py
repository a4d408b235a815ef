"""`track-twin bench --quick` prints every figure the README quotes (keys, not timings:
speed is measured by the benchmark, not asserted by tests)."""

from __future__ import annotations

import json

from track_twin.cli import main
from track_twin.core.passage import kernel_available


def test_bench_quick_prints_every_case(capsys):
    assert main(["bench", "--quick", "--repeat", "1"]) == 0
    out = json.loads(capsys.readouterr().out)
    for case in ("moving_force", "coupled"):
        entry = out[case]
        assert entry["numpy"]["steps"] == 400
        if out["kernel_built"]:
            c = entry["c"]
            assert c["steps"] == 400 and c["wall_time_s"] > 0 and c["warm_wall_time_s"] > 0
            # the compiled and the reference loop compute the same passage
            assert entry["max_force_rel_diff"] < 1e-12
    assert out["train"]["wheels"] == 32
    p3 = out["passage_3d"]
    assert p3["contacts"] == 8 and p3["steps"] > 0 and p3["ratio_3d_over_2d"] > 0
    assert p3["backend_3d"] == ("numpy-3d+kernel" if kernel_available() else "numpy-3d")
    assert out["prediction"]["iterations"] == 2 and out["prediction"]["load_cycles"] == 1e5
    v = out["voids"]
    # a void-free track takes today's path (timed, not asserted); one void runs in the kernel
    # when it is built, and computes the numpy reference's passage
    assert v["ratio_void_free"] > 0 and v["max_void_m"] > 5e-4
    assert v["one_void_backend"] == ("c-voids" if out["kernel_built"] else "numpy-voids")
    assert 0 < v["one_void_open_steps"] < v["steps"]
    if out["kernel_built"]:
        assert v["max_force_rel_diff"] < 1e-12


def test_survey_import_register_case_recovers_the_offset():
    from track_twin.scenario.bench import survey_import_register_case

    out = survey_import_register_case(length_m=400.0)
    assert abs(out["offset_found_m"] - out["offset_imposed_m"]) < 0.25
    assert out["wall_time_s"] > 0 and len(out["import_s"]) == 2
