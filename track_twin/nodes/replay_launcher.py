"""The replay's graph: a measured run played into the twin's nodes, its predictions beside it.

``track-twin replay BAG --ros`` runs this graph with the project's launcher
(:class:`~track_twin.nodes.launcher.GraphLauncher`: domain claim, supervision, signals, stop,
recovery of a lost bag):

* ``player_measured``: the player of the measured bag (``field/survey``, ``field/sensors``,
  ``field/train_events``);
* ``settlement_accumulator`` in its measured-traffic mode (:mod:`track_twin.nodes.measured_traffic`,
  parameter ``replay_plan``): it counts the measured trains into the replay's blocks and applies
  ΔN = their axles; it predicts the level at each survey (``replay/survey``) and at each recorded
  wayside passage;
* ``train_passage`` (``measured_traffic``, :mod:`track_twin.nodes.measured_passage`): each
  block's passage at its measured speed, and the sensor signals of each recorded passage
  (``replay/sensors``); ``track_response`` the track's response to the block's forces (the
  deflections the accumulator settles with); ``irregularity_monitor`` the quality of every
  geometry (``track/quality``) and of every measured survey (``field/quality``);
* ``comparison`` (:mod:`track_twin.nodes.comparison`): the residuals, live, on
  ``replay/residuals``;
* ``recorder``: the twin's topics and every ``field/*`` and ``replay/*`` topic.

The player starts paused; once the graph is connected (every publisher and subscription of
:data:`REPLAY_EDGES` seen, the player's ``~/resume`` ready) the launcher resumes it.  The replay
has ended when the player has exited with 0 (it waits for its messages to be acknowledged) and
the comparison node has published the residuals of every planned passage and survey; after a
short drain every node and the recorder are stopped.

The grouping of the trains is the one-process replay's
(:func:`track_twin.scenario.replay.replay_plan`, written to ``plan_file`` and read by the
accumulator).  In a namespace (``namespace``) every node and the player's topics are under it.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any

from .launcher import GraphLauncher, _Failure

__all__ = ["PLAYERS", "REPLAY_EDGES", "ReplayGraphLauncher"]

#: The player: name -> (bag role, topics played).
PLAYERS = {
    "player_measured": ("measured", ("/field/survey", "/field/sensors", "/field/train_events")),
}
#: topic -> (publishing node, subscribing nodes) the graph must show before playback.
REPLAY_EDGES = {
    "field/survey": ("player_measured", ("comparison", "irregularity_monitor", "recorder")),
    "field/sensors": ("player_measured", ("comparison", "train_passage", "recorder")),
    "field/train_events": ("player_measured", ("settlement_accumulator", "recorder")),
    "track/geometry": ("settlement_accumulator", ("train_passage", "irregularity_monitor", "recorder")),
    "track/settlement": ("settlement_accumulator", ("recorder",)),
    "replay/train": ("settlement_accumulator", ("train_passage", "recorder")),
    "replay/passage_geometry": ("settlement_accumulator", ("train_passage", "recorder")),
    "replay/survey": ("settlement_accumulator", ("comparison", "recorder")),
    "train/passage": ("train_passage", ("track_response", "recorder")),
    "track/response": ("track_response", ("settlement_accumulator", "recorder")),
    "replay/sensors": ("train_passage", ("comparison", "recorder")),
    "track/quality": ("irregularity_monitor", ("recorder",)),
    "replay/residuals": ("comparison", ("recorder",)),
    "diagnostics": (None, ("recorder",)),
}
#: Nodes whose heartbeat must keep coming (the player ends by itself).
WATCHED = ("recorder", "comparison", "settlement_accumulator", "train_passage", "track_response",
           "irregularity_monitor")


class ReplayGraphLauncher(GraphLauncher):
    """The launcher of the replay's graph (module docstring).

    Parameters
    ----------
    measured_bag : the measured run
    plan : the replay plan (:func:`track_twin.scenario.replay.replay_plan`), written to
        ``plan_file`` for the accumulator
    plan_file : where the plan is written (JSON)
    rate : the player's speed factor on the measured time (> 0)
    config_file : scenario YAML of the nodes (or a ``truth.yaml`` of ``field simulate``), None for
        the defaults
    bag_dir, log_dir, env, namespace, ... : as :class:`~track_twin.nodes.launcher.GraphLauncher`
    """

    def __init__(self, measured_bag: Path, plan: dict, plan_file: Path, rate: float, config_file: str | None,
                 bag_dir: Path, log_dir: Path, env: dict[str, str], *,
                 extra_children: dict[str, list[str]] | None = None,
                 extra_waits: dict[str, tuple[str, ...]] | None = None, **kwargs: Any):
        self.rate = float(rate)
        run_id = kwargs.pop("run_id", None)
        super().__init__(config_file, bag_dir, log_dir, env, run_id=run_id, extra_children={}, **kwargs)
        self.plan = plan
        self.plan_file = Path(plan_file).resolve()
        self.plan_file.write_text(json.dumps(plan) + "\n", encoding="utf-8")
        self.expected_residuals = len(plan["passages"]) + len(plan["surveys"])
        players = {}
        for name, (_, topics) in PLAYERS.items():
            remaps = []
            if self.namespace != "/":  # the bag's absolute names, played under the namespace
                for t in topics:
                    remaps += ["-r", f"{t}:={self.resolve(t)}"]
            players[name] = [sys.executable, "-m", "track_twin.nodes.player", str(Path(measured_bag).resolve()),
                             "--rate", repr(self.rate), "--start-paused", "--topics", *topics,
                             "--ros-args", "-r", f"__node:={name}", *remaps, "-p", f"run_id:={self.run_id}",
                             "-p", "wait_subscribers:=1", "-p", "linger_s:=0.5"]
        self.extra_children = {**players, **dict(extra_children or {})}
        self.names = ("recorder", "settlement_accumulator", "train_passage", "track_response", "irregularity_monitor",
                      "comparison") + tuple(self.extra_children)
        self.edges = {self.resolve(t): e for t, e in REPLAY_EDGES.items()}
        for child, topics in (extra_waits or {}).items():
            for t in topics:
                pub, subs = self.edges.get(self.resolve(t), (None, ()))
                self.edges[self.resolve(t)] = (pub, subs + (child,))
        ns = "" if self.namespace == "/" else self.namespace
        self.extra_args = {**self.extra_args,
                           "recorder": ["-p", f"regex:=^{ns}/(field|replay)/"],
                           "settlement_accumulator": ["-p", f"replay_plan:={self.plan_file}"],
                           "train_passage": ["-p", "measured_traffic:=true",
                                             "-p", f"chainage_origin_m:={float(plan['origin_m'])!r}"]}
        self._players_done = False
        self.residuals = 0

    def say(self, text: str) -> None:
        if self.stream is not None:
            self.stream.write(f"track-twin replay: {text}\n")
            self.stream.flush()

    def _make_node(self, domain: int):
        from std_srvs.srv import Trigger

        from diagnostic_msgs.msg import DiagnosticArray

        from .comparison import COMPARISON_TOPICS
        from .topics import qos_profile

        node = super()._make_node(domain)
        self._resume = {n: node.create_client(Trigger, f"{n}/resume") for n in PLAYERS}
        self._Trigger = Trigger
        node.create_subscription(DiagnosticArray, "replay/residuals", self._on_residuals,
                                 qos_profile(COMPARISON_TOPICS["replay/residuals"]))
        return node

    def _on_residuals(self, msg: Any) -> None:
        if self._ours(msg):
            self.residuals += 1

    def _missing_services(self) -> list[str]:
        # the accumulator starts by itself on the measured trains: the player's resume is what
        # the replay calls
        return [f"{n}/resume" for n, c in self._resume.items() if not c.service_is_ready()]

    def _start_loop(self) -> None:
        """Resume the player (it was started paused)."""
        futures = {n: c.call_async(self._Trigger.Request()) for n, c in self._resume.items()}
        end = time.monotonic() + 10.0
        while not all(f.done() for f in futures.values()):
            self._poll()
            if time.monotonic() > end:
                raise _Failure("the player did not answer ~/resume within 10 s")
            self._executor.spin_once(timeout_sec=0.02)
        for n, f in futures.items():
            if not f.result().success:
                raise _Failure(f"{n} refused to resume: {f.result().message}", n)
        self.say(f"playing the measured run into the twin at rate {self.rate:g}")

    def _check_children(self) -> None:
        done = 0
        for c in self.children.values():
            rc = c.proc.poll()
            if rc is None:
                continue
            if c.name in PLAYERS and rc == 0:
                done += 1
                continue
            raise _Failure(f"node `{c.name}` exited with code {rc}", c.name)
        if done == len(PLAYERS) and not self._players_done:
            self._players_done = True
            self.say("the player has played everything")
        self._finished = self._players_done and self.residuals >= self.expected_residuals

    def _check_heartbeats(self) -> None:
        now = time.monotonic()
        for name in WATCHED:
            last = self._seen.get(name, self._watch_all_from)
            if last is None:
                continue
            silent = now - max(last, self._listen_since)
            if silent > self.heartbeat_timeout_s:
                raise _Failure(f"node `{name}` stopped answering: no heartbeat for {silent:.1f} s", name)
        self._last_poll = now

    def _final_quality_in(self) -> bool:
        # every planned passage and survey compared; the final geometry's quality follows the
        # last survey's prediction within the launcher's drain
        return self._finished

