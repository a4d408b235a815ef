"""``track-twin survey``: measured track geometry — import an export, register two surveys.

``import`` reads any delimited text export of an inspection car or trolley (any encoding,
km/m chainage columns, mm or m, up or down, ascending or descending) into the project's
survey CSV, as a YAML format file describes it (``config/survey_format.example.yaml``).

``register`` finds the chainage offset that lines one survey up with another by
cross-correlating their D1-band (3-25 m) levels, refined below one sample.
"""

from __future__ import annotations

import argparse

from ...core.errors import InputError
from ..api import add_json, emit

HELP = "import a survey export into the survey CSV, or register two surveys on chainage"
DESCRIPTION = __doc__.split("\n\n")[0]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="action", metavar="ACTION", parser_class=type(parser))

    i = sub.add_parser("import", help="read a delimited text export into a survey CSV",
                       description="Read a survey export (any delimited text) into the project's "
                       "survey CSV: chainage ascending in m, left/right level in m positive up, "
                       "NaN for missing samples, metadata header. Repeated chainage, rows missing "
                       "over more than max_gap_m and levels beyond +/-0.1 m are errors naming the line.")
    i.add_argument("file", metavar="FILE", help="the export (text)")
    i.add_argument("--format", required=True, metavar="FORMAT.yaml",
                   help="layout of the export (see config/survey_format.example.yaml)")
    i.add_argument("--out", required=True, metavar="SURVEY.csv", help="survey CSV written")
    i.add_argument("--line-id", metavar="ID", help="line identifier (overrides the format file)")
    i.add_argument("--track-id", metavar="ID", help="track identifier (overrides the format file)")
    i.add_argument("--date", metavar="YYYY-MM-DD", help="day of the survey (overrides the format file)")
    i.add_argument("--source", metavar="TEXT", help="provenance (default: the file name)")
    add_json(i)
    i.set_defaults(_action=run_import)

    r = sub.add_parser("register", help="chainage offset lining OTHER up with REF",
                       description="Chainage offset (m) to add to OTHER's chainage so that it lines "
                       "up with REF: normalised cross-correlation of the D1-band (3-25 m) levels, "
                       "refined below one sample by a parabola through the peak. Refuses surveys "
                       "that overlap too little or correlate too weakly to trust.")
    r.add_argument("ref", metavar="REF.csv", help="reference survey CSV")
    r.add_argument("other", metavar="OTHER.csv", help="survey CSV to line up")
    r.add_argument("--rail", choices=("left", "right", "mean"), default="mean",
                   help="level correlated (default mean of both rails)")
    r.add_argument("--search-m", type=float, default=20.0, metavar="M",
                   help="offsets searched: -M..+M m (default 20)")
    r.add_argument("--min-overlap-m", type=float, default=100.0, metavar="M",
                   help="least common chainage at every offset, m (default 100)")
    r.add_argument("--min-correlation", type=float, default=0.5, metavar="R",
                   help="floor of the correlation accepted (default 0.5)")
    r.add_argument("--out", metavar="SHIFTED.csv", help="write OTHER with the offset applied")
    add_json(r)
    r.set_defaults(_action=run_register)


def run(args: argparse.Namespace) -> int:
    action = getattr(args, "_action", None)
    if action is None:
        raise InputError("choose an action: import or register (see --help)")
    return action(args)


def _km(m: float) -> str:
    return f"{m / 1000:.4f}"


def run_import(args: argparse.Namespace) -> int:
    from ...field.survey import write_survey_csv
    from ...field.survey_import import import_survey
    from ...scenario.survey_format import load_format

    fmt = load_format(args.format)
    survey, report = import_survey(args.file, fmt, metadata={
        "line_id": args.line_id, "track_id": args.track_id, "date": args.date, "source": args.source})
    try:
        write_survey_csv(args.out, survey)
    except OSError as e:
        raise InputError(f"cannot write {args.out}: {e.strerror}") from None
    result = {
        "out": args.out, "n_samples": survey.n, "start_m": survey.start_m, "end_m": survey.end_m,
        "step_m": survey.step_m, "rails": list(survey.rails), **survey.metadata(), "import": report.to_dict(),
    }
    lines = [
        f"wrote {args.out}: {survey.n} samples, km {_km(survey.start_m)}-{_km(survey.end_m)} at "
        f"{survey.step_m:g} m, rails {', '.join(survey.rails)} (level m, positive up)",
        f"  {report.rows} data rows read from {args.file} ({fmt.encoding}, level in {fmt.level_unit} "
        f"positive {fmt.level_sign})",
        *[f"  {line}" for line in report.lines()],
    ]
    meta = {k: v for k, v in survey.metadata().items() if k in ("line_id", "track_id", "date", "source") and v}
    if meta:
        lines.append("  " + ", ".join(f"{k} {v}" for k, v in meta.items()))
    emit(args, result, lines)
    return 0


def run_register(args: argparse.Namespace) -> int:
    from ...field.registration import register
    from ...field.survey import read_survey_csv, write_survey_csv

    ref = read_survey_csv(args.ref)
    other = read_survey_csv(args.other)
    reg = register(ref, other, rail=args.rail, search_m=args.search_m,
                   min_overlap_m=args.min_overlap_m, min_correlation=args.min_correlation)
    result = {"ref": args.ref, "other": args.other, **reg.to_dict()}
    lines = [
        f"offset {reg.offset_m:+.3f} m: add it to {args.other}'s chainage to line it up with {args.ref}",
        f"  correlation {reg.correlation:.3f} at the offset, {reg.correlation_unshifted:.3f} unshifted "
        f"({args.rail} rail, D1 band 3-25 m, step {reg.step_m:g} m, searched ±{reg.search_m:g} m)",
        f"  common chainage {reg.overlap_m:.1f} m; accepted above {reg.threshold:.2f} (unrelated profiles "
        f"of this overlap: ±{reg.null_sd:.3f}, {reg.n_effective:.0f} independent samples)",
    ]
    if args.out:
        write_survey_csv(args.out, other.shifted(reg.offset_m))
        result["out"] = args.out
        lines.append(f"  wrote {args.out} (OTHER shifted by {reg.offset_m:+.3f} m)")
    emit(args, result, lines)
    return 0
