"""The bag of a replay: the measured topics and the twin's predictions side by side.

A :class:`ReplayRecorder` copies the measured bag's messages (bytes unchanged, same stamps) and
writes each prediction as the replay computes it, stamped with the measured time it belongs to,
in log-time order: before a prediction of time *t* is written, every measured message up to *t*
is.  Closing it (also on Ctrl-C) leaves a valid bag of everything up to the last prediction;
:meth:`ReplayRecorder.finish` copies the rest.

Prediction topics (standard or the twin's own types, no new message definitions):

===========================  ===================================  =========================================
topic                        type                                 one message per
===========================  ===================================  =========================================
``/replay/geometry``         ``track_twin_msgs/msg/TrackGeometry`` block of trains (its start) and assimilated
                                                                  survey; level up, settlement down (m)
``/replay/sensors``          ``track_twin_msgs/msg/WaysideSensors`` measured passage: the predicted signals of
                                                                  the same sensors, same rate and stamp
``/replay/survey``           ``track_twin_msgs/msg/TrackSurvey``  survey: the predicted level on the model's
                                                                  chainage (one rail line: left = right)
``/replay/comparison``       ``diagnostic_msgs/msg/DiagnosticArray`` passage (one status per sensor: peak and
                                                                  RMS error) and survey (SD per segment, D1
                                                                  max, correlation, registration offset)
===========================  ===================================  =========================================
"""

from __future__ import annotations

import datetime as dt
from pathlib import Path

import numpy as np

from .measured import FIELD_TOPICS, _ns, _stamp, sensors_msg
from .qos import profile
from .reader import BagReader
from .types import message_class
from .writer import BagWriter

__all__ = ["PREDICTION_TOPICS", "ReplayRecorder", "comparison_array", "passage_statuses", "predicted_survey_msg",
           "survey_statuses"]

PREDICTION_TOPICS = {
    "/replay/geometry": ("track_twin_msgs/msg/TrackGeometry", "transient_local", 1),
    "/replay/sensors": ("track_twin_msgs/msg/WaysideSensors", "volatile", 10),
    "/replay/survey": ("track_twin_msgs/msg/TrackSurvey", "transient_local", 16),
    "/replay/comparison": ("diagnostic_msgs/msg/DiagnosticArray", "volatile", 100),
}


def passage_statuses(c) -> list[tuple[str, str, dict]]:
    """``(name, hardware_id, values)`` of a passage comparison
    (:class:`~track_twin.field.compare.PassageComparison`): one per sensor, peak and RMS error
    (the sensor's SI unit) and the alignment lag (s)."""
    return [(f"passage {c.passage}: {s.sensor_id}", s.sensor_id, {
        "quantity": s.quantity, "unit": s.unit, "peak_measured": s.peak_measured,
        "peak_predicted": s.peak_predicted, "peak_error": s.peak_error, "rms_error": s.rms_error,
        "n_samples": s.n_samples, "lag_s": c.lag_s}) for s in c.sensors]


def survey_statuses(c, offset_m: float) -> list[tuple[str, str, dict]]:
    """The one ``(name, hardware_id, values)`` of a survey comparison
    (:class:`~track_twin.field.compare.SurveyComparison`): registration offset, D1 max, D1
    correlation and, per segment ``k``, its start and the measured and predicted SD of D1 (m)."""
    vals = {"offset_m": offset_m, "d1_max_measured_m": c.d1_max_measured_m,
            "d1_max_predicted_m": c.d1_max_predicted_m, "d1_correlation": c.d1_correlation}
    for k, (a, m, p_, e) in enumerate(zip(c.segment_start_m, c.sd_measured_m, c.sd_predicted_m, c.sd_relative_error)):
        vals.update({f"segment_{k}_start_m": a, f"segment_{k}_sd_measured_m": m,
                     f"segment_{k}_sd_predicted_m": p_, f"segment_{k}_sd_relative_error": e})
    return [(f"survey {c.date}", "survey", vals)]


