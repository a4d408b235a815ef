"""Measured-run bags: surveys, wayside sensor passages and train events as rosbag2 topics.

Topics (every message stamped with the time it was measured, which is also its log time):

=====================  =====================================  ==================================
topic                  type                                   QoS
=====================  =====================================  ==================================
``/field/survey``      ``track_twin_msgs/msg/TrackSurvey``    reliable, transient-local (latched),
                                                              depth 16: a late joiner gets every
                                                              survey of the run
``/field/sensors``     ``track_twin_msgs/msg/WaysideSensors`` reliable, volatile, depth 10
``/field/train_events`` ``track_twin_msgs/msg/TrainEvent``    reliable, volatile, depth 1000:
                                                              replayed fast, a year of trains
                                                              must not be dropped
=====================  =====================================  ==================================

:func:`write_measured_bag` turns the field types (:mod:`track_twin.field`) into such a bag,
:func:`read_measured_bag` turns it back, refusing a bag without a topic the caller needs.
"""

from __future__ import annotations

import datetime as dt
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from ..field.sensors import QUANTITIES, Sensor, SensorPassage, SensorRecord, SensorTable
from ..field.survey import Survey
from ..field.traffic import TrainEvent, TrainEvents
from .errors import BagError
from .qos import profile
from .reader import BagReader
from .types import message_class
from .writer import BagWriter

__all__ = ["FIELD_TOPICS", "MeasuredRun", "FieldTopic", "read_measured_bag", "sensor_passage_of_msg", "survey_of_msg",
           "write_measured_bag"]


@dataclass(frozen=True)
class FieldTopic:
    """One topic of a measured-run bag."""

    name: str
    type: str
    durability: str
    depth: int

    def qos(self) -> list[dict]:
        return [profile(depth=self.depth, reliability="reliable", durability=self.durability)]


SURVEY = FieldTopic("/field/survey", "track_twin_msgs/msg/TrackSurvey", "transient_local", 16)
SENSORS = FieldTopic("/field/sensors", "track_twin_msgs/msg/WaysideSensors", "volatile", 10)
EVENTS = FieldTopic("/field/train_events", "track_twin_msgs/msg/TrainEvent", "volatile", 1000)
FIELD_TOPICS = (SURVEY, SENSORS, EVENTS)
_SI_UNITS = set(QUANTITIES.values())


def _ns(t: dt.datetime) -> int:
    delta = t - dt.datetime(1970, 1, 1, tzinfo=dt.timezone.utc)
    return (delta.days * 86400 + delta.seconds) * 10**9 + delta.microseconds * 1000


