"""The twin's launcher: every node and the recorder as its own process, supervised.

There is no ``launch``/``ros2 launch`` in the wheels, so this is the project's own:

0. claim a domain: the launcher's own small node (``track_twin_launcher``, in the run's
   namespace) looks at the graph of the candidate ``ROS_DOMAIN_ID`` for ``DOMAIN_PROBE_S`` (less
   when it finds one) for another twin's node names in the same namespace (another launcher
   included).  A domain the user chose (``--domain-id`` or ``ROS_DOMAIN_ID``) that has one is
   refused (unless ``allow_shared_domain``); without a choice the next candidate of
   :func:`track_twin.ros_env.domain_candidates` is tried;
1. start the recorder, then the four nodes (``python -m track_twin.nodes.<node>``) with the
   shipped params file, ``config_file``, ``run_id``, ``autostart:=false`` and
   ``wait_subscribers:=2`` (the volatile ``train/passage`` and ``track/response`` wait for the
   next node *and* the recorder), under ``-r __ns:=<namespace>``, in the environment of
   :func:`track_twin.ros_env.ros_env` with the claimed domain; each child's output goes to
   ``<log_dir>/<node>.log``, the pids to ``<log_dir>/pids``; every child dies with the launcher
   (``PR_SET_PDEATHSIG`` = SIGTERM, :func:`track_twin.nodes.common.bind_to_launcher`);
2. wait until the graph is connected: the launcher's node sees every expected publisher and
   subscription (by node name and namespace, the recorder's included) and the accumulator's
   ``~/reset`` service;
3. call ``~/reset`` (N = 0): the accumulator publishes the initial geometry and the loop runs
   across the processes; progress on stderr from ``track/settlement`` (of this run only: the
   run id is in every message's ``header.frame_id`` and every status's ``hardware_id``);
4. the loop has ended when the accumulator reports ``state=finished`` on ``diagnostics`` and
   the quality of the final geometry is in; after a short drain every process gets SIGINT; the
   recorder closes the bag.

A child that exits early, an ERROR status of a node's computation (``passage``, ``response``,
``loop``, ``evaluation``), a node whose heartbeat has been silent for ``heartbeat_timeout_s``
(stopped, frozen), the time limit, or SIGINT / SIGTERM / SIGHUP to the launcher stop everything
at once (SIGINT + SIGCONT to every child, SIGKILL after ``STOP_GRACE_S``, ``RECORDER_GRACE_S``
for the recorder), within 5 s; the outcome names the node and the tail of its output, and the
exit code of a signal is 128 + its number (130, 143, 129).  Signals only set a flag that the
supervision loop reads every few tens of milliseconds, so they never land inside rclpy.  If the
recorder itself was lost, the bag is recovered into ``<bag>_recovered``.
"""

from __future__ import annotations

import os
import secrets
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, TextIO

from ..ros_env import GRAPH_KEYS, domain_candidates
from .common import LAUNCHER_PID_ENV, run_id_of_frame

__all__ = ["GraphLauncher", "NODES", "RunOutcome", "default_params_file", "new_run_id"]

#: Processes of the graph, in start order (the recorder first, so it sees every publisher).
NODES = ("recorder", "settlement_accumulator", "train_passage", "track_response", "irregularity_monitor")
PHYSICS = NODES[1:]
#: The launcher's own node.
LAUNCHER_NODE = "track_twin_launcher"
#: Node names that make a namespace of a domain "taken by a twin".
TWIN_NODES = NODES + (LAUNCHER_NODE,)

#: topic (relative to the namespace) -> (publishing node, subscribing nodes) the graph must show
#: before the loop starts.
EDGES = {
    "track/geometry": ("settlement_accumulator", ("train_passage", "irregularity_monitor", "recorder")),
    "track/settlement": ("settlement_accumulator", ("recorder",)),
    "train/passage": ("train_passage", ("track_response", "recorder")),
    "vehicle/state": ("train_passage", ("recorder",)),
    "track/response": ("track_response", ("settlement_accumulator", "recorder")),
    "track/quality": ("irregularity_monitor", ("recorder",)),
    "diagnostics": (None, ("recorder",)),
}
#: Status names whose ERROR means the loop cannot go on.
FATAL_TASKS = ("train_passage: passage", "track_response: response", "settlement_accumulator: loop",
               "irregularity_monitor: evaluation")
