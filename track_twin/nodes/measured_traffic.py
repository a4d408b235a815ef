"""The settlement accumulator's measured-traffic mode: the real axles of a replay drive the loop.

With the parameter ``replay_plan`` (a JSON file of :func:`track_twin.scenario.replay.replay_plan`)
the accumulator does not choose ΔN itself: it counts the trains it receives on
``field/train_events`` (one axle passage = one load cycle) into the plan's blocks — the grouping
of the one-process replay (:func:`~track_twin.scenario.replay.replay_blocks`: the trains between
two surveys in equal-count blocks) — and, once a block's trains are all in:

1. publishes the predicted level at every survey dated on or before the block's first train on
   ``replay/survey`` (``TrackSurvey``, one rail line: left = right, on the model's chainage);
2. publishes ``replay/train`` (``TrainEvent``: one axle at the block's mean measured speed and
   mean static axle load) and ``track/geometry`` (the state at the block's start), both stamped
   with the block's first train: train_passage runs the block's passage at that speed;
3. on the block's ``track/response``: d = the sleeper deflections × (block axle load / the twin
   vehicle's), the law's ``settle(d, ΔN = the block's axles)`` (the engine's explicit scheme);
   before that, for each recorded wayside passage of the block, ``replay/passage_geometry``
   (the level at the passage's moment: the block's start plus the settlement of the block's
   axles before its train) and ``replay/train`` (that train as measured), both stamped with the
   passage's start: train_passage predicts the sensor signals on them.

After the last block the remaining surveys are predicted and the final geometry is published
(``no_passage``); the ``loop`` status then says ``state=finished``.

With the plan's ``assimilate`` the node also takes the measured surveys (``field/survey``,
latched): after predicting a survey it registers it against the first one
(:func:`~track_twin.scenario.replay.survey_offset`) and resets its geometry to the survey's level
band-passed to the model's irregularity band (:func:`~track_twin.scenario.replay.survey_level`),
publishing that geometry (``no_passage``); the settlement keeps counting.  A block waits until
every survey dated up to its first train has been received.  The arithmetic is the
one-process replay's (:func:`track_twin.scenario.replay.replay`): the same functions on the same
numbers; only the deflections come through train_passage and track_response (the track's
response recomputed from the contact forces, ~1e-15 relative of the coupled passage's).

This module is the mode's whole logic; the accumulator only hands its responses over.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from ..core.errors import ConfigError, InputError
from .common import float64_array, header, time_msg
from .diagnostics import Level
from .topics import TopicSpec, qos_profile

__all__ = ["MEASURED_TOPICS", "MeasuredTraffic", "load_plan"]

#: Topics of the measured-traffic mode (relative names).
MEASURED_TOPICS = {
    "field/train_events": TopicSpec("field/train_events", "track_twin_msgs/msg/TrainEvent", "reliable", "volatile",
                                    1000, "measured trains (one axle = one load cycle)"),
    "replay/train": TopicSpec("replay/train", "track_twin_msgs/msg/TrainEvent", "reliable", "volatile", 100,
                              "the train of the next passage: a block's (one axle, mean speed and load) or a "
                              "recorded passage's; by settlement_accumulator (replay)"),
    "replay/passage_geometry": TopicSpec("replay/passage_geometry", "track_twin_msgs/msg/TrackGeometry", "reliable",
                                         "volatile", 100, "the level at a recorded wayside passage's moment; by "
                                         "settlement_accumulator (replay)"),
    "replay/survey": TopicSpec("replay/survey", "track_twin_msgs/msg/TrackSurvey", "reliable", "transient_local", 16,
                               "predicted level at each survey; by settlement_accumulator (replay)"),
}


SURVEY_TOPIC = TopicSpec("field/survey", "track_twin_msgs/msg/TrackSurvey", "reliable", "transient_local", 16,
                         "measured surveys (latched), assimilated with the plan's `assimilate`")


def load_plan(path: str) -> dict:
    """The replay plan of ``path`` (JSON of :func:`track_twin.scenario.replay.replay_plan`)."""
    try:
        plan = json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as e:
        raise ConfigError(f"parameter `replay_plan` {path}: cannot read ({e.strerror})") from None
    except ValueError as e:
        raise ConfigError(f"parameter `replay_plan` {path}: not JSON ({e})") from None
    if not isinstance(plan, dict) or not {"origin_m", "blocks", "surveys", "passages"} <= set(plan) or not plan["blocks"]:
        raise ConfigError(f"parameter `replay_plan` {path}: not a replay plan (origin_m, blocks, surveys, passages)")
    return plan


class MeasuredTraffic:
    """The measured-traffic loop of a settlement_accumulator ``node`` (module docstring)."""

    def __init__(self, node: Any, plan_file: str):
        from track_twin_msgs.msg import TrackSurvey, TrainEvent

        self.node = node
        plan = load_plan(plan_file)
        self.origin_m = float(plan["origin_m"])
        self.blocks = plan["blocks"]
        self.surveys = plan["surveys"]
        self.passages = plan["passages"]
        setup = node.setup
        self.law = setup.law
        self.grid = np.asarray(setup.grid_x_m, dtype=float)
        self.vehicle_axle_load_n = 2.0 * float(np.asarray(setup.base.vehicle.static_wheel_loads_n)[0])
        self.tau = np.zeros(node._sleeper_x.size)
        # the geometry's base: the initial level, or the last assimilated survey's, and the
        # settlement at that moment (the engine's base_level / base_tau)
        self.base_level = np.asarray(node._level0, dtype=float).copy()
        self.base_tau = self.tau.copy()
        self.assimilate = plan.get("assimilate")
        self.measured_surveys: dict[str, Any] = {}
        self.cycles = 0.0
        self.block = 0  # the block to run next (or whose response is awaited)
        self.awaiting = False
        self.survey_next = 0
        self.events: list[Any] = []  # field TrainEvent of every train received, in order
        self._events_ns: list[int] = []  # their stamps, ns
        self._Survey, self._Train = TrackSurvey, TrainEvent
        q = {n: qos_profile(t) for n, t in MEASURED_TOPICS.items()}
        self._train_pub = node.create_publisher(TrainEvent, "replay/train", q["replay/train"])
        self._pg_pub = node.create_publisher(node._Geometry, "replay/passage_geometry", q["replay/passage_geometry"])
        self._survey_pub = node.create_publisher(TrackSurvey, "replay/survey", q["replay/survey"])
        node.create_subscription(TrainEvent, "field/train_events", self._on_train, q["field/train_events"])
        if self.assimilate:
            node.create_subscription(TrackSurvey, "field/survey", self._on_survey, qos_profile(SURVEY_TOPIC))
        node.state = "running"
        self.report(Level.OK, f"waiting for the {sum(b['n_trains'] for b in self.blocks):,} measured trains")

    # -- state ----------------------------------------------------------------------------------
    def level(self, tau: np.ndarray) -> np.ndarray:
        """The rail level (m, up) of the settlement ``tau`` (m, down, per sleeper)."""
        return self.base_level + np.asarray(self.node.setup.settlement_to_level(tau - self.base_tau), dtype=float)

    def report(self, level: Level, message: str) -> None:
        n = self.node
        n._diag.report("loop", level, message, {
            "state": n.state, "iteration": self.block, "mode": "measured traffic",
            "load_cycles": float(self.cycles), "settlement_max_m": float(np.max(self.tau)),
            "trains_received": len(self.events), "blocks": len(self.blocks)})

    def fail(self, message: str) -> None:
        self.node.get_logger().error(message)
        self.node.state = "failed"
        self.report(Level.ERROR, message)

    # -- trains ---------------------------------------------------------------------------------
    def _on_train(self, msg: Any) -> None:
        from ..field.traffic import TrainEvent

        if self.node.state != "running":
            return
        ns = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        try:
            self.events.append(TrainEvent(_utc(ns), msg.train_type, msg.speed_m_s, list(msg.axle_position_m),
                                          list(msg.static_axle_load_n)))
        except InputError as exc:
            self.fail(f"bad field/train_events message at {ns} ns: {exc}")
            return
        self._events_ns.append(ns)
        self._maybe_run()

    def _maybe_run(self) -> None:
        if self.awaiting or self.node.state != "running":
            return
        if self.block >= len(self.blocks):
            if not (self.assimilate and any(sv["date"] not in self.measured_surveys
                                            for sv in self.surveys[self.survey_next:])):
                self._finish()
            return
        b = self.blocks[self.block]
        first, n = int(b["first"]), int(b["n_trains"])
        if len(self.events) < first + n:
            return
        if self._events_ns[first] != int(b["first_ns"]):
            self.fail(f"block {self.block + 1}: its first train was measured at {b['first_ns']} ns, the "
                      f"{first + 1}th train received is at {self._events_ns[first]} ns (a train was lost or added)")
            return
        if self.assimilate and any(sv["ns"] <= int(b["first_ns"]) and sv["date"] not in self.measured_surveys
                                   for sv in self.surveys[self.survey_next:]):
            return  # a survey to assimilate first has not arrived yet (_on_survey runs the block)
        self._surveys_upto(int(b["first_ns"]))
        from ..scenario.replay import block_traffic

        cyc, speed, load, ratio = block_traffic(self.events, first, first + n, self.vehicle_axle_load_n)
        self._block = (cyc, ratio)
        stamp = time_msg(int(b["first_ns"]))
        self._train_pub.publish(self._train_msg(stamp, f"block {self.block + 1}", speed, [0.0], [load]))
        n_ = self.node
        g = header(n_, n_._Geometry(iteration=self.block, load_cycles=float(self.cycles), no_passage=False), stamp)
        self._fill(g, self.level(self.tau))
        n_._geometry = g
        n_._geo_pub.publish(g)
        self.awaiting = True
        self.report(Level.OK, f"block {self.block + 1}/{len(self.blocks)}: passage at {speed * 3.6:.1f} km/h running")

    def _train_msg(self, stamp, train_type: str, speed: float, axles, loads) -> Any:
        m = header(self.node, self._Train(train_type=train_type, speed_m_s=float(speed),
                                          detector_chainage_m=float("nan")), stamp)
        m.axle_position_m = [float(a) for a in axles]
        m.static_axle_load_n = [float(v) for v in loads]
        return m

    def _fill(self, g: Any, level: np.ndarray, tau: np.ndarray | None = None) -> None:
        g.x_m = float64_array(self.grid)
        g.level_m = float64_array(level)
        g.sleeper_x_m = self.node._sleeper_x.tolist()
        g.settlement_m = (self.tau if tau is None else tau).tolist()

    # -- responses ------------------------------------------------------------------------------
    def on_response(self, msg: Any) -> None:
        """A ``track/response`` of the running block: its passages, then ΔN = its axles."""
        if not self.awaiting or msg.iteration != self.block:
            self.node.get_logger().warning(f"track/response of iteration {msg.iteration} ignored: "
                                           f"expecting block {self.block} ({'running' if self.awaiting else 'not started'})")
            return
        d = np.asarray(msg.sleeper_deflection_max_m, dtype=float)
        if d.shape != self.tau.shape:
            raise InputError(f"sleeper_deflection_max_m has {d.size} values, the section {self.tau.size} sleepers")
        cyc, ratio = self._block
        d = ratio * d
        first = int(self.blocks[self.block]["first"])
        cum = np.concatenate([[0], np.cumsum([e.n_axles for e in self.events])])
        for p in (p for p in self.passages if p["block"] == self.block):
            i = int(p["train"])
            if i >= len(self.events):
                self.fail(f"sensor passage {p['index']}: its train ({i + 1}th) has not been received")
                return
            before = float(cum[i] - cum[first])
            tau_t = self.tau + self.law.settle(d, before) if before > 0 else self.tau
            stamp = time_msg(int(p["ns"]))
            ev = self.events[i]
            self._train_pub.publish(self._train_msg(stamp, ev.train_type, ev.speed_m_s, ev.axle_position_m,
                                                    ev.static_axle_load_n))
            g = header(self.node, self.node._Geometry(iteration=self.block, load_cycles=float(self.cycles + before),
                                                      no_passage=True), stamp)
            self._fill(g, self.level(tau_t), tau_t)
            self._pg_pub.publish(g)
        self.tau = self.tau + self.law.settle(d, cyc)
        self.cycles += cyc
        self._publish_settlement(cyc)
        self.block += 1
        self.awaiting = False
        self.report(Level.OK, f"block {self.block}/{len(self.blocks)} settled")
        self._maybe_run()

    def _finish(self) -> None:
        """After the last block: the remaining surveys, the final geometry, state finished."""
        self._surveys_upto(None)
        n_ = self.node
        g = header(n_, n_._Geometry(iteration=self.block, load_cycles=float(self.cycles), no_passage=True),
                   time_msg(self._events_ns[-1]))
        self._fill(g, self.level(self.tau))
        n_._geometry = g
        n_._geo_pub.publish(g)
        n_.state = "finished"
        n_.get_logger().info(f"measured traffic replayed: N = {self.cycles:,.0f} cycles in {len(self.blocks)} blocks, "
                             f"max settlement {1e3 * float(np.max(self.tau)):.4f} mm")
        self.report(Level.OK, "finished: measured traffic replayed")

    def _publish_settlement(self, delta: float) -> None:
        n_ = self.node
        s = header(n_, n_._State(iteration=self.block + 1, load_cycles=float(self.cycles), delta_cycles=float(delta),
                                 law=str(self.law.to_dict().get("name", ""))),
                   time_msg(self._events_ns[int(self.blocks[self.block]["first"])]))
        s.sleeper_x_m = n_._sleeper_x.tolist()
        s.settlement_m = self.tau.tolist()
        s.settlement_max_m, s.settlement_mean_m = float(np.max(self.tau)), float(np.mean(self.tau))
        s.stop, s.stop_reason = False, ""
        n_._settlement = s
        n_._set_pub.publish(s)

    # -- surveys --------------------------------------------------------------------------------
    def _surveys_upto(self, ns: int | None) -> None:
        """Predict every survey dated at or before ``ns`` (None: all the rest) on the current state."""
        level = None
        while self.survey_next < len(self.surveys) and (ns is None or self.surveys[self.survey_next]["ns"] <= ns):
            sv = self.surveys[self.survey_next]
            level = self.level(self.tau) if level is None else level
            from ..bag.replay_record import predicted_survey_msg

            m = predicted_survey_msg(sv["date"], int(sv["ns"]), self.origin_m + self.grid, level)
            header(self.node, m, time_msg(int(sv["ns"])))
            self._survey_pub.publish(m)
            self.survey_next += 1
            if self.assimilate:
                self._assimilate(sv)
                level = None

    def _on_survey(self, msg: Any) -> None:
        from ..bag.measured import survey_of_msg

        try:
            self.measured_surveys[msg.date] = survey_of_msg(msg)
        except (InputError, ValueError) as exc:
            self.fail(f"bad field/survey message ({msg.date}): {exc}")
            return
        self._maybe_run()

    def _assimilate(self, sv: dict) -> None:
        """Reset the geometry to the measured survey ``sv`` (the engine's ``assimilate``)."""
        from ..scenario.replay import survey_level, survey_offset

        a = self.assimilate
        s = self.measured_surveys.get(sv["date"])
        ref = self.measured_surveys.get(self.surveys[0]["date"])
        if s is None or ref is None:
            # only the surveys after the last train are predicted without waiting: not assimilated
            self.node.get_logger().warning(f"survey {sv['date']} not received: not assimilated")
            return
        offset = 0.0
        if sv is not self.surveys[0]:
            offset, note = survey_offset(ref, s, rail=a["rail"], search_m=a["search_m"])
            if note:
                self.node.get_logger().warning(f"survey {sv['date']}: {note}")
        self.base_level = survey_level(s, offset, self.origin_m, self.grid, a["rail"], tuple(a["band_m"]))
        self.base_tau = self.tau.copy()
        n_ = self.node
        g = header(n_, n_._Geometry(iteration=self.block, load_cycles=float(self.cycles), no_passage=True),
                   time_msg(int(sv["ns"])))
        self._fill(g, self.base_level)
        n_._geometry = g
        n_._geo_pub.publish(g)


def _utc(ns: int):
    import datetime as dt

    return dt.datetime(1970, 1, 1, tzinfo=dt.timezone.utc) + dt.timedelta(microseconds=ns // 1000)
