"""train_passage's measured-traffic mode: the passages of a replay, at the measured trains.

With ``measured_traffic`` the node pairs each ``track/geometry`` with the ``replay/train`` of the
same stamp (the settlement accumulator's block, :mod:`track_twin.nodes.measured_traffic`) and runs
the coupled passage at that train's speed (the twin's vehicle, as the one-process replay), then
publishes ``train/passage`` as usual.  It also predicts the recorded wayside passages: a measured
``field/sensors`` passage, the ``replay/passage_geometry`` and the ``replay/train`` of its stamp
(the level at its moment and its train as measured) give
:func:`track_twin.field.sensor_model.sensor_response` at the train's speed and axle layout, scaled
by its axle load over the twin vehicle's, published on ``replay/sensors`` (the same sensors,
rate and stamp as the measured passage).  Sensors sit at chainage − ``chainage_origin_m``.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from ..core.errors import InputError, TrackTwinError
from .common import header, level_on_grid
from .diagnostics import Level
from .measured_traffic import MEASURED_TOPICS
from .topics import TopicSpec, qos_profile

__all__ = ["MeasuredPassages", "SENSOR_TOPICS"]

SENSOR_TOPICS = {
    "field/sensors": TopicSpec("field/sensors", "track_twin_msgs/msg/WaysideSensors", "reliable", "volatile", 10,
                               "measured wayside passages"),
    "replay/sensors": TopicSpec("replay/sensors", "track_twin_msgs/msg/WaysideSensors", "reliable", "volatile", 10,
                                "predicted signals of the measured passages; by train_passage (replay)"),
}


def _ns(msg: Any) -> int:
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


class MeasuredPassages:
    """The measured-traffic passages of a train_passage ``node`` (module docstring)."""

    def __init__(self, node: Any):
        from track_twin_msgs.msg import TrackGeometry, TrainEvent, WaysideSensors

        self.node = node
        self.origin_m = float(node._params.config.chainage_origin_m)
        self.vehicle_axle_load_n = 2.0 * float(np.asarray(node.setup.base.vehicle.static_wheel_loads_n)[0])
        q = {**{n: qos_profile(t) for n, t in MEASURED_TOPICS.items()},
             **{n: qos_profile(t) for n, t in SENSOR_TOPICS.items()}}
        self._pub = node.create_publisher(WaysideSensors, "replay/sensors", q["replay/sensors"])
        node.create_subscription(TrainEvent, "replay/train", self._on_train, q["replay/train"])
        node.create_subscription(TrackGeometry, "replay/passage_geometry", self._on_passage_geometry,
                                 q["replay/passage_geometry"])
        node.create_subscription(WaysideSensors, "field/sensors", self._on_sensors, q["field/sensors"])
        self.trains: dict[int, Any] = {}
        self.geometries: dict[int, Any] = {}
        self.passage_geometries: dict[int, Any] = {}
        self.sensors: dict[int, Any] = {}
        self.predicted = 0

    def _scenario(self, speed_m_s: float):
        base = self.node.setup.base
        return dataclasses.replace(base, passage=base.passage.replace(speed_m_s=float(speed_m_s)))

    # -- inputs ---------------------------------------------------------------------------------
    def _on_train(self, msg: Any) -> None:
        self.trains[_ns(msg)] = msg
        self._try(_ns(msg))

    def on_geometry(self, geo: Any) -> None:
        self.geometries[_ns(geo)] = geo
        self._try(_ns(geo))

    def _on_passage_geometry(self, geo: Any) -> None:
        self.passage_geometries[_ns(geo)] = geo
        self._try(_ns(geo))

    def _on_sensors(self, msg: Any) -> None:
        self.sensors[_ns(msg)] = msg
        self._try(_ns(msg))

    def _try(self, ns: int) -> None:
        if ns in self.trains and ns in self.geometries:
            self._block(self.geometries.pop(ns), self.trains.pop(ns))
        elif ns in self.trains and ns in self.passage_geometries and ns in self.sensors:
            self._sensors(self.passage_geometries.pop(ns), self.trains.pop(ns), self.sensors.pop(ns))

    # -- passages -------------------------------------------------------------------------------
    def _block(self, geo: Any, train: Any) -> None:
        """The block's passage at its measured speed (the engine's ``scenario.run(level)``)."""
        node = self.node
        try:
            level = level_on_grid(geo.x_m, geo.level_m, node.setup.grid_x_m)
            r = self._scenario(train.speed_m_s).run(level)
            if not r.success:
                raise InputError(f"passage of block {geo.iteration + 1} ({train.speed_m_s * 3.6:.1f} km/h) failed: {r.message}")
            node._publish(geo, 0, r)
        except TrackTwinError as exc:
            node.get_logger().error(f"passage on geometry {geo.iteration} failed: {exc}")
            node._diag.report("passage", Level.ERROR, str(exc), {"iteration": geo.iteration})

    def _sensors(self, geo: Any, train: Any, measured: Any) -> None:
        """The recorded passage's sensor signals on the level of its moment, at its train."""
        from ..bag.measured import sensor_passage_of_msg, sensors_msg
        from ..field.sensor_model import sensor_response
        from ..field.sensors import SensorPassage

        node = self.node
        try:
            table, p = sensor_passage_of_msg(measured, int(measured.passage))
            level = level_on_grid(geo.x_m, geo.level_m, node.setup.grid_x_m)
            ratio = float(np.mean(np.asarray(train.static_axle_load_n, dtype=float))) / self.vehicle_axle_load_n
            pred = ratio * sensor_response(self._scenario(train.speed_m_s), level, train.speed_m_s,
                                           np.asarray(train.axle_position_m, dtype=float),
                                           table.chainage_m - self.origin_m, [s.quantity for s in table.sensors],
                                           p.sample_rate_hz)
        except TrackTwinError as exc:
            node.get_logger().error(f"sensor passage {measured.passage}: {exc}")
            node._diag.report("passage", Level.ERROR, f"sensor passage {measured.passage}: {exc}",
                              {"iteration": geo.iteration})
            return
        out = sensors_msg(SensorPassage(p.index, p.start, p.sample_rate_hz, pred), table)
        header(node, out, measured.header.stamp)
        self._pub.publish(out)
        self.predicted += 1
        node._diag.report("sensors", Level.OK, f"passage {p.index} predicted", {
            "passage": int(p.index), "predicted": self.predicted, "speed_m_s": float(train.speed_m_s)})
