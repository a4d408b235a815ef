"""``track-twin line predict``: the settlement prediction of a whole line, section by section."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from ...core.errors import InputError
from ..api import Progress, add_json, check_output_dir, emit, number

HELP = "predict a whole line as many sections (local processes or a Dask cluster)"
DESCRIPTION = (
    "Cut a line into sections (a line config listing them, or a survey / x_m,level_m profile "
    "longer than the model cut into overlapping windows kept over their central part), predict "
    "each one on N local processes or on Dask, keep each finished section under DIR/sections/ "
    "(a rerun skips them), and merge them into DIR/segments.csv (one row per 200 m segment) and "
    "DIR/line.png."
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="line_command", metavar="COMMAND", parser_class=type(parser))
    p = sub.add_parser("predict", help="predict every section of a line and merge them",
                       description=DESCRIPTION)
    p.add_argument("line", nargs="?", metavar="LINE.yaml", help="line config (line, config, sections)")
    p.add_argument("--profile", metavar="PROFILE.csv",
                   help="survey or x_m,level_m CSV on the chainage, longer than the model: cut into windows")
    p.add_argument("--config", metavar="FILE.yaml", help="with --profile: the config of every section")
    p.add_argument("--section-m", type=number(1.0, 1e4, unit="m"), default=100.0, metavar="M",
                   help="with --profile: length kept per section, m (default 100)")
    p.add_argument("--overlap-m", type=number(0.0, 1e4, unit="m"), default=None, metavar="M",
                   help="with --profile: lead-in, the wheel run before what is kept, m (default 100: "
                   "the vehicle's start transient decays over about 46 m)")
    p.add_argument("--tail-m", type=number(0.0, 1e3, unit="m"), default=None, metavar="M",
                   help="with --profile: wheel run after what is kept, m (default 20)")
    p.add_argument("--seed", type=number(0, 2**32 - 1, integer=True), default=0,
                   help="with --profile: line seed (default 0)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--workers", type=number(1, 4096, integer=True), default=1, metavar="N",
                   help="worker processes (default 1: in this process)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--dask", action="store_true", help="run on a Dask LocalCluster of --workers processes")
    g.add_argument("--scheduler", metavar="ADDRESS", help="run on an existing Dask cluster (tcp://host:8786)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_json(p)


def _bar(args, total: int):
    bar = Progress(total, "line: sections", enabled=not args.quiet)
    t0 = time.perf_counter()
    first = {}

    def update(done: int, total_: int, now: int) -> None:
        first.setdefault("done", done)
        dt = time.perf_counter() - t0
        if now and dt > 0:
            rate = now / dt
            left = (total_ - done) / rate
            bar.update(done, f"{rate * 60:.1f} sections/min, {left:.0f} s left")
        else:
            bar.update(done, "")

    return update


def run(args: argparse.Namespace) -> int:
    if args.line_command != "predict":
        raise InputError("give a command: track-twin line predict ...")
    from ...scenario.executors import make_executor
    from ...scenario.line import DEFAULT_OVERLAP_M, DEFAULT_TAIL_M, load_line, sections_from_profile
    from ...scenario.line_run import line_figure, line_traffic, run_line, segment_rows, write_segments_csv

    if (args.line is None) == (args.profile is None):
        raise InputError("give a line config LINE.yaml or --profile PROFILE.csv (one of them)")
    out = check_output_dir(args.out, flag="--out")
    if args.profile is not None:
        from ...scenario.config import load_config

        line = sections_from_profile(
            args.profile, load_config(args.config), section_m=args.section_m,
            overlap_m=DEFAULT_OVERLAP_M if args.overlap_m is None else args.overlap_m,
            tail_m=DEFAULT_TAIL_M if args.tail_m is None else args.tail_m,
            seed=args.seed, name=Path(args.profile).stem)
    else:
        if args.config:
            raise InputError("--config goes with --profile; a line config holds its own `config`")
        if args.overlap_m is not None or args.tail_m is not None:
            raise InputError("--overlap-m and --tail-m go with --profile; a line config sets "
                             "`line.overlap_m` and `line.tail_m`")
        line = load_line(args.line)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    executor = make_executor(args.workers, dask=args.dask, scheduler=args.scheduler)
    try:
        with executor:
            lr = run_line(line, out, executor, progress=_bar(args, len(line.sections)))
    except KeyboardInterrupt:
        kept = len(list((out / "sections").glob("*.npz")))
        sys.stderr.write(f"track-twin: interrupted; {kept} finished section(s) kept under {out}/sections "
                         "(rerun to go on)\n")
        return 130
    rows = segment_rows(line, lr.results)
    seg = write_segments_csv(out / "segments.csv", rows)
    fig = (line_figure(rows, out / "line.png", f"{line.name}: SD of D1 and cycles to IL",
                       traffic=line_traffic(lr.results)) if rows else None)
    wall = time.perf_counter() - t0
    failed = [{"section": s.index, "km_from": s.keep_from_m / 1000, "km_to": s.keep_to_m / 1000,
               "reason": lr.failed[s.index]} for s in line.sections if s.index in lr.failed]
    result = {
        "line": line.name, "sections": len(line.sections), "computed": len(lr.computed),
        "skipped": len(lr.skipped), "retried": len(lr.retried), "failed": failed,
        "executor": executor.describe(), "km_from": line.from_m / 1000, "km_to": line.to_m / 1000,
        "segments": len(rows), "segments_csv": str(seg), "figure": None if fig is None else str(fig),
        "wall_time_s": wall,
    }
    lines = [f"line {line.name}: km {line.from_m / 1000:.3f}-{line.to_m / 1000:.3f}, {len(line.sections)} sections "
             f"({len(lr.computed)} computed, {len(lr.skipped)} already done, {len(lr.retried)} retried) "
             f"on {executor.describe()} in {wall:.1f} s",
             f"segments: {seg} ({len(rows)} rows)" + (f", figure {fig}" if fig else "")]
    lines += [f"FAILED section {f['section']} (km {f['km_from']:.3f}-{f['km_to']:.3f}): {f['reason']}" for f in failed]
    emit(args, result, lines)
    for f in failed:
        if args.json:
            sys.stderr.write(f"track-twin: section {f['section']} (km {f['km_from']:.3f}-{f['km_to']:.3f}) "
                             f"failed: {f['reason']}\n")
    return 1 if failed else 0
