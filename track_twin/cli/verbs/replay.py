"""``track-twin replay``: a measured run replayed against the twin's predictions."""

from __future__ import annotations

import argparse
import datetime as dt
import json
import sys
import time
from pathlib import Path

from ...core.errors import InputError
from ..api import add_config, add_json, check_output_dir, config_of, emit, to_json

HELP = "replay a measured-run bag against the twin's predictions (sensor residuals, geometry per survey)"
DESCRIPTION = (
    "replay: the measured train events drive the settlement loop (one axle = one load cycle; the "
    "trains between two surveys in --increments blocks, one passage each at the block's measured "
    "speed and axle load); at each recorded wayside passage the sensor signals are predicted and "
    "compared (peak and RMS error per sensor, time-aligned), at each survey the geometry (SD of D1 "
    "per segment, D1 max, D1 correlation after registration). --assimilate resets the twin's "
    "geometry to each survey. Writes DIR/bag (the measured topics and the predictions side by "
    "side), DIR/replay.json and figures. Runs in one process (not through the ROS graph); Ctrl-C "
    "keeps what was computed."
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", metavar="BAG", help="measured-run bag (/field/survey and /field/train_events; "
                        "/field/sensors optional)")
    add_config(parser)
    parser.add_argument("--truth", metavar="TRUTH.yaml",
                        help="predict with a synthetic run's truth (its law, config and per-sleeper support "
                        "stiffness) instead of --config: the check that a right model leaves the noise")
    parser.add_argument("--assimilate", action="store_true",
                        help="reset the twin's geometry to each survey (band-passed to the irregularity band)")
    parser.add_argument("--increments", type=int, default=3,
                        help="blocks of trains, one passage each, between two surveys (default 3)")
    parser.add_argument("--rail", choices=("left", "right", "mean"), default="mean",
                        help="survey rail compared and assimilated (default mean)")
    parser.add_argument("--out", metavar="DIR", help="output directory, new or empty (default: BAG_replay)")
    parser.add_argument("--no-figures", action="store_true", help="skip the figures")
    add_json(parser)


def _model(args):
    from ...scenario.replay import model_from_config, model_from_truth

    if args.truth:
        if args.config:
            raise InputError("--truth and --config exclude each other (the truth holds its own config)")
        import yaml

        try:
            truth = yaml.safe_load(Path(args.truth).read_text(encoding="utf-8"))
        except OSError as e:
            raise InputError(f"--truth {args.truth}: cannot read ({e.strerror})") from None
        if not isinstance(truth, dict) or not {"config", "ballast_stiffness"} <= set(truth):
            raise InputError(f"--truth {args.truth}: not a truth.yaml of `track-twin field simulate` "
                             "(needs `config` and `ballast_stiffness`)")
        return model_from_truth(truth)
    return model_from_config(config_of(args), label=args.config or "default config")


def run(args: argparse.Namespace) -> int:
    from ...bag.measured import read_measured_bag
    from ...bag.replay_record import ReplayRecorder
    from ...scenario.replay import REQUIRED_TOPICS, replay

    t0 = time.perf_counter()
    bag = Path(args.bag)
    out = Path(args.out) if args.out else bag.parent / (bag.name.rstrip("/") + "_replay")
    check_output_dir(str(out), flag="--out")
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise InputError(f"--out {out} already exists and is not empty")
    model = _model(args)
    measured = read_measured_bag(bag, require=REQUIRED_TOPICS)
    t_read = time.perf_counter() - t0
    out.mkdir(parents=True, exist_ok=True)
    lines_live = [] if args.json else None

    def progress(text):
        if not args.json:
            sys.stderr.write(f"track-twin replay: {text}\n")

    result_holder = {}
    interrupted = False
    rec = ReplayRecorder(bag, out / "bag")
    try:
        try:
            result = replay(measured, model, assimilate=args.assimilate, increments=args.increments, rail=args.rail,
                            on_record=rec.record, progress=progress)
            result_holder["r"] = result
            rec.finish()
        except KeyboardInterrupt:
            interrupted = True
    finally:
        rec.close()
    counts = dict(rec.counts)
    if interrupted:
        (out / "replay.json").write_text(to_json({"complete": False, "stopped": "interrupted (SIGINT)",
                                                  "bag": str(out / "bag"), "topics": counts}) + "\n")
        sys.stderr.write(f"track-twin replay: interrupted; {out / 'bag'} keeps the {sum(counts.values())} messages "
                         "recorded so far\n")
        raise KeyboardInterrupt
    result = result_holder["r"]
    figures = [] if args.no_figures else __import__(
        "track_twin.scenario.replay_figures", fromlist=["replay_figures"]).replay_figures(result, measured, out, model.band_m)
    wall = time.perf_counter() - t0
    report = {**result.to_dict(), "bag": str(out / "bag"), "topics": counts, "figures": figures,
              "measured_bag": str(bag), "wall_time_s": wall, "read_time_s": t_read}
    (out / "replay.json").write_text(to_json(report) + "\n")
    lines = [f"replayed {bag} against the {result.model} model{' (assimilating the surveys)' if args.assimilate else ''}: "
             f"{len(measured.events):,} trains, N = {result.cycles:,.0f} cycles in {len(result.blocks)} blocks, "
             f"max settlement {1e3 * result.settlement_max_m:.3f} mm"]
    for p in result.passages:
        lines.append(f"  passage {p.passage}: RMS error " + ", ".join(
            f"{s.sensor_id} {_fmt(s)}" for s in p.sensors) + f" (lag {1e3 * p.lag_s:.1f} ms)")
    for s, o in zip(result.surveys, result.survey_offsets_m):
        lines.append(f"  survey {s.date}: SD of D1 " + ", ".join(
            f"{1e3 * a:.3f}/{1e3 * b:.3f} mm ({100 * e:+.1f} %)" for a, b, e in
            zip(s.sd_measured_m, s.sd_predicted_m, s.sd_relative_error))
            + f" measured/predicted, D1 max {1e3 * s.d1_max_measured_m:.2f}/{1e3 * s.d1_max_predicted_m:.2f} mm, "
            f"correlation {s.d1_correlation:.3f}, offset {o:+.3f} m")
    lines += [f"  note: {n}" for n in result.notes]
    lines.append(f"  bag:       {out / 'bag'}/ ({sum(counts.values())} messages: " + ", ".join(
        f"{v} on {k}" for k, v in sorted(counts.items())) + ")")
    lines.append(f"  report:    {out / 'replay.json'}" + (f"; figures {', '.join(figures)}" if figures else ""))
    lines.append(f"  wall time: {wall:.1f} s (reading the bag {t_read:.1f} s)")
    emit(args, report, lines)
    return 0


def _fmt(s) -> str:
    if s.quantity == "acceleration":
        return f"{s.rms_error:.3f} m/s^2"
    if s.quantity == "rail_seat_load":
        return f"{s.rms_error / 1e3:.2f} kN"
    return f"{1e6 * s.rms_error:.1f} um"
