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
    "side), DIR/replay.json and figures. Runs in one process; with --ros the measured run is then "
    "played into the twin's ROS graph, whose nodes predict it again (the accumulator counting the "
    "measured axles, train_passage and track_response running the passages and the sensors, the "
    "comparison node computing the residuals live, the recorder into DIR/bag; --live serves it "
    "over Foxglove), checked against the one-process predictions. Ctrl-C keeps what was computed "
    "or recorded."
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
    parser.add_argument("--ros", action="store_true",
                        help="then play the measured run into the twin's ROS graph, whose nodes predict it "
                        "(residuals live on /replay/residuals, recorder into DIR/bag); the one-process "
                        "predictions, the reference, go to DIR/predictions")
    parser.add_argument("--namespace", metavar="NS", default=None,
                        help="with --ros: run the graph under this ROS namespace (its nodes and the measured "
                        "topics, e.g. /section_98 -> /section_98/field/survey)")
    parser.add_argument("--rate", type=float, default=None, metavar="R",
                        help="with --ros: speed factor on the measured time (default: the run in "
                        f"{ROS_PLAY_S:g} s of playback, longer to stay under {ROS_MAX_MSG_S:g} messages/s)")
    from ...live.launch import add_live_arguments

    add_live_arguments(parser)
    add_json(parser)


#: Shortest playback of the measured run with --ros and no --rate (s).
ROS_PLAY_S = 20.0
#: Messages a second the default rate stays under: faster, the recorder misses train events
#: (measured here: at rate 0 it kept 3 269 of 36 500 played in 1.3 s; at 1 825/s, 33 473).
ROS_MAX_MSG_S = 800.0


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
    if not args.ros and (args.rate is not None or args.live or args.namespace is not None):
        raise InputError("--rate, --live and --namespace need --ros (the one-process replay has no graph to play or watch)")
    if args.namespace is not None:
        from ...ros_env import normalize_namespace

        try:
            args.namespace = normalize_namespace(args.namespace)
        except ValueError as e:
            raise InputError(f"--namespace: {e}") from None
    if args.rate is not None and not (args.rate > 0 and args.rate < 1e9):
        raise InputError(f"--rate must be > 0 and < 1e9, got {args.rate:g}")
    live = {}
    if args.ros:
        from ...live.launch import live_children

        live = live_children(args)  # {} without --live; the extra and the ports checked before anything runs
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
    engine_bag = out / ("predictions" if args.ros else "bag")
    rec = ReplayRecorder(bag, engine_bag)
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
                                                  "bag": str(engine_bag), "topics": counts}) + "\n")
        sys.stderr.write(f"track-twin replay: interrupted; {engine_bag} keeps the {sum(counts.values())} messages "
                         "recorded so far\n")
        raise KeyboardInterrupt
    result = result_holder["r"]
    graph = None
    if args.ros:
        graph = _run_graph(args, bag, engine_bag, out, measured, live, progress, model)
        if graph["code"] != 0:
            (out / "replay.json").write_text(to_json({**result.to_dict(), "complete": False, "graph": graph,
                                                      "predictions": str(engine_bag)}) + "\n")
            return graph["code"]
    figures = [] if args.no_figures else __import__(
        "track_twin.scenario.replay_figures", fromlist=["replay_figures"]).replay_figures(result, measured, out, model.band_m)
    wall = time.perf_counter() - t0
    report = {**result.to_dict(), "bag": str(out / "bag"), "topics": counts, "figures": figures,
              "measured_bag": str(bag), "wall_time_s": wall, "read_time_s": t_read}
    if graph is not None:
        report.update({"predictions": str(engine_bag), "graph": graph})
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
    lines.append(f"  {'predictions' if graph else 'bag'}:{'' if graph else '      '} {engine_bag}/ "
                 f"({sum(counts.values())} messages: " + ", ".join(f"{v} on {k}" for k, v in sorted(counts.items())) + ")")
    if graph is not None:
        lines.append(f"  graph bag:   {out / 'bag'}/ ({sum(graph['topics'].values())} messages: " + ", ".join(
            f"{v} on {k}" for k, v in sorted(graph["topics"].items())) + f"); played at rate {graph['rate']:g} "
            f"in {graph['timings'].get('loop_s', 0.0):.1f} s")
        diffs = graph["prediction_differences"]
        lines.append("  graph = engine: predictions " + (", ".join(f"{k} {v:.1e}" for k, v in sorted(diffs.items()))
                     or "none to compare") + f" (relative; tolerance {PREDICTION_RTOL:g}): "
                     f"{'yes' if graph['predictions_match'] else 'NO'}; residuals {'yes' if graph['residuals_match'] else 'NO'}")
        lines += [f"  graph note: {n}" for n in graph["notes"]]
    lines.append(f"  report:    {out / 'replay.json'}" + (f"; figures {', '.join(figures)}" if figures else ""))
    lines.append(f"  wall time: {wall:.1f} s (reading the bag {t_read:.1f} s)")
    emit(args, report, lines)
    return 0