def comparison_array(stats, ns: int, prefix: str = "replay", frame_id: str = "line"):
    """A ``diagnostic_msgs/DiagnosticArray`` of ``stats`` (:func:`passage_statuses`,
    :func:`survey_statuses`) stamped ``ns``; floats as ``repr`` (they read back exactly)."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    arr = DiagnosticArray()
    arr.header.stamp.sec, arr.header.stamp.nanosec = ns // 10**9, ns % 10**9
    arr.header.frame_id = frame_id
    for name, hw, vals in stats:
        st = DiagnosticStatus(level=DiagnosticStatus.OK, name=f"{prefix}: {name}", hardware_id=hw,
                              message="predicted - measured")
        st.values = [KeyValue(key=k, value=repr(float(v)) if isinstance(v, (float, np.floating)) else str(v))
                     for k, v in vals.items()]
        arr.status.append(st)
    return arr


def predicted_survey_msg(date: str, ns: int, chainage_m, level_m):
    """The ``TrackSurvey`` of a survey's prediction: the predicted level (m, up) on the model's
    chainage (m), one rail line (left = right), dated ``date`` (ISO) and stamped ``ns``."""
    s = message_class(PREDICTION_TOPICS["/replay/survey"][0])()
    _stamp(s, ns)
    s.date, s.source, s.step_m = str(date), "track-twin replay: predicted level (one rail line: left = right)", 0.0
    s.chainage_m = np.asarray(chainage_m, dtype=float).tolist()
    s.left_level_m = s.right_level_m = np.asarray(level_m, dtype=float).tolist()
    if len(s.chainage_m) > 1:
        s.step_m = float(s.chainage_m[1] - s.chainage_m[0])
    return s


class ReplayRecorder:
    """Writes the replay's bag (module docstring); use as a context manager."""

    def __init__(self, measured_bag: str | Path, out_bag: str | Path):
        self._reader = BagReader(measured_bag)
        names = [t.name for t in FIELD_TOPICS if t.name in self._reader.topics]
        self._writer = BagWriter(out_bag)
        for n in names:
            info = self._reader.topics[n]
            self._writer.add_topic(n, info.type, info.offered_qos_profiles)
        for n, (typ, dur, depth) in PREDICTION_TOPICS.items():
            self._writer.add_topic(n, typ, [profile(depth=depth, reliability="reliable", durability=dur)])
        self._measured = iter(self._reader.messages(names))
        self._next = next(self._measured, None)
        self.counts: dict[str, int] = {}

    def _copy_until(self, ns: int | None) -> None:
        while self._next is not None and (ns is None or self._next.log_time_ns <= ns):
            m = self._next
            self._writer.write(m.topic, m.data, m.log_time_ns, m.publish_time_ns)
            self.counts[m.topic] = self.counts.get(m.topic, 0) + 1
            self._next = next(self._measured, None)

    def _put(self, topic: str, msg, ns: int) -> None:
        self._copy_until(ns)
        self._writer.write_message(topic, msg, log_time_ns=ns, publish_time_ns=ns)
        self.counts[topic] = self.counts.get(topic, 0) + 1

    def record(self, kind: str, when: dt.datetime, payload: dict) -> None:
        """Record one result of :func:`track_twin.scenario.replay.replay` (its ``on_record``)."""
        ns = _ns(when)
        if kind == "geometry":
            g = message_class(PREDICTION_TOPICS["/replay/geometry"][0])()
            _stamp(g, ns)
            g.iteration = int(payload["iteration"])
            g.load_cycles = float(payload["cycles"])
            g.x_m = np.asarray(payload["x_m"], dtype=float).tolist()
            g.level_m = np.asarray(payload["level_m"], dtype=float).tolist()
            g.sleeper_x_m = np.asarray(payload["sleeper_x_m"], dtype=float).tolist()
            g.settlement_m = np.asarray(payload["tau_m"], dtype=float).tolist()
            self._put("/replay/geometry", g, ns)
        elif kind == "sensors":
            p = payload["passage"]
            from ..field.sensors import SensorPassage

            pred = SensorPassage(p.index, p.start, p.sample_rate_hz, np.asarray(payload["prediction"], dtype=float))
            self._put("/replay/sensors", sensors_msg(pred, payload["table"]), ns)
            self._put("/replay/comparison", comparison_array(passage_statuses(payload["comparison"]), ns), ns)
        elif kind == "survey":
            c = payload["comparison"]
            s = predicted_survey_msg(c.date, ns, payload["chainage_m"], payload["level_m"])
            self._put("/replay/survey", s, ns)
            self._put("/replay/comparison", comparison_array(survey_statuses(c, payload["offset_m"]), ns), ns)
        else:  # pragma: no cover - the replay emits only the kinds above
            raise ValueError(kind)

    def finish(self) -> None:
        """Copy the measured messages after the last prediction (a replay that completed)."""
        self._copy_until(None)

    def close(self) -> None:
        self._writer.close()
        self._reader.close()

    def __enter__(self) -> "ReplayRecorder":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
