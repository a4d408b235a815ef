"""The replay's graph: a measured run and the twin's predictions of it played side by side.

``track-twin replay BAG --ros`` computes the predictions with the one-process engine
(:func:`track_twin.scenario.replay.replay`; its bag holds them on ``/replay/*``) and then runs
this graph with the project's launcher (:class:`~track_twin.nodes.launcher.GraphLauncher`: domain
claim, supervision, signals, stop, recovery of a lost bag):

* ``player_measured``: the player of the measured bag (``/field/survey``, ``/field/sensors``,
  ``/field/train_events``);
* ``player_predictions``: the player of the engine's ``/replay/geometry``, ``/replay/sensors`` and
  ``/replay/survey`` (the engine's own ``/replay/comparison`` is not played: the graph computes
  its residuals itself);
* ``comparison`` (:mod:`track_twin.nodes.comparison`): the residuals, live, on
  ``/replay/residuals``;
* ``recorder``: the twin's topics and every ``/field/*`` and ``/replay/*`` topic.

Both players start paused; once the graph is connected (every publisher and subscription of
:data:`REPLAY_EDGES` seen, the players' ``~/resume`` services ready) the launcher resumes them
together.  Both bags share the measured time base (the engine's bag starts at the measured run's
first message), so at one rate a prediction is played at its measurement's time.  The replay has
ended when both players have exited with 0 (each waits for its messages to be acknowledged);
after a short drain the comparison node and the recorder are stopped.

The settlement loop's nodes are not started: the engine has already run it on the measured
traffic.  Root namespace only (the players publish the bags' absolute names).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

from .launcher import GraphLauncher, _Failure

__all__ = ["PLAYERS", "REPLAY_EDGES", "ReplayGraphLauncher"]

#: The two players: name -> (bag role, topics played).
PLAYERS = {
    "player_measured": ("measured", ("/field/survey", "/field/sensors", "/field/train_events")),
    "player_predictions": ("predictions", ("/replay/geometry", "/replay/sensors", "/replay/survey")),
}
#: topic -> (publishing node, subscribing nodes) the graph must show before playback.
REPLAY_EDGES = {
    "field/survey": ("player_measured", ("comparison", "recorder")),
    "field/sensors": ("player_measured", ("comparison", "recorder")),
    "field/train_events": ("player_measured", ("recorder",)),
    "replay/survey": ("player_predictions", ("comparison", "recorder")),
    "replay/sensors": ("player_predictions", ("comparison", "recorder")),
    "replay/geometry": ("player_predictions", ("recorder",)),
    "replay/residuals": ("comparison", ("recorder",)),
    "diagnostics": (None, ("recorder",)),
}
#: Nodes whose heartbeat must keep coming (the players end by themselves).
WATCHED = ("recorder", "comparison")


class ReplayGraphLauncher(GraphLauncher):
    """The launcher of the replay's graph (module docstring).

    Parameters
    ----------
    measured_bag, predictions_bag : the measured run and the engine's bag
    rate : the players' speed factor on the measured time (> 0)
    config_file : scenario YAML of the comparison node (EN 13848 settings), None for defaults
    bag_dir, log_dir, env, ... : as :class:`~track_twin.nodes.launcher.GraphLauncher`
    """

    def __init__(self, measured_bag: Path, predictions_bag: Path, rate: float, config_file: str | None,
                 bag_dir: Path, log_dir: Path, env: dict[str, str], *,
                 extra_children: dict[str, list[str]] | None = None,
                 extra_waits: dict[str, tuple[str, ...]] | None = None, **kwargs: Any):
        self.rate = float(rate)
        bags = {"measured": Path(measured_bag).resolve(), "predictions": Path(predictions_bag).resolve()}
        run_id = kwargs.pop("run_id", None)
        super().__init__(config_file, bag_dir, log_dir, env, run_id=run_id, extra_children={}, **kwargs)
        players = {}
        for name, (role, topics) in PLAYERS.items():
            players[name] = [sys.executable, "-m", "track_twin.nodes.player", str(bags[role]), "--rate", repr(self.rate),
                             "--start-paused", "--topics", *topics,
                             "--ros-args", "-r", f"__node:={name}", "-p", f"run_id:={self.run_id}",
                             "-p", "wait_subscribers:=1", "-p", "linger_s:=0.5"]
        self.extra_children = {**players, **dict(extra_children or {})}
        self.names = ("recorder", "comparison") + tuple(self.extra_children)
        self.edges = {self.resolve(t): e for t, e in REPLAY_EDGES.items()}
        for child, topics in (extra_waits or {}).items():
            for t in topics:
                pub, subs = self.edges.get(self.resolve(t), (None, ()))
                self.edges[self.resolve(t)] = (pub, subs + (child,))
        self.extra_args = {**self.extra_args, "recorder": ["-p", "regex:=^/(field|replay)/"]}
        self._players_done = False

    def say(self, text: str) -> None:
        if self.stream is not None:
            self.stream.write(f"track-twin replay: {text}\n")
            self.stream.flush()

    def _make_node(self, domain: int):
        from std_srvs.srv import Trigger

        node = super()._make_node(domain)
        self._resume = {n: node.create_client(Trigger, f"{n}/resume") for n in PLAYERS}
        self._Trigger = Trigger
        return node

    def _missing_services(self) -> list[str]:
        # no accumulator here: the players' resume services are what the replay calls
        return [f"{n}/resume" for n, c in self._resume.items() if not c.service_is_ready()]

    def _start_loop(self) -> None:
        """Resume both players (they were started paused)."""
        futures = {n: c.call_async(self._Trigger.Request()) for n, c in self._resume.items()}
        end = time.monotonic() + 10.0
        while not all(f.done() for f in futures.values()):
            self._poll()
            if time.monotonic() > end:
                raise _Failure("the players did not answer ~/resume within 10 s")
            self._executor.spin_once(timeout_sec=0.02)
        for n, f in futures.items():
            if not f.result().success:
                raise _Failure(f"{n} refused to resume: {f.result().message}", n)
        self.say(f"playing the measured run and the predictions at rate {self.rate:g}")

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
            self.say("both players have played everything")
        self._finished = self._players_done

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
        # no quality to wait for: the comparison node has had DRAIN_S (the launcher's drain)
        # after both players' messages were acknowledged
        return self._finished