def _run_graph(args, bag: Path, engine_bag: Path, out: Path, measured, live: dict, progress, model) -> dict:
    """Play the measured bag into the twin's ROS graph
    (:class:`~track_twin.nodes.replay_launcher.ReplayGraphLauncher`), recorded into ``out/bag``;
    returns its outcome, the recorded counts and whether the graph's predictions and residuals
    are the engine's (``engine_bag``)."""
    from ...bag.reader import BagReader
    from ...nodes.replay_launcher import ReplayGraphLauncher
    from ...ros_env import ros_env

    from ...scenario.replay import replay_plan

    with BagReader(bag) as r:
        span_s = max((r.end_ns - r.start_ns) / 1e9, 1e-3)
        n_msgs = sum(t.message_count for t in r.topics.values())
    rate = args.rate if args.rate is not None else span_s / max(ROS_PLAY_S, n_msgs / ROS_MAX_MSG_S)
    notes = []
    if n_msgs * rate / span_s > ROS_MAX_MSG_S:
        notes.append(f"{n_msgs * rate / span_s:,.0f} messages/s at rate {rate:g}: above ~{ROS_MAX_MSG_S:,.0f} the "
                     "recorder may miss train events")
    live_args = {n: cmd + ["-p", "all_topics:=true"] for n, cmd in live.items()}
    # the nodes predict with the engine's model: the config, or the truth file itself
    model_file = args.truth or args.config
    assimilate = {"rail": args.rail, "search_m": 5.0, "band_m": model.band_m} if args.assimilate else None
    plan = replay_plan(measured, increments=args.increments, assimilate=assimilate)
    launcher = ReplayGraphLauncher(bag, plan, out / "replay_plan.json",
                                   rate, str(Path(model_file).resolve()) if model_file else None,
                                   out / "bag", out / "logs", ros_env(), extra_children=live_args,
                                   extra_waits={n: ("replay/residuals",) for n in live_args},
                                   namespace=args.namespace or "/",
                                   extra_args={"comparison": ["-p", f"rail:={args.rail}"]},
                                   timeout_s=max(60.0, 3.0 * span_s / rate + 30.0))
    if live:
        from ...live.launch import live_urls

        launcher.say(live_urls(args))
    outcome = launcher.run()
    info = {"code": outcome.code, "reason": outcome.reason, "rate": rate, "run_id": outcome.run_id,
            "namespace": outcome.namespace, "timings": outcome.timings, "notes": notes, "topics": {},
            "residuals_match": False, "predictions_match": False, "prediction_differences": {}}
    bag_out = out / "bag" if (out / "bag" / "metadata.yaml").is_file() else outcome.recovered
    if bag_out is not None and Path(bag_out).exists():
        with BagReader(bag_out) as r:
            info["topics"] = {n: t.message_count for n, t in r.topics.items()}
        info["residuals_match"] = residuals_match(engine_bag, bag_out, ns=launcher.resolve(""))
        info["prediction_differences"] = prediction_differences(engine_bag, bag_out, ns=launcher.resolve(""))
        info["predictions_match"] = bool(info["prediction_differences"]) and all(
            v <= PREDICTION_RTOL for v in info["prediction_differences"].values())
        with BagReader(bag) as r:
            for n, t in r.topics.items():
                got = info["topics"].get(launcher.resolve(n), 0)
                if got != t.message_count:
                    notes.append(f"{n}: {got:,} of the {t.message_count:,} measured messages recorded")
    if outcome.code != 0:
        progress(f"graph stopped: {outcome.reason}; {bag_out} keeps the "
                 f"{sum(info['topics'].values())} messages recorded so far")
    return info


#: Largest relative difference between the graph's predictions and the engine's (module
#: docstring of :func:`prediction_differences`).
PREDICTION_RTOL = 1e-9