#: Seconds between SIGINT and SIGKILL for the four nodes when stopping (they hold nothing that
#: is not in the bag already).
STOP_GRACE_S = 2.5
#: Seconds the recorder gets to close the bag before SIGKILL (then the bag is recovered).
RECORDER_GRACE_S = 3.5
#: Seconds to let the recorder take in the last messages before the nodes stop.
DRAIN_S = 0.3
#: Seconds the domain check looks for another twin (measured: a running twin's node names are
#: seen 0.05-0.5 s after a new participant appears on an idle machine).
DOMAIN_PROBE_S = 1.5
#: Automatic domain choice: candidates tried before giving up.
DOMAIN_TRIES = 8
#: A gap of this many seconds between two supervision polls is the launcher's own stall (a
#: loaded machine): heartbeats are judged only over time the launcher was listening.
OWN_STALL_S = 1.0


def new_run_id() -> str:
    """A fresh run id: ``run-<date>-<time>-<pid>-<4 hex>`` (a plain string in a ROS parameter)."""
    return f"run-{time.strftime('%Y%m%d-%H%M%S')}-{os.getpid()}-{secrets.token_hex(2)}"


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
    """How a run ended.  ``code``: 0 finished, 1 failed, 128 + signal number when stopped by a
    signal (130 SIGINT, 143 SIGTERM, 129 SIGHUP).  ``started``: whether any process was started
    (False: refused before, e.g. a busy domain)."""

    code: int
    reason: str
    node: str | None = None
    tail: str = ""
    settlement: Any = None  # the last SettlementState seen
    quality: Any = None  # the last TrackQuality seen
    timings: dict[str, float] = field(default_factory=dict)
    recovered: Path | None = None
    exit_codes: dict[str, int | None] = field(default_factory=dict)
    run_id: str = ""
    domain_id: int | None = None
    namespace: str = "/"
    started: bool = True


class _Failure(Exception):
    def __init__(self, reason: str, node: str | None = None):
        super().__init__(reason)
        self.reason, self.node = reason, node


class _Interrupted(Exception):
    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


#: How each handled signal is reported.
SIGNAL_REASONS = {signal.SIGINT: "interrupted (Ctrl-C)", signal.SIGTERM: "terminated (SIGTERM)",
                  signal.SIGHUP: "hung up (SIGHUP)"}


