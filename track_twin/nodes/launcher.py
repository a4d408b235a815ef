"""The twin's launcher: every node and the recorder as its own process, supervised.

There is no ``launch``/``ros2 launch`` in the wheels, so this is the project's own:

1. start the recorder, then the four nodes (``python -m track_twin.nodes.<node>``) with the
   shipped params file, ``config_file``, ``autostart:=false`` and ``wait_subscribers:=2`` (the
   volatile ``train/passage`` and ``track/response`` wait for the next node *and* the recorder),
   in the environment of :func:`track_twin.ros_env.ros_env` (localhost discovery, a fresh
   ``ROS_DOMAIN_ID`` unless set, ``AMENT_PREFIX_PATH``); each child's output goes to
   ``<log_dir>/<node>.log``, the pids to ``<log_dir>/pids``;
2. wait until the graph is connected: a small in-process node (``track_twin_launcher``) sees
   every expected publisher and subscription (by node name, the recorder's included) and the
   accumulator's ``~/reset`` service;
3. call ``~/reset`` (N = 0): the accumulator publishes the initial geometry and the loop runs
   across the processes; progress on stderr from ``track/settlement``;
4. the loop has ended when the accumulator reports ``state=finished`` on ``/diagnostics`` and
   the quality of the final geometry is in; after a short drain (the nodes have no timers, so
   nothing is published any more) every process gets SIGINT; the recorder closes the bag.

A child that exits early, an ERROR status of a node's computation (``passage``, ``response``,
``loop``, ``evaluation``), the time limit or Ctrl-C stop everything at once (SIGINT, SIGKILL
after ``STOP_GRACE_S``), well within 5 s; the outcome names the node and the tail of its
output.  If the recorder itself was lost, the bag is recovered into ``<bag>_recovered``.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, TextIO

from ..ros_env import GRAPH_KEYS

__all__ = ["GraphLauncher", "NODES", "RunOutcome", "default_params_file"]

#: Processes of the graph, in start order (the recorder first, so it sees every publisher).
NODES = ("recorder", "settlement_accumulator", "train_passage", "track_response", "irregularity_monitor")
PHYSICS = NODES[1:]

#: topic -> (publishing node, subscribing nodes) the graph must show before the loop starts.
EDGES = {
    "/track/geometry": ("settlement_accumulator", ("train_passage", "irregularity_monitor", "recorder")),
    "/track/settlement": ("settlement_accumulator", ("recorder",)),
    "/train/passage": ("train_passage", ("track_response", "recorder")),
    "/vehicle/state": ("train_passage", ("recorder",)),
    "/track/response": ("track_response", ("settlement_accumulator", "recorder")),
    "/track/quality": ("irregularity_monitor", ("recorder",)),
    "/diagnostics": (None, ("recorder",)),
}
#: Status names whose ERROR means the loop cannot go on.
FATAL_TASKS = ("train_passage: passage", "track_response: response", "settlement_accumulator: loop",
               "irregularity_monitor: evaluation")
#: Seconds between SIGINT and SIGKILL when stopping.
STOP_GRACE_S = 3.0
#: Seconds to let the recorder take in the last messages before the nodes stop.
DRAIN_S = 0.3


def default_params_file() -> Path | None:
    """The shipped ``config/track_twin.params.yaml`` (source tree, else the installed share)."""
    here = Path(__file__).resolve().parents[2] / "config" / "track_twin.params.yaml"
    if here.is_file():
        return here
    shared = Path(sys.prefix) / "share" / "track_twin" / "config" / "track_twin.params.yaml"
    return shared if shared.is_file() else None


@dataclass
class Child:
    name: str
    proc: subprocess.Popen
    log_path: Path

    def tail(self, lines: int = 12) -> str:
        try:
            text = self.log_path.read_text(errors="replace")
        except OSError:
            return ""
        return "\n".join(text.rstrip().splitlines()[-lines:])


@dataclass
class RunOutcome:
    """How a run ended.  ``code``: 0 finished, 1 failed, 130 interrupted."""

    code: int
    reason: str
    node: str | None = None
    tail: str = ""
    settlement: Any = None  # the last SettlementState seen
    quality: Any = None  # the last TrackQuality seen
    timings: dict[str, float] = field(default_factory=dict)
    recovered: Path | None = None
    exit_codes: dict[str, int | None] = field(default_factory=dict)


class _Failure(Exception):
    def __init__(self, reason: str, node: str | None = None):
        super().__init__(reason)
        self.reason, self.node = reason, node


class GraphLauncher:
    """Starts, connects, runs and stops the twin's processes (see the module docstring).

    Parameters
    ----------
    config_file : scenario YAML (absolute path) or None for the defaults
    bag_dir : bag directory to create (must not exist)
    log_dir : where each process's output goes
    env : environment for the children (:func:`track_twin.ros_env.ros_env`)
    params_file : ROS params file for every node (default: the shipped one)
    progress : stream for progress lines (None: quiet)
    timeout_s : limit on the whole loop
    sim_time : run on the section's service time: ``publish_clock:=true`` on the accumulator and
        ``use_sim_time:=true`` on the four nodes (the recorder keeps wall-clock receive times)
    extra_children : name -> command line of further processes (e.g. the live bridge), started
        after the nodes with the same environment, supervised and stopped like them
    """

    def __init__(self, config_file: str | None, bag_dir: Path, log_dir: Path, env: dict[str, str], *,
                 params_file: Path | None = None, progress: TextIO | None = sys.stderr,
                 timeout_s: float = 600.0, startup_timeout_s: float = 60.0,
                 extra_args: dict[str, list[str]] | None = None, sim_time: bool = False,
                 extra_children: dict[str, list[str]] | None = None):
        self.config_file = config_file
        self.bag_dir = Path(bag_dir).resolve()
        self.log_dir = Path(log_dir)
        self.env = env
        self.params_file = params_file if params_file is not None else default_params_file()
        self.stream = progress
        self.timeout_s = timeout_s
        self.startup_timeout_s = startup_timeout_s
        self.extra_args = extra_args or {}
        self.sim_time = sim_time
        # further processes (name -> command line), started after the graph's nodes, supervised
        # and stopped with them (e.g. the live bridge of `track-twin run --live`)
        self.extra_children = dict(extra_children or {})
        self.names = NODES + tuple(n for n in self.extra_children if n not in NODES)
        self.edges = dict(EDGES)
        if sim_time:  # the accumulator's service-time clock drives every node's clock
            self.edges["/clock"] = ("settlement_accumulator", ("recorder",) + PHYSICS)
        self.children: dict[str, Child] = {}
        self._settlement = None
        self._quality = None
        self._finished = False
        self._fatal: tuple[str, str] | None = None

    # -- output ---------------------------------------------------------------------------------
    def say(self, text: str) -> None:
        if self.stream is not None:
            self.stream.write(f"track-twin run: {text}\n")
            self.stream.flush()

    # -- processes ------------------------------------------------------------------------------
    def _command(self, name: str) -> list[str]:
        cmd = [sys.executable, "-m", f"track_twin.nodes.{name}", "--ros-args", "-r", f"__node:={name}"]
        if self.params_file is not None:
            cmd += ["--params-file", str(self.params_file)]
        if name == "recorder":
            cmd += ["-p", f"bag:={self.bag_dir}"]
        else:
            value = self.config_file or "''"  # YAML '' : the empty string (the paper's case)
            cmd += ["-p", f"config_file:={value}"]
        if name == "settlement_accumulator":
            cmd += ["-p", "autostart:=false"]
        if name in ("train_passage", "track_response"):
            cmd += ["-p", "wait_subscribers:=2"]
        if self.sim_time and name in PHYSICS:
            cmd += ["-p", "use_sim_time:=true"] + (["-p", "publish_clock:=true"] if name == "settlement_accumulator" else [])
        return cmd + list(self.extra_args.get(name, ()))

    def _start_all(self) -> None:
        self.log_dir.mkdir(parents=True, exist_ok=True)
        for name in self.names:
            log = self.log_dir / f"{name}.log"
            cmd = self.extra_children[name] if name in self.extra_children else self._command(name)
            with open(log, "w") as out:
                proc = subprocess.Popen(cmd, env=self.env, stdout=out, stderr=subprocess.STDOUT,
                                        stdin=subprocess.DEVNULL, start_new_session=True)
            self.children[name] = Child(name, proc, log)
        # for whoever must clean up after a launcher that was itself killed (tests do)
        (self.log_dir / "pids").write_text("".join(f"{n} {c.proc.pid}\n" for n, c in self.children.items()))

    def _check_children(self) -> None:
        for c in self.children.values():
            rc = c.proc.poll()
            if rc is not None:
                raise _Failure(f"node `{c.name}` exited with code {rc}", c.name)

    def _stop(self, names: tuple[str, ...]) -> None:
        live = [self.children[n] for n in names if n in self.children and self.children[n].proc.poll() is None]
        for c in live:
            try:
                c.proc.send_signal(signal.SIGINT)
            except ProcessLookupError:
                pass
        end = time.monotonic() + STOP_GRACE_S
        for c in live:
            try:
                c.proc.wait(timeout=max(0.0, end - time.monotonic()))
            except subprocess.TimeoutExpired:
                try:
                    os.killpg(c.proc.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                c.proc.wait(timeout=5)

    # -- the launcher's own node ------------------------------------------------------------------
    def _make_node(self):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.context import Context
        from rclpy.node import Node
        from track_twin_msgs.msg import SettlementState, TrackQuality
        from track_twin_msgs.srv import Reset

        from .topics import qos_profile, spec

        for key in GRAPH_KEYS:
            if key in self.env:
                os.environ[key] = self.env[key]
        self._ctx = Context()
        rclpy.init(args=[], context=self._ctx, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        node = Node("track_twin_launcher", context=self._ctx)
        node.create_subscription(SettlementState, "track/settlement", self._on_settlement, qos_profile(spec("track/settlement")))
        node.create_subscription(TrackQuality, "track/quality", self._on_quality, qos_profile(spec("track/quality")))
        node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, qos_profile(spec("/diagnostics")))
        self._reset = node.create_client(Reset, "/settlement_accumulator/reset")
        self._Reset = Reset
        from rclpy.executors import SingleThreadedExecutor

        self._executor = SingleThreadedExecutor(context=self._ctx)
        self._executor.add_node(node)
        return node

    def _on_settlement(self, msg: Any) -> None:
        self._settlement = msg
        stop = f", stopped: {msg.stop_reason}" if msg.stop else ""
        self.say(f"iteration {msg.iteration}: N = {msg.load_cycles:,.0f} cycles (ΔN {msg.delta_cycles:,.0f}), "
                 f"max settlement {msg.settlement_max_m * 1e3:.3f} mm{stop}")

    def _on_quality(self, msg: Any) -> None:
        self._quality = msg

    def _on_diagnostics(self, msg: Any) -> None:
        for s in msg.status:
            level = s.level[0] if isinstance(s.level, (bytes, bytearray)) else int(s.level)
            if s.name == "settlement_accumulator: loop":
                values = {kv.key: kv.value for kv in s.values}
                if values.get("state") == "finished":
                    self._finished = True
            if level == 2 and s.name in FATAL_TASKS and self._fatal is None:
                self._fatal = (s.name.split(":")[0], s.message)

    def _spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while True:
            left = end - time.monotonic()
            if left <= 0:
                return
            self._executor.spin_once(timeout_sec=min(left, 0.05))

    def _connected(self, node: Any) -> list[str]:
        """What the graph still misses (empty: connected)."""
        missing = []
        for topic, (pub, subs) in self.edges.items():
            pubs = {i.node_name for i in node.get_publishers_info_by_topic(topic)}
            got = {i.node_name for i in node.get_subscriptions_info_by_topic(topic)}
            if pub is not None and pub not in pubs:
                missing.append(f"{topic} publisher {pub}")
            missing += [f"{topic} subscriber {s}" for s in subs if s not in got]
        if not self._reset.service_is_ready():
            missing.append("/settlement_accumulator/reset")
        return missing

    # -- the run --------------------------------------------------------------------------------
    def run(self, on_started: Callable[[dict[str, int]], None] | None = None,
            on_connected: Callable[[], None] | None = None) -> RunOutcome:
        """Start, connect, run the loop, stop (module docstring).  ``on_started(pids)`` is called
        once the processes are started, ``on_connected()`` when the loop is about to start."""
        t0 = time.monotonic()
        timings: dict[str, float] = {}
        node = None
        outcome: RunOutcome
        try:
            try:
                self._start_all()
                if on_started is not None:
                    on_started({n: c.proc.pid for n, c in self.children.items()})
                self.say(f"started {len(self.children)} processes (ROS_DOMAIN_ID={self.env.get('ROS_DOMAIN_ID')}, "
                         f"discovery {self.env.get('ROS_AUTOMATIC_DISCOVERY_RANGE')}); logs in {self.log_dir}")
                node = self._make_node()
                end = time.monotonic() + self.startup_timeout_s
                while True:
                    self._check_children()
                    missing = self._connected(node)
                    if not missing:
                        break
                    if time.monotonic() > end:
                        raise _Failure(f"graph not connected after {self.startup_timeout_s:g} s: missing {', '.join(missing[:4])}")
                    self._spin(0.05)
                timings["startup_s"] = time.monotonic() - t0
                self.say(f"graph connected in {timings['startup_s']:.2f} s; running the loop")
                if on_connected is not None:
                    on_connected()
                t_loop = time.monotonic()
                self._start_loop()
                end = t_loop + self.timeout_s
                final_seen_at = None
                while True:
                    self._check_children()
                    if self._fatal is not None:
                        raise _Failure(f"node `{self._fatal[0]}` failed: {self._fatal[1]}", self._fatal[0])
                    if self._finished and final_seen_at is None:
                        final_seen_at = time.monotonic()
                    if final_seen_at is not None and self._final_quality_in():
                        break
                    if final_seen_at is not None and time.monotonic() - final_seen_at > 5.0:
                        break  # the quality of the final geometry never came: report what there is
                    if time.monotonic() > end:
                        raise _Failure(f"the loop did not finish within {self.timeout_s:g} s")
                    self._spin(0.02)
                self._spin(DRAIN_S)
                timings["loop_s"] = time.monotonic() - t_loop
                t_stop = time.monotonic()
                # the nodes publish nothing once the loop has finished (no timers), so the
                # recorder can stop with them: it has taken everything in during the drain
                self._stop(self.names)
                timings["shutdown_s"] = time.monotonic() - t_stop
                reason = self._settlement.stop_reason if self._settlement is not None else "finished"
                outcome = RunOutcome(0, reason)
            except _Failure as f:
                outcome = self._abort(f.reason, f.node)
            except KeyboardInterrupt:
                signal.signal(signal.SIGINT, signal.SIG_IGN)
                outcome = self._abort("interrupted (Ctrl-C)", None, code=130)
        finally:
            self._stop(self.names)  # idempotent: nothing left on the normal path
            if node is not None:
                node.destroy_node()
                import rclpy

                rclpy.try_shutdown(context=self._ctx)
        timings["total_s"] = time.monotonic() - t0
        outcome.timings = {**timings, **outcome.timings}
        outcome.settlement, outcome.quality = self._settlement, self._quality
        outcome.exit_codes = {n: c.proc.returncode for n, c in self.children.items()}
        return outcome

    def _start_loop(self) -> None:
        req = self._Reset.Request(load_cycles=0.0)
        fut = self._reset.call_async(req)
        end = time.monotonic() + 10.0
        while not fut.done():
            self._check_children()
            if time.monotonic() > end:
                raise _Failure("settlement_accumulator did not answer ~/reset within 10 s", "settlement_accumulator")
            self._executor.spin_once(timeout_sec=0.05)
        res = fut.result()
        if not res.success:
            raise _Failure(f"settlement_accumulator refused to start: {res.message}", "settlement_accumulator")

    def _final_quality_in(self) -> bool:
        s, q = self._settlement, self._quality
        return s is not None and q is not None and q.iteration == s.iteration

    def _abort(self, reason: str, node: str | None, code: int = 1) -> RunOutcome:
        """Stop everything now (SIGINT all, SIGKILL after the grace); recover a lost bag."""
        t = time.monotonic()
        self._stop(self.names)
        outcome = RunOutcome(code, reason, node)
        outcome.timings["abort_stop_s"] = time.monotonic() - t
        if node is not None and node in self.children:
            outcome.tail = self.children[node].tail()
        rec = self.children.get("recorder")
        mcap = self.bag_dir / f"{self.bag_dir.name}_0.mcap"
        if rec is not None and mcap.is_file() and not (self.bag_dir / "metadata.yaml").is_file():
            from ..bag import recover_bag

            dst = self.bag_dir.with_name(self.bag_dir.name + "_recovered")
            try:
                recover_bag(self.bag_dir, dst)
                outcome.recovered = dst
            except Exception as exc:  # noqa: BLE001 - report, the run has failed anyway
                self.say(f"could not recover {self.bag_dir}: {exc}")
        return outcome
