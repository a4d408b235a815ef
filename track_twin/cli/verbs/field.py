"""``track-twin field simulate``: a synthetic measured run with its hidden truth beside it."""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path

from ...core.errors import InputError
from ..api import Progress, add_json, check_output_dir, emit

HELP = "synthetic measured runs: surveys, wayside sensors and train events from a hidden truth"
DESCRIPTION = (
    "field simulate: run the twin's physics under a hidden 'truth' (other Guerin coefficients, a "
    "ballast stiffness varying along the track with one weak sleeper, survey and sensor noise, "
    "chainage offsets between surveys, gaps) and write what a field campaign would measure: a "
    "rosbag2 bag of /field/survey, /field/sensors and /field/train_events in DIR, the same data "
    "as CSVs in DIR/csv/, and the truth in DIR/truth.yaml. Same seed, same bits."
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="action", metavar="ACTION", parser_class=type(parser))
    sim = sub.add_parser("simulate", help="write a synthetic measured run into DIR", description=DESCRIPTION)
    sim.add_argument("--out", metavar="DIR", required=True, help="new (or empty) directory for the run")
    sim.add_argument("--seed", type=int, default=1, help="seed of the truth and of the measurement errors (default 1)")
    sim.add_argument("--days", type=int, default=365, help="days of traffic (default 365)")
    sim.add_argument("--trains-per-day", type=int, default=100, help="trains a day, 32 axles each (default 100)")
    sim.add_argument("--speed-band-kmh", type=float, nargs=2, default=(290.0, 310.0), metavar=("LOW", "HIGH"),
                     help="train speeds, uniform in this band (km/h; default 290 310)")
    sim.add_argument("--increments", type=int, default=3,
                     help="blocks of cycles, one passage each, between two surveys (default 3)")
    sim.add_argument("--rail-sensors", action="store_true",
                     help="also record rail displacement (R01) and rail-seat load (P01, P02) sensors")
    add_json(sim)


def _simulate(args: argparse.Namespace) -> int:
    from ...bag.measured import write_measured_bag
    from ...bag.qos import dump_yaml
    from ...scenario.field_simulation import SimulationSettings, simulate_run, write_run_csvs

    out = Path(args.out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise InputError(f"--out {out} already exists and is not empty")
    check_output_dir(args.out, flag="--out")  # writable, before the simulation runs
    settings = SimulationSettings(seed=args.seed, days=args.days, trains_per_day=args.trains_per_day,
                                  speed_band_kmh=tuple(args.speed_band_kmh), increments=args.increments,
                                  rail_sensors=args.rail_sensors)
    t0 = time.perf_counter()
    prog = Progress(3 * settings.increments + 4, "field simulate: passages", enabled=not args.json)
    run = simulate_run(settings, progress=lambda done, total, note: prog.update(done, note))
    counts = write_measured_bag(out, surveys=run.surveys, sensors=run.sensors, events=run.events)
    files = write_run_csvs(run, out / "csv")
    command = (f"track-twin field simulate --out {shlex.quote(str(out))} --seed {settings.seed} --days {settings.days} "
               f"--trains-per-day {settings.trains_per_day} --speed-band-kmh {settings.speed_band_kmh[0]:g} "
               f"{settings.speed_band_kmh[1]:g} --increments {settings.increments}"
               + (" --rail-sensors" if settings.rail_sensors else ""))
    truth = {"command": command, **run.truth}
    (out / "truth.yaml").write_text(
        "# The hidden truth of a synthetic measured run (SI units unless a key says otherwise).\n"
        + dump_yaml(truth), encoding="utf-8")
    wall = time.perf_counter() - t0
    result = {"out": str(out), "bag_topics": counts, "csv": files, "truth": str(out / "truth.yaml"),
              "trains": len(run.events), "load_cycles": run.events.total_cycles,
              "surveys": [sv.date.isoformat() for sv in run.surveys],
              "recorded_passages": len(run.sensors.passages), "wall_time_s": wall}
    lines = [
        f"wrote {out}/: a measured-run bag ({sum(counts.values())} messages: "
        + ", ".join(f"{n} on {t}" for t, n in counts.items()) + ")",
        f"  traffic:   {len(run.events):,} trains, {run.events.total_cycles:,} load cycles, "
        f"{run.survey_times[0].date()} to {run.survey_times[-1].date()}",
        f"  surveys:   {', '.join(sv.date.isoformat() for sv in run.surveys)} (CSVs in {out}/csv/)",
        f"  sensors:   {len(run.sensors.table)} sensors ({', '.join(run.sensors.table.ids)}), "
        f"{len(run.sensors.passages)} recorded passages at {run.sensors.passages[0].sample_rate_hz:g} Hz",
        f"  truth:     {out}/truth.yaml (keep it away from whatever is being tested)",
        f"  wall time: {wall:.1f} s",
    ]
    emit(args, result, lines)
    return 0


def run(args: argparse.Namespace) -> int:
    if getattr(args, "action", None) == "simulate":
        return _simulate(args)
    sys.stderr.write("track-twin field: error: choose an action: simulate\n")
    return 1