class GraphLauncher:
    """Starts, connects, runs and stops the twin's processes (see the module docstring).

    Parameters
    ----------
    config_file : scenario YAML (absolute path) or None for the defaults
    bag_dir : bag directory to create (must not exist)
    log_dir : where each process's output goes
    env : environment for the children (:func:`track_twin.ros_env.ros_env`); its
        ``ROS_DOMAIN_ID`` is replaced by the claimed domain
    params_file : ROS params file for every node (default: the shipped one)
    progress : stream for progress lines (None: quiet)
    timeout_s : limit on the whole loop
    sim_time : run on the section's service time: ``publish_clock:=true`` on the accumulator and
        ``use_sim_time:=true`` on the four nodes (the recorder keeps wall-clock receive times)
    namespace : ROS namespace of the graph (``"/"``: none); ``/clock`` is remapped into it with
        ``sim_time``
    domain_id : the user's ``ROS_DOMAIN_ID`` (refused when another twin is on it in
        ``namespace``), or None to pick a free one
    allow_shared_domain : skip the domain check (the run id still keeps the runs apart)
    heartbeat_timeout_s : a node whose heartbeat is silent this long stops the run
    run_id : id of this run (default :func:`new_run_id`)
    extra_children : name -> command line of further processes (e.g. the live bridge), started
        after the nodes with the same environment and namespace, supervised and stopped like them
    extra_waits : name -> topics that extra child must subscribe to before the loop starts (so a
        live view sees every iteration, not only those after it found the graph)
    """

    def __init__(self, config_file: str | None, bag_dir: Path, log_dir: Path, env: dict[str, str], *,
                 params_file: Path | None = None, progress: TextIO | None = sys.stderr,
                 timeout_s: float = 600.0, startup_timeout_s: float = 60.0,
                 extra_args: dict[str, list[str]] | None = None, sim_time: bool = False,
                 namespace: str = "/", domain_id: int | None = None, allow_shared_domain: bool = False,
                 heartbeat_timeout_s: float = 5.0, run_id: str | None = None,
                 domain_probe_s: float = DOMAIN_PROBE_S,
                 extra_children: dict[str, list[str]] | None = None,
                 extra_waits: dict[str, tuple[str, ...]] | None = None):
        self.config_file = config_file
        self.bag_dir = Path(bag_dir).resolve()
        self.log_dir = Path(log_dir)
        self.env = dict(env)
        self.params_file = params_file if params_file is not None else default_params_file()
        self.stream = progress
        self.timeout_s = timeout_s
        self.startup_timeout_s = startup_timeout_s
        self.extra_args = extra_args or {}
        self.sim_time = sim_time
        self.namespace = "/" + namespace.strip("/") if namespace.strip("/") else "/"
        self.domain_id = domain_id
        self.allow_shared_domain = allow_shared_domain
        self.heartbeat_timeout_s = heartbeat_timeout_s
        self.run_id = run_id or new_run_id()
        self.domain_probe_s = domain_probe_s
        # further processes (name -> command line), started after the graph's nodes, supervised
        # and stopped with them (e.g. the live bridge of `track-twin run --live`)
        self.extra_children = dict(extra_children or {})
        self.names = NODES + tuple(n for n in self.extra_children if n not in NODES)
        self.edges = {self.resolve(t): (pub, subs) for t, (pub, subs) in EDGES.items()}
        for child, topics in (extra_waits or {}).items():
            for t in topics:
                pub, subs = self.edges[self.resolve(t)]
                self.edges[self.resolve(t)] = (pub, subs + (child,))
        if sim_time:  # the accumulator's service-time clock drives every node's clock
            self.edges[self.clock_topic] = ("settlement_accumulator", ("recorder",) + PHYSICS)
        self.children: dict[str, Child] = {}
        self._killed: set[str] = set()  # children that had to be SIGKILLed when stopped
        self.domain: int | None = None
        self._node = None
        self._ctx = None
        self._settlement = None
        self._quality = None
        self._finished = False
        self._fatal: tuple[str, str] | None = None
        self._signal: int | None = None
        self._seen: dict[str, float] = {}  # node -> monotonic time of its last status of this run
        self._watch_all_from: float | None = None
        self._listen_since = time.monotonic()
        self._last_poll = time.monotonic()

    # -- names ----------------------------------------------------------------------------------
    def resolve(self, relative: str) -> str:
        """The absolute name of a name relative to the run's namespace."""
        return ("" if self.namespace == "/" else self.namespace) + "/" + relative.lstrip("/")

    @property
    def clock_topic(self) -> str:
        return self.resolve("clock") if self.namespace != "/" else "/clock"

    # -- output ---------------------------------------------------------------------------------
    def say(self, text: str) -> None:
        if self.stream is not None:
            self.stream.write(f"track-twin run: {text}\n")
            self.stream.flush()

    # -- signals --------------------------------------------------------------------------------
    def _on_signal(self, signum: int, frame: Any) -> None:
        # only a flag: the supervision loop acts on it (an exception raised here could land in
        # the middle of rclpy or subprocess and leave them half done)
        if self._signal is None:
            self._signal = signum

    def _install_signal_handlers(self) -> dict[int, Any]:
        if threading.current_thread() is not threading.main_thread():
            return {}
        previous = {}
        for sig in SIGNAL_REASONS:
            previous[sig] = signal.signal(sig, self._on_signal)
        return previous

    # -- processes ------------------------------------------------------------------------------
    def _command(self, name: str) -> list[str]:
        cmd = [sys.executable, "-m", f"track_twin.nodes.{name}", "--ros-args", "-r", f"__node:={name}"]
        if self.namespace != "/":
            cmd += ["-r", f"__ns:={self.namespace}"]
            if self.sim_time:
                cmd += ["-r", f"/clock:={self.clock_topic}"]
        if self.params_file is not None:
            cmd += ["--params-file", str(self.params_file)]
        cmd += ["-p", f"run_id:={self.run_id}"]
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
        env = {**self.env, "ROS_DOMAIN_ID": str(self.domain), LAUNCHER_PID_ENV: str(os.getpid())}
        for name in self.names:
            log = self.log_dir / f"{name}.log"
            if name in self.extra_children:
                cmd = list(self.extra_children[name])
                if self.namespace != "/":  # a further --ros-args section: the graph's namespace
                    cmd += ["--ros-args", "-r", f"__ns:={self.namespace}"]
            else:
                cmd = self._command(name)
            with open(log, "w") as out:
                # a session of its own: a Ctrl-C in the terminal reaches the launcher only, which
                # stops the children in order; PR_SET_PDEATHSIG (set by the child at start, see
                # bind_to_launcher) ends them if the launcher itself is killed
                proc = subprocess.Popen(cmd, env=env, stdout=out, stderr=subprocess.STDOUT,
                                        stdin=subprocess.DEVNULL, start_new_session=True)
            self.children[name] = Child(name, proc, log)
            # for whoever must clean up after a launcher that was itself killed (tests do)
            (self.log_dir / "pids").write_text("".join(f"{n} {c.proc.pid}\n" for n, c in self.children.items()))

    def _check_children(self) -> None:
        for c in self.children.values():
            rc = c.proc.poll()
            if rc is not None:
                raise _Failure(f"node `{c.name}` exited with code {rc}", c.name)

    def _check_heartbeats(self) -> None:
        now = time.monotonic()
        if now - self._last_poll > OWN_STALL_S:
            self._listen_since = now  # the launcher itself was not listening: judge from now on
        self._last_poll = now
        for name in NODES:
            last = self._seen.get(name, self._watch_all_from)
            if last is None:
                continue  # not heard of yet, and the graph is still starting
            silent = now - max(last, self._listen_since)
            if silent > self.heartbeat_timeout_s:
                raise _Failure(f"node `{name}` stopped answering: no heartbeat on {self.resolve('diagnostics')} "
                               f"for {silent:.1f} s (limit {self.heartbeat_timeout_s:g} s)", name)

    def _poll(self) -> None:
        """One supervision check: a signal, a child that exited, a silent node."""
        if self._signal is not None:
            raise _Interrupted(self._signal)
        self._check_children()
        self._check_heartbeats()

    def _stop(self, names: tuple[str, ...]) -> None:
        """SIGINT (+ SIGCONT, for a stopped one) to every live child; SIGKILL to its process
        group after its grace (``RECORDER_GRACE_S`` for the recorder, else ``STOP_GRACE_S``)."""
        live = [self.children[n] for n in names if n in self.children and self.children[n].proc.poll() is None]
        t0 = time.monotonic()
        for c in live:
            for sig in (signal.SIGINT, signal.SIGCONT):
                try:
                    os.kill(c.proc.pid, sig)
                except ProcessLookupError:
                    pass
        deadline = {c.name: t0 + (RECORDER_GRACE_S if c.name == "recorder" else STOP_GRACE_S) for c in live}
        while live:
            now = time.monotonic()
            for c in list(live):
                if c.proc.poll() is not None:
                    live.remove(c)
                elif now > deadline[c.name]:
                    self._killed.add(c.name)
                    try:
                        os.killpg(c.proc.pid, signal.SIGKILL)
                    except (ProcessLookupError, PermissionError):
                        pass
                    try:
                        c.proc.wait(timeout=2.0)
                    except subprocess.TimeoutExpired:  # pragma: no cover - SIGKILL cannot be ignored
                        pass
                    live.remove(c)
            if live:
                time.sleep(0.01)

    # -- the launcher's own node ------------------------------------------------------------------
    def _make_node(self, domain: int):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from track_twin_msgs.msg import SettlementState, TrackQuality
        from track_twin_msgs.srv import Reset

        from .topics import qos_profile, spec

        for key in GRAPH_KEYS:
            if key in self.env and key != "ROS_DOMAIN_ID":
                os.environ[key] = self.env[key]
        os.environ["ROS_DOMAIN_ID"] = str(domain)
        self._ctx = Context()
        rclpy.init(args=[], context=self._ctx, domain_id=domain,
                   signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        node = Node(LAUNCHER_NODE, namespace=self.namespace, context=self._ctx)
        node.create_subscription(SettlementState, "track/settlement", self._on_settlement, qos_profile(spec("track/settlement")))
        node.create_subscription(TrackQuality, "track/quality", self._on_quality, qos_profile(spec("track/quality")))
        node.create_subscription(DiagnosticArray, "diagnostics", self._on_diagnostics, qos_profile(spec("diagnostics")))
        self._reset = node.create_client(Reset, "settlement_accumulator/reset")
        self._Reset = Reset
        self._executor = SingleThreadedExecutor(context=self._ctx)
        self._executor.add_node(node)
        self._node = node
        return node

    def _destroy_node(self) -> None:
        if self._node is not None:
            import rclpy

            self._node.destroy_node()
            rclpy.try_shutdown(context=self._ctx)
            self._node = None

    def twins_seen(self, node: Any, wait_s: float) -> list[str]:
        """Other twins' node names (absolute) in this namespace of ``node``'s domain, looked for
        during at most ``wait_s`` (returns as soon as one is seen)."""
        end = time.monotonic() + wait_s
        while True:
            found = []
            own = False
            for name, ns in node.get_node_names_and_namespaces():
                if ns != self.namespace or name not in TWIN_NODES:
                    continue
                if name == LAUNCHER_NODE and not own:
                    own = True  # the first launcher node of this namespace is this one
                    continue
                found.append(self.resolve(name))
            if found or time.monotonic() >= end:
                return sorted(set(found))
            if self._signal is not None:
                raise _Interrupted(self._signal)
            time.sleep(0.05)

    def _claim_domain(self) -> None:
        """Choose the run's domain (module docstring, step 0); leaves the launcher's node on it."""
        given = self.domain_id is not None
        candidates = [int(self.domain_id)] if given else domain_candidates(count=DOMAIN_TRIES)
        busy: list[str] = []
        for d in candidates:
            node = self._make_node(d)
            others = [] if self.allow_shared_domain else self.twins_seen(node, self.domain_probe_s)
            if not others:
                self.domain = d
                return
            self._destroy_node()
            busy.append(f"{d} ({', '.join(others[:3])})")
            if given:
                raise _Failure(f"ROS_DOMAIN_ID {d} already has a twin in namespace {self.namespace} "
                               f"({', '.join(others[:3])}); choose another --domain-id or --namespace, "
                               "or pass --allow-shared-domain")
        raise _Failure(f"no free ROS_DOMAIN_ID: another twin is in namespace {self.namespace} on "
                       f"{'; '.join(busy)}; set --domain-id or --namespace")

    def _ours(self, msg: Any) -> bool:
        return run_id_of_frame(str(msg.header.frame_id)) == self.run_id

    def _on_settlement(self, msg: Any) -> None:
        if not self._ours(msg):
            return
        self._settlement = msg
        stop = f", stopped: {msg.stop_reason}" if msg.stop else ""
        self.say(f"iteration {msg.iteration}: N = {msg.load_cycles:,.0f} cycles (ΔN {msg.delta_cycles:,.0f}), "
                 f"max settlement {msg.settlement_max_m * 1e3:.3f} mm{stop}")

    def _on_quality(self, msg: Any) -> None:
        if self._ours(msg):
            self._quality = msg

    def _on_diagnostics(self, msg: Any) -> None:
        now = time.monotonic()
        for s in msg.status:
            if s.hardware_id != self.run_id:
                continue  # another run's (or a node started by hand)
            who, _, task = s.name.partition(": ")
            name = who.rsplit("/", 1)[-1]
            self._seen[name] = now
            level = s.level[0] if isinstance(s.level, (bytes, bytearray)) else int(s.level)
            if name == "settlement_accumulator" and task == "loop":
                values = {kv.key: kv.value for kv in s.values}
                if values.get("state") == "finished":
                    self._finished = True
            if level == 2 and f"{name}: {task}" in FATAL_TASKS and self._fatal is None:
                self._fatal = (name, s.message)

    def _spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while True:
            left = end - time.monotonic()
            if left <= 0 or self._signal is not None:
                return
            self._executor.spin_once(timeout_sec=min(left, 0.05))

    def _connected(self, node: Any) -> list[str]:
        """What the graph still misses (empty: connected): an edge's publisher or subscriber,
        or a service the run calls (:meth:`_missing_services`)."""
        missing = []
        ns = self.namespace
        for topic, (pub, subs) in self.edges.items():
            pubs = {i.node_name for i in node.get_publishers_info_by_topic(topic) if i.node_namespace == ns}
            got = {i.node_name for i in node.get_subscriptions_info_by_topic(topic) if i.node_namespace == ns}
            if pub is not None and pub not in pubs:
                missing.append(f"{topic} publisher {pub}")
            missing += [f"{topic} subscriber {s}" for s in subs if s not in got]
        return missing + self._missing_services()

    def _missing_services(self) -> list[str]:
        """Services the run calls that are not ready yet (the accumulator's reset)."""
        return [] if self._reset.service_is_ready() else [self.resolve("settlement_accumulator/reset")]

    # -- the run --------------------------------------------------------------------------------
    def run(self, on_started: Callable[[dict[str, int]], None] | None = None,
            on_connected: Callable[[], None] | None = None) -> RunOutcome:
        """Claim a domain, start, connect, run the loop, stop (module docstring).
        ``on_started(pids)`` is called once the processes are started, ``on_connected()`` when
        the loop is about to start."""
        t0 = time.monotonic()
        timings: dict[str, float] = {}
        outcome: RunOutcome
        previous = self._install_signal_handlers()
        try:
            try:
                self._claim_domain()
                timings["domain_s"] = time.monotonic() - t0
                if self._signal is not None:
                    raise _Interrupted(self._signal)
                self._start_all()
                if on_started is not None:
                    on_started({n: c.proc.pid for n, c in self.children.items()})
                ns = "" if self.namespace == "/" else f", namespace {self.namespace}"
                self.say(f"started {len(self.children)} processes (ROS_DOMAIN_ID={self.domain}{ns}, "
                         f"discovery {self.env.get('ROS_AUTOMATIC_DISCOVERY_RANGE')}, run id {self.run_id}); "
                         f"logs in {self.log_dir}")
                node = self._node
                end = time.monotonic() + self.startup_timeout_s
                while True:
                    self._poll()
                    missing = self._connected(node)
                    if not missing:
                        break
                    if time.monotonic() > end:
                        raise _Failure(f"graph not connected after {self.startup_timeout_s:g} s: missing {', '.join(missing[:4])}")
                    self._spin(0.05)
                timings["startup_s"] = time.monotonic() - t0
                self.say(f"graph connected in {timings['startup_s']:.2f} s; running the loop")
                self._watch_all_from = time.monotonic()  # from now on every node must be heard
                if on_connected is not None:
                    on_connected()
                t_loop = time.monotonic()
                self._start_loop()
                end = t_loop + self.timeout_s
                final_seen_at = None
                while True:
                    self._poll()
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
                self._poll()
                timings["loop_s"] = time.monotonic() - t_loop
                t_stop = time.monotonic()
                # the physics nodes publish nothing once the loop has finished (their only timer
                # is the heartbeat), so the recorder can stop with them: it has taken everything
                # in during the drain
                self._stop(self.names)
                timings["shutdown_s"] = time.monotonic() - t_stop
                if "recorder" in self._killed:  # it never closed the bag: say so, keep what it flushed
                    raise _Failure(f"the recorder did not close the bag within {RECORDER_GRACE_S:g} s of the "
                                   "stop and was killed", "recorder")
                reason = self._settlement.stop_reason if self._settlement is not None else "finished"
                outcome = RunOutcome(0, reason)
            except _Failure as f:
                outcome = self._abort(f.reason, f.node)
            except _Interrupted as i:
                outcome = self._abort(SIGNAL_REASONS.get(i.signum, f"signal {i.signum}"), None, code=128 + int(i.signum))
        finally:
            self._stop(self.names)  # idempotent: nothing left on the normal path
            try:
                self._destroy_node()
            finally:
                for sig, handler in previous.items():
                    signal.signal(sig, handler)
        timings["total_s"] = time.monotonic() - t0
        outcome.timings = {**timings, **outcome.timings}
        outcome.settlement, outcome.quality = self._settlement, self._quality
        outcome.exit_codes = {n: c.proc.returncode for n, c in self.children.items()}
        outcome.run_id, outcome.domain_id, outcome.namespace = self.run_id, self.domain, self.namespace
        outcome.started = bool(self.children)
        if self._signal is not None and outcome.code == 0:  # a signal during the final stop
            outcome.code = 128 + int(self._signal)
            outcome.reason = SIGNAL_REASONS.get(self._signal, f"signal {self._signal}")
        return outcome

    def _start_loop(self) -> None:
        req = self._Reset.Request(load_cycles=0.0)
        fut = self._reset.call_async(req)
        end = time.monotonic() + 10.0
        while not fut.done():
            self._poll()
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
        outcome.timings["abort_stop_s"] = time.monotonic() - t
        return outcome