def _time(ns: int) -> dt.datetime:
    return dt.datetime(1970, 1, 1, tzinfo=dt.timezone.utc) + dt.timedelta(microseconds=ns // 1000)


def _stamp(msg, ns: int) -> None:
    msg.header.stamp.sec = ns // 10**9
    msg.header.stamp.nanosec = ns % 10**9
    msg.header.frame_id = "line"


def survey_time(survey: Survey) -> dt.datetime:
    """The stamp of a survey: its date at 00:00 UTC (a survey without a date is refused)."""
    if survey.date is None:
        raise BagError(f"survey {survey.source or '(no source)'} has no date: it cannot be placed in the run")
    return dt.datetime(survey.date.year, survey.date.month, survey.date.day, tzinfo=dt.timezone.utc)


def survey_msg(survey: Survey):
    msg = message_class(SURVEY.type)()
    _stamp(msg, _ns(survey_time(survey)))
    msg.line_id, msg.track_id, msg.source = survey.line_id, survey.track_id, survey.source
    msg.date = survey.date.isoformat()
    msg.step_m = float(survey.step_m)
    msg.chainage_m = survey.chainage_m.tolist()
    msg.left_level_m = [] if survey.left_m is None else survey.left_m.tolist()
    msg.right_level_m = [] if survey.right_m is None else survey.right_m.tolist()
    return msg


def sensors_msg(passage: SensorPassage, table: SensorTable):
    msg = message_class(SENSORS.type)()
    _stamp(msg, _ns(passage.start))
    msg.passage = int(passage.index)
    msg.sample_rate_hz = float(passage.sample_rate_hz)
    msg.n_samples = passage.n_samples
    msg.sensor_id = table.ids
    msg.chainage_m = table.chainage_m.tolist()
    msg.quantity = [s.quantity for s in table.sensors]
    msg.unit = [s.si_unit for s in table.sensors]
    msg.samples = np.ascontiguousarray(passage.samples, dtype=float).ravel().tolist()
    return msg


def event_msg(event: TrainEvent, detector_chainage_m: float = math.nan):
    msg = message_class(EVENTS.type)()
    _stamp(msg, _ns(event.time))
    msg.train_type = event.train_type
    msg.speed_m_s = float(event.speed_m_s)
    msg.detector_chainage_m = float(detector_chainage_m)
    msg.axle_position_m = event.axle_position_m.tolist()
    msg.static_axle_load_n = event.static_axle_load_n.tolist()
    return msg


def write_measured_bag(
    bag_dir: str | Path,
    *,
    surveys: Sequence[Survey] = (),
    sensors: SensorRecord | None = None,
    events: TrainEvents | None = None,
) -> dict[str, int]:
    """Write a measured-run bag into ``bag_dir`` (new or empty); returns messages per topic.

    Messages are written in time order (log time = measured time), the surveys first at equal
    stamps, so a player replays them in the order they happened.
    """
    items: list[tuple[int, int, str, object]] = []  # (ns, rank, topic, message)
    for s in surveys:
        items.append((_ns(survey_time(s)), 0, SURVEY.name, survey_msg(s)))
    if sensors is not None:
        for p in sensors.passages:
            items.append((_ns(p.start), 2, SENSORS.name, sensors_msg(p, sensors.table)))
    if events is not None:
        for e in events:
            items.append((_ns(e.time), 1, EVENTS.name, event_msg(e, events.detector_chainage_m)))
    if not items:
        raise BagError("a measured bag needs at least one survey, sensor passage or train event")
    items.sort(key=lambda it: (it[0], it[1]))
    counts: dict[str, int] = {}
    with BagWriter(bag_dir) as w:
        for topic in FIELD_TOPICS:
            if any(it[2] == topic.name for it in items):
                w.add_topic(topic.name, topic.type, topic.qos())
        for ns, _, topic, msg in items:
            w.write_message(topic, msg, log_time_ns=ns, publish_time_ns=ns)
            counts[topic] = counts.get(topic, 0) + 1
    return counts


@dataclass(frozen=True, eq=False)
class MeasuredRun:
    """What a measured-run bag holds, as field types (empty where its topic is absent)."""

    surveys: tuple[Survey, ...]
    sensors: SensorRecord | None
    events: TrainEvents


def survey_of_msg(msg) -> Survey:
    """The :class:`~track_twin.field.survey.Survey` of a ``TrackSurvey`` message."""
    date = dt.date.fromisoformat(msg.date) if msg.date else None
    left = np.asarray(msg.left_level_m, dtype=float) if len(msg.left_level_m) else None
    right = np.asarray(msg.right_level_m, dtype=float) if len(msg.right_level_m) else None
    return Survey(np.asarray(msg.chainage_m, dtype=float), left, right, date=date, line_id=msg.line_id,
                  track_id=msg.track_id, step_m=msg.step_m, source=msg.source)


def sensor_passage_of_msg(msg, index: int) -> tuple[SensorTable, SensorPassage]:
    """The sensor table and the passage (numbered ``index``) of a ``WaysideSensors`` message.

    Raises
    ------
    BagError
        Units that are not SI, or a sample count that does not match the sensors.
    """
    sens = tuple(Sensor(i, c, q, u) for i, c, q, u in zip(msg.sensor_id, msg.chainage_m, msg.quantity, msg.unit))
    if any(u not in _SI_UNITS for u in msg.unit):
        raise BagError(f"sensor units {list(msg.unit)} are not all SI")
    n, k = len(sens), int(msg.n_samples)
    if n == 0 or len(msg.samples) != n * k:
        raise BagError(f"passage {msg.passage}: {len(msg.samples)} samples for {n} sensors x {k}")
    samples = np.asarray(msg.samples, dtype=float).reshape(n, k)
    stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
    return SensorTable(sens), SensorPassage(int(index), _time(stamp), msg.sample_rate_hz, samples)


def read_measured_bag(
    bag_dir: str | Path, require: Iterable[str] = (), *, end: dt.datetime | None = None
) -> MeasuredRun:
    """Read a measured-run bag back into field types.

    Parameters
    ----------
    bag_dir : the bag directory (or its ``.mcap``)
    require : topic names that must be present (e.g. ``("/field/survey", "/field/train_events")``)
    end : read only what was measured before this time (aware); default: everything

    Raises
    ------
    BagError
        A required topic is missing (naming it), or a message of a field topic is inconsistent
        (sensors that change between passages, unknown units).
    """
    surveys: list[Survey] = []
    passages: list[SensorPassage] = []
    table: SensorTable | None = None
    events: list[TrainEvent] = []
    detector = math.nan
    with BagReader(bag_dir) as r:
        present = set(r.topics)
        missing = [t for t in require if t not in present]
        if missing:
            raise BagError(f"{bag_dir}: no {missing[0]} topic (a measured run needs it); topics: {', '.join(sorted(present)) or 'none'}")
        names = [t.name for t in FIELD_TOPICS if t.name in present]
        end_ns = None if end is None else _ns(end)
        for m in r.messages(names, end_ns=end_ns) if names else ():
            msg = m.decode()
            stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            if m.topic == SURVEY.name:
                surveys.append(survey_of_msg(msg))
            elif m.topic == SENSORS.name:
                try:
                    this, passage = sensor_passage_of_msg(msg, len(passages))
                except BagError as exc:
                    raise BagError(f"{bag_dir}: {exc}") from None
                if table is None:
                    table = this
                elif this.sensors != table.sensors:
                    raise BagError(f"{bag_dir}: the sensors of passage {msg.passage} differ from the first passage's")
                passages.append(passage)
            else:
                events.append(TrainEvent(_time(stamp), msg.train_type, msg.speed_m_s, msg.axle_position_m,
                                         msg.static_axle_load_n))
                detector = msg.detector_chainage_m
    record = None if table is None else SensorRecord(table, tuple(passages))
    return MeasuredRun(tuple(surveys), record, TrainEvents(tuple(events), detector))
