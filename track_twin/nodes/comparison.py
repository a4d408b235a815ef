"""comparison node: measured against predicted, live, as a replay plays them.

Subscribes to the measured topics of a measured run (``field/sensors``, ``field/survey``) and to
the twin's predictions of them (``replay/sensors``, ``replay/survey``, as ``track-twin replay``
writes them) and, as soon as a measurement and its prediction are both in, computes the
residuals with the same pure functions as the one-process replay
(:func:`track_twin.field.compare.compare_passage`, :func:`~track_twin.field.compare.compare_survey`)
and publishes them on ``replay/residuals`` (``diagnostic_msgs/DiagnosticArray``, the key/values
of ``replay/comparison``: per passage one status per sensor with peak and RMS error in the
sensor's SI unit and the lag in s; per survey the registration offset, D1 max, D1 correlation and
the SD of D1 per 200 m segment, m).

Pairing: a passage's prediction carries the measured passage's stamp (its start); a survey's
prediction carries the survey's date.  Each survey after the first measured one received is
registered against that first one (:func:`track_twin.scenario.replay.survey_offset`; the player
plays in time order and the surveys are latched, depth 16).  EN 13848 settings and line speed
come from ``config_file``.  Heartbeat and a ``comparison: residuals`` status on ``diagnostics``.

Run: ``comparison --ros-args -p config_file:=config/paper.yaml``.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from typing import Any, Mapping

from rclpy.node import Node

from ..core.errors import TrackTwinError
from ..core.params import Config, param
from .common import load_setup, node_main
from .diagnostics import DiagnosticsPublisher, Level
from .params import ConfigParameters
from .topics import TopicSpec, qos_profile

__all__ = ["COMPARISON_TOPICS", "ComparisonNode", "ComparisonParams", "main"]

#: Topics of the comparison node (relative names).
COMPARISON_TOPICS = {
    "field/sensors": TopicSpec("field/sensors", "track_twin_msgs/msg/WaysideSensors", "reliable", "volatile", 10,
                               "measured wayside passages"),
    "field/survey": TopicSpec("field/survey", "track_twin_msgs/msg/TrackSurvey", "reliable", "transient_local", 16,
                              "measured surveys (latched)"),
    "replay/sensors": TopicSpec("replay/sensors", "track_twin_msgs/msg/WaysideSensors", "reliable", "volatile", 10,
                                "predicted signals of the measured passages"),
    "replay/survey": TopicSpec("replay/survey", "track_twin_msgs/msg/TrackSurvey", "reliable", "transient_local", 16,
                               "predicted level at each survey"),
    "replay/residuals": TopicSpec("replay/residuals", "diagnostic_msgs/msg/DiagnosticArray", "reliable", "volatile",
                                  100, "predicted - measured per passage and per survey; by comparison"),
}


@dataclass(frozen=True)
class ComparisonParams(Config):
    """ROS parameters of comparison (no prefix)."""

    config_file: str = param("", unit="-", doc="scenario YAML (EN 13848 settings, line speed); '' = the paper's case")
    rail: str = param("mean", unit="-", doc="survey rail compared", choices=("left", "right", "mean"))
    search_m: float = param(5.0, unit="m", doc="registration search range of a survey against the first", gt=0.0, le=100.0)
    max_lag_s: float = param(0.02, unit="s", doc="largest time shift searched to align a passage", ge=0.0, le=1.0)


def _stamp_ns(msg: Any) -> int:
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


class ComparisonNode(Node):
    """Residuals of the predictions against the measurements (module docstring)."""

    def __init__(self, setup: Any = None, *, qos: Mapping[str, Any] | None = None,
                 node_name: str = "comparison", **kwargs: Any):
        super().__init__(node_name, **kwargs)
        from diagnostic_msgs.msg import DiagnosticArray
        from track_twin_msgs.msg import TrackSurvey, WaysideSensors

        self._params = ConfigParameters(self, ComparisonParams, read_only=("config_file",))
        p = self._params.config
        self.setup = setup if setup is not None else load_setup(p.config_file)
        q = {n: (qos or {}).get(n, qos_profile(t)) for n, t in COMPARISON_TOPICS.items()}
        self._pub = self.create_publisher(DiagnosticArray, "replay/residuals", q["replay/residuals"])
        self.create_subscription(WaysideSensors, "field/sensors", self._on_measured_sensors, q["field/sensors"])
        self.create_subscription(TrackSurvey, "field/survey", self._on_measured_survey, q["field/survey"])
        self.create_subscription(WaysideSensors, "replay/sensors", self._on_predicted_sensors, q["replay/sensors"])
        self.create_subscription(TrackSurvey, "replay/survey", self._on_predicted_survey, q["replay/survey"])
        self._diag = DiagnosticsPublisher(self)
        self._measured_passages: dict[int, Any] = {}  # stamp ns -> WaysideSensors
        self._predicted_passages: dict[int, Any] = {}
        self._measured_surveys: dict[str, Any] = {}  # date -> Survey
        self._predicted_surveys: dict[str, Any] = {}  # date -> TrackSurvey
        self._reference = None  # first measured survey received
        #: what was published, in order: ("passage", PassageComparison) / ("survey", (SurveyComparison, offset))
        self.results: list[tuple[str, Any]] = []

    # -- passages -------------------------------------------------------------------------------
    def _on_measured_sensors(self, msg: Any) -> None:
        self._measured_passages[_stamp_ns(msg)] = msg
        self._try_passage(_stamp_ns(msg))

    def _on_predicted_sensors(self, msg: Any) -> None:
        self._predicted_passages[_stamp_ns(msg)] = msg
        self._try_passage(_stamp_ns(msg))

    def _try_passage(self, ns: int) -> None:
        if ns not in self._measured_passages or ns not in self._predicted_passages:
            return
        from ..bag.measured import sensor_passage_of_msg
        from ..bag.replay_record import passage_statuses
        from ..field.compare import compare_passage

        m, p = self._measured_passages.pop(ns), self._predicted_passages.pop(ns)
        try:
            table, measured = sensor_passage_of_msg(m, int(m.passage))
            ptable, predicted = sensor_passage_of_msg(p, int(m.passage))
            if ptable.ids != table.ids:
                raise TrackTwinError(f"passage {m.passage}: predicted sensors {ptable.ids} are not the measured {table.ids}")
            cmp = compare_passage(measured, table, predicted.samples, max_lag_s=self._params.config.max_lag_s)
        except TrackTwinError as exc:
            self._failed(f"passage {m.passage}", exc)
            return
        self.results.append(("passage", cmp))
        self._publish(passage_statuses(cmp), ns, f"passage {cmp.passage}")

    # -- surveys --------------------------------------------------------------------------------
    def _on_measured_survey(self, msg: Any) -> None:
        from ..bag.measured import survey_of_msg

        try:
            s = survey_of_msg(msg)
        except TrackTwinError as exc:
            self._failed(f"survey {msg.date}", exc)
            return
        if self._reference is None:
            self._reference = s
        self._measured_surveys[msg.date] = s
        self._try_surveys()

    def _on_predicted_survey(self, msg: Any) -> None:
        self._predicted_surveys[msg.date] = msg
        self._try_surveys()

    def _try_surveys(self) -> None:
        import numpy as np

        from ..bag.replay_record import survey_statuses
        from ..field.compare import compare_survey
        from ..scenario.replay import survey_offset

        p = self._params.config
        for date in sorted(set(self._measured_surveys) & set(self._predicted_surveys)):
            s, pred = self._measured_surveys.pop(date), self._predicted_surveys.pop(date)
            try:
                offset = 0.0
                if s is not self._reference:
                    offset, note = survey_offset(self._reference, s, rail=p.rail, search_m=p.search_m)
                    if note:
                        self.get_logger().warning(f"survey {date}: {note}")
                cmp = compare_survey(s, np.asarray(pred.chainage_m, float), np.asarray(pred.left_level_m, float),
                                     rail=p.rail, offset_m=offset, quality=self.setup.base.quality,
                                     speed_kmh=self.setup.line_speed_kmh)
            except TrackTwinError as exc:
                self._failed(f"survey {date}", exc)
                continue
            self.results.append(("survey", (cmp, offset)))
            self._publish(survey_statuses(cmp, offset), _stamp_ns(pred), f"survey {date}")

    # -- output ---------------------------------------------------------------------------------
    def _publish(self, stats, ns: int, what: str) -> None:
        from ..bag.replay_record import comparison_array
        from .common import frame_id, run_id_of

        self._pub.publish(comparison_array(stats, ns, prefix="comparison", frame_id=frame_id(run_id_of(self))))
        self._diag.report("residuals", Level.OK, f"{what} compared", {"compared": len(self.results)})

    def _failed(self, what: str, exc: Exception) -> None:
        self.get_logger().error(f"{what}: {exc}")
        self._diag.report("residuals", Level.ERROR, f"{what}: {exc}", {"compared": len(self.results)})


def main(args: list[str] | None = None) -> int:
    from .cli_args import help_exit, node_usage

    code = help_exit("comparison", lambda: node_usage("comparison", __doc__, [("", ComparisonParams)]), args)
    if code is not None:  # --help (also after --ros-args): usage, exit 0, nothing started
        return code
    return node_main(ComparisonNode, "comparison", args)


if __name__ == "__main__":
    sys.exit(main())