def residuals_match(engine_bag, graph_bag, rtol: float = PREDICTION_RTOL, ns: str = "/") -> bool:
    """Whether every residual the graph recorded (``NS/replay/residuals``) equals the engine's of
    the same passage or survey (``/replay/comparison``) within ``rtol`` of the larger of the two
    values and of the passage's or survey's measured peak (a peak error is a difference of two
    near-equal peaks: its own size is no scale for the predictions' agreement)."""
    from ...bag.reader import BagReader

    def table(path, topic):
        out = {}
        with BagReader(path) as r:
            if topic not in r.topics:
                return out
            for m in r.messages([topic]):
                for st in m.decode().status:
                    out[st.name.partition(": ")[2]] = {kv.key: kv.value for kv in st.values}
        return out

    engine = table(engine_bag, "/replay/comparison")
    graph = table(graph_bag, ns.rstrip("/") + "/replay/residuals")
    if not graph or set(graph) - set(engine):
        return False
    for name, vals in graph.items():
        ref = engine[name]
        if set(vals) != set(ref):
            return False
        for k, v in vals.items():
            try:
                a, b = float(v), float(ref[k])
            except ValueError:
                if v != ref[k]:
                    return False
                continue
            scale = max(abs(a), abs(b), *(abs(float(ref[q])) for q in ("peak_measured", "d1_max_measured_m") if q in ref))
            if not (a == b or abs(a - b) <= rtol * scale):
                return False
    return True


def prediction_differences(engine_bag, graph_bag, ns: str = "/") -> dict[str, float]:
    """Largest relative difference of the graph's predictions from the engine's, per kind:
    ``sensors`` (each passage's predicted signals, over its largest magnitude), ``survey`` (the
    predicted level at each survey, over its largest magnitude), ``settlement`` and ``level`` (the
    settlement at each block's start, ``track/geometry`` against ``/replay/geometry``, over the
    largest settlement; the rail level there, over its largest magnitude).  Both run the same functions on the same numbers; the graph's
    deflections come through the track's response to the passage's contact forces, ~1e-15
    relative of the coupled passage's, which the power law and the blocks carry to ~1e-14:
    :data:`PREDICTION_RTOL` (1e-9) leaves room for the platform and nothing else.  A kind
    missing from either bag, or of another count, is absent from the result."""
    import numpy as np

    from ...bag.reader import BagReader

    p = ns.rstrip("/")

    def msgs(path, topic, key):
        with BagReader(path) as r:
            if topic not in r.topics:
                return {}
            return {key(m): m for m in (x.decode() for x in r.messages([topic]))}

    def stamp(m):
        return m.header.stamp.sec * 10**9 + m.header.stamp.nanosec

    def rel(a, b):
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        if a.shape != b.shape:
            return float("inf")
        scale = float(np.max(np.abs(b))) if b.size else 0.0
        return float(np.max(np.abs(a - b)) / scale) if scale > 0 else float(np.max(np.abs(a - b), initial=0.0))

    out = {}
    e, g = msgs(engine_bag, "/replay/sensors", stamp), msgs(graph_bag, f"{p}/replay/sensors", stamp)
    if e and set(e) == set(g):
        out["sensors"] = max(rel(g[k].samples, e[k].samples) for k in e)
    e, g = msgs(engine_bag, "/replay/survey", lambda m: m.date), msgs(graph_bag, f"{p}/replay/survey", lambda m: m.date)
    if e and set(e) == set(g):
        out["survey"] = max(rel(g[k].left_level_m, e[k].left_level_m) for k in e)
    e = msgs(engine_bag, "/replay/geometry", lambda m: m.iteration)
    g = {k: m for k, m in msgs(graph_bag, f"{p}/track/geometry", lambda m: m.iteration).items() if k in e}
    if e and set(e) == set(g):
        tau = max(float(np.max(np.abs(m.settlement_m))) for m in e.values()) or 1.0
        out["settlement"] = max(float(np.max(np.abs(np.asarray(g[k].settlement_m) - np.asarray(e[k].settlement_m))))
                                for k in e) / tau
        out["level"] = max(rel(g[k].level_m, e[k].level_m) for k in e)
    return out


def _fmt(s) -> str:
    if s.quantity == "acceleration":
        return f"{s.rms_error:.3f} m/s^2"
    if s.quantity == "rail_seat_load":
        return f"{s.rms_error / 1e3:.2f} kN"
    return f"{1e6 * s.rms_error:.1f} um"
