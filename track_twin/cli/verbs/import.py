"""``track-twin import``: a measured-run bag from survey, sensor and train-event CSVs."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from ...core.errors import InputError
from ..api import add_json, check_output_dir, emit

HELP = "build a measured-run bag from survey CSVs, a sensor CSV with its sensor table and train events"
DESCRIPTION = (
    "Build a rosbag2 MCAP bag of a measured run: every survey CSV on /field/survey (latched), "
    "the sensor CSV's passages on /field/sensors, the train events on /field/train_events, "
    "each message stamped with the time it was measured. The surveys set the section: a sensor "
    "whose chainage is outside them is refused, as are time running backwards, missing sensor "
    "samples (unless --allow-missing) and surveys without a date."
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--surveys", nargs="+", required=True, metavar="SURVEY.csv",
                        help="survey CSVs (the project's format, see `track-twin survey import`)")
    parser.add_argument("--events", required=True, metavar="EVENTS.csv", help="train-event CSV")
    parser.add_argument("--sensors", metavar="SENSORS.csv", help="sensor CSV (time_s + one column per sensor)")
    parser.add_argument("--sensor-table", metavar="TABLE.csv",
                        help="sensor table (sensor_id, chainage_m, quantity, unit); required with --sensors")
    parser.add_argument("--allow-missing", action="store_true",
                        help="keep missing sensor samples as NaN instead of refusing the sensor CSV")
    parser.add_argument("--out", required=True, metavar="BAG", help="bag directory to create (new or empty)")
    add_json(parser)


def run(args: argparse.Namespace) -> int:
    from ...bag.measured import survey_time, write_measured_bag
    from ...field.sensors import read_sensor_csv, read_sensor_table
    from ...field.survey import read_survey_csv
    from ...field.traffic import read_train_events_csv

    t0 = time.perf_counter()
    if (args.sensors is None) != (args.sensor_table is None):
        raise InputError("--sensors and --sensor-table go together (the table says what each column is)")
    out = Path(args.out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise InputError(f"--out {out} already exists and is not empty")
    check_output_dir(args.out, flag="--out")  # writable, before the files are read
    surveys = [read_survey_csv(p) for p in args.surveys]
    for p, s in zip(args.surveys, surveys):
        if s.date is None:
            raise InputError(f"{p}: the survey has no date (a '# date: YYYY-MM-DD' line); it cannot be placed in the run")
    surveys.sort(key=survey_time)
    start = min(s.start_m for s in surveys)
    end = max(s.end_m for s in surveys)
    events = read_train_events_csv(args.events)
    record = None
    if args.sensors is not None:
        table = read_sensor_table(args.sensor_table)
        try:
            table.check_on_track(start, end, "the surveyed section")
        except InputError as e:
            raise InputError(f"{args.sensor_table}: {e}") from None
        record = read_sensor_csv(args.sensors, table, allow_missing=args.allow_missing)
    counts = write_measured_bag(out, surveys=surveys, sensors=record, events=events)
    wall = time.perf_counter() - t0
    result = {
        "bag": str(out), "topics": counts, "section_m": [start, end],
        "surveys": [s.date.isoformat() for s in surveys], "trains": len(events), "load_cycles": events.total_cycles,
        "sensor_passages": 0 if record is None else len(record.passages), "wall_time_s": wall,
    }
    lines = [
        f"wrote {out}/ ({sum(counts.values())} messages in {wall:.2f} s)",
        f"  /field/survey:        {len(surveys)} surveys ({', '.join(result['surveys'])}), "
        f"chainage {start:.3f} to {end:.3f} m",
        f"  /field/train_events:  {len(events):,} trains, {events.total_cycles:,} load cycles",
    ]
    if record is not None:
        lines.append(f"  /field/sensors:       {len(record.passages)} passages of {len(record.table)} sensors "
                     f"({', '.join(record.table.ids)})")
    emit(args, result, lines)
    return 0
