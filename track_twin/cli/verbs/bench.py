"""``track-twin bench``: benchmark figures of the hot paths, as JSON."""

from __future__ import annotations

import argparse

from ..api import number, to_json

HELP = "benchmark the passage kernel, the train and the prediction (JSON on stdout)"
DESCRIPTION = (
    "Time the reference cases (moving force and coupled 1/4 bogie on the paper's track at "
    "360 km/h, the ICE3 train at 300 km/h, the paper's full prediction) with the compiled kernel "
    "and, as the baseline measured in the same run, the numpy reference loop."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--quick", action="store_true", help="short cases (seconds; for checks, not figures)")
    p.add_argument("--repeat", type=number(1, 1000, integer=True), default=7, help="repetitions of the kernel cases (best kept)")


def run(args: argparse.Namespace) -> int:
    from ...scenario.bench import run_benchmarks

    print(to_json(run_benchmarks(quick=args.quick, repeat=args.repeat)))
    return 0
