"""``track-twin watch``: what a running twin is doing, in a terminal.

:class:`WatchModel` takes in the twin's messages (settlement, quality, ``/diagnostics``,
``/rosout`` warnings, and the arrival of every twin topic for its rate) and renders the view
as lines: iteration, N, settlement max/mean, the EN 13848 class per segment as a coloured bar,
cycles and date to the intervention limit, each node's health and message rates, the last
warnings.  :func:`watch` runs an in-process node on the chosen domain and redraws the view
with ``curses`` (``q`` quits), or prints plain lines when stdout is not a terminal (one per
iteration and per warning), ending when the loop has finished.
"""

from __future__ import annotations

import collections
import math
import sys
import time
from dataclasses import dataclass
from typing import Any, Callable, TextIO

__all__ = ["WatchModel", "watch"]

#: class names by TrackQuality.VERDICT_*
CLASSES = ("ok", "alert", "intervention", "immediate_action")
#: a node whose last status is older than this is shown stale (diagnostics come at >= 1 Hz)
STALE_S = 3.0
LEVELS = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}


@dataclass
class Line:
    """One line of the view: text, and optional colour runs ``(start, length, colour index)``."""

    text: str
    runs: tuple[tuple[int, int, int], ...] = ()
    bold: bool = False


def _mm(m: float) -> str:
    return f"{m * 1e3:.3f} mm"


def _cycles(c: float | None, date: str = "") -> str:
    if c is None or not math.isfinite(c):
        return "not reached (D1 trend not worsening)"
    if c == 0:
        return "reached at N = 0"
    return f"N = {c:,.0f}" + (f" ({date})" if date else "")


class WatchModel:
    """The state shown by ``track-twin watch`` (see the module docstring)."""

    def __init__(self, domain_id: int, rate_window_s: float = 5.0, max_warnings: int = 6):
        self.domain_id = domain_id
        self.rate_window_s = rate_window_s
        self.settlement: Any = None
        self.quality: Any = None
        self.nodes: dict[str, dict[str, Any]] = {}  # node -> {task: (level, message, t)}
        self.warnings: collections.deque[str] = collections.deque(maxlen=max_warnings)
        self._arrivals: dict[str, collections.deque[float]] = {}
        self.new_warnings: list[str] = []
        self._unprinted: list[Any] = []  # settlements not yet printed as plain lines
        self._quality_of: dict[int, Any] = {}  # iteration -> its quality
        self.started = time.monotonic()

    # -- input --------------------------------------------------------------------------------
    def on_message(self, topic: str, now: float) -> None:
        q = self._arrivals.setdefault(topic, collections.deque())
        q.append(now)

    def on_settlement(self, msg: Any) -> None:
        self.settlement = msg
        self._unprinted.append(msg)

    def on_quality(self, msg: Any) -> None:
        self.quality = msg
        self._quality_of[int(msg.iteration)] = msg

    def on_diagnostics(self, msg: Any, now: float) -> None:
        for s in msg.status:
            level = s.level[0] if isinstance(s.level, (bytes, bytearray)) else int(s.level)
            node, _, task = s.name.partition(": ")
            tasks = self.nodes.setdefault(node, {})
            old = tasks.get(task)
            tasks[task] = (level, s.message, now)
            # a warning when a status first reaches WARN or worse, or changes level: not each
            # time a persistent condition (a section in alert) is re-reported with new numbers
            if level >= 1 and (old is None or old[0] != level):
                self._warn(f"{LEVELS.get(level, level)} {s.name}: {s.message}")

    def on_log(self, msg: Any) -> None:
        """A ``rcl_interfaces/Log`` from ``/rosout``: WARN (30) and above are kept."""
        if msg.level >= 30:
            self._warn(f"{'WARN' if msg.level < 40 else 'ERROR' if msg.level < 50 else 'FATAL'} [{msg.name}] {msg.msg}")

    def _warn(self, text: str) -> None:
        self.warnings.append(text)
        self.new_warnings.append(text)

    # -- derived ------------------------------------------------------------------------------
    def rates(self, now: float) -> dict[str, float]:
        """Messages per second of each topic over the last ``rate_window_s``."""
        out = {}
        for topic, q in self._arrivals.items():
            while q and q[0] < now - self.rate_window_s:
                q.popleft()
            out[topic] = len(q) / self.rate_window_s
        return out

    def finished(self) -> bool:
        """The loop has ended and the quality of its last geometry is in."""
        s, q = self.settlement, self.quality
        return bool(s is not None and s.stop and q is not None and q.iteration == s.iteration)

    def health(self, now: float) -> list[tuple[str, str, int, str]]:
        """Per node: (name, state text, level, last message) from its latest statuses."""
        rows = []
        for node in sorted(self.nodes):
            tasks = self.nodes[node]
            last = max(t for _, _, t in tasks.values())
            level = max(lv for lv, _, _ in tasks.values())
            worst = max(tasks.items(), key=lambda kv: (kv[1][0], kv[1][2]))
            if now - last > STALE_S:
                rows.append((node, f"STALE ({now - last:.0f} s)", 3, worst[1][1]))
            else:
                rows.append((node, LEVELS.get(level, str(level)), level, f"{worst[0]}: {worst[1][1]}"))
        return rows

    def segment_bar(self, width: int) -> Line:
        """The quality class per 200 m segment as a bar of ``width`` cells, coloured by class."""
        q = self.quality
        if q is None or not len(q.segment_start_m):
            return Line("segments: (no quality yet)")
        verdicts = list(bytes(q.segment_verdict)) if isinstance(q.segment_verdict, (bytes, bytearray)) else [int(v) for v in q.segment_verdict]
        starts = list(q.segment_start_m)
        end = starts[-1] + 200.0 if len(starts) == 1 else starts[-1] + (starts[-1] - starts[-2])
        if self.settlement is not None and len(self.settlement.sleeper_x_m):
            end = max(float(self.settlement.sleeper_x_m[-1]), starts[-1] + 1e-9)
        prefix = "segments: "
        cells = max(10, width - len(prefix) - 2)
        runs = []
        text = prefix
        pos = len(prefix)
        for i, x0 in enumerate(starts):
            x1 = starts[i + 1] if i + 1 < len(starts) else end
            n = max(1, round(cells * (x1 - x0) / (end - starts[0])))
            v = min(verdicts[i] if i < len(verdicts) else 3, 3)
            label = CLASSES[v][: max(0, n)]
            block = label.center(n, "#")
            runs.append((pos, n, v))
            text += block
            pos += n
        return Line(text, tuple(runs))

    def lines(self, width: int, now: float) -> list[Line]:
        """The whole view, top to bottom."""
        out = [Line(f"track_twin watch - domain {self.domain_id} - q quits", bold=True)]
        s, q = self.settlement, self.quality
        if s is None:
            out.append(Line(f"waiting for a twin on ROS_DOMAIN_ID={self.domain_id} "
                            f"({now - self.started:.0f} s; start one with the same ROS_DOMAIN_ID)"))
        else:
            state = f"finished ({s.stop_reason})" if s.stop else "running"
            out.append(Line(f"iteration {s.iteration}   N = {s.load_cycles:,.0f} cycles (dN {s.delta_cycles:,.0f})   {state}"))
            out.append(Line(f"settlement  max {_mm(s.settlement_max_m)}   mean {_mm(s.settlement_mean_m)}"))
        if q is not None:
            out.append(Line(f"quality     {q.quality_class} (iteration {q.iteration}): D1 max {_mm(q.d1_max_m)} at "
                            f"x = {q.d1_max_x_m:.1f} m  (AL {_mm(q.alert_limit_m)}, IL {_mm(q.intervention_limit_m)})"))
            out.append(self.segment_bar(width))
            out.append(Line(f"to IL       {_cycles(q.cycles_to_intervention_limit, q.date_intervention_limit)}"))
            out.append(Line(f"to AL       {_cycles(q.cycles_to_alert_limit, q.date_alert_limit)}"))
        out.append(Line(""))
        out.append(Line("nodes", bold=True))
        for name, state, level, msg in self.health(now):
            text = f"  {name:<24} {state:<12} {msg}"
            out.append(Line(text, ((2 + 25, len(state), {0: 0, 1: 1, 2: 3, 3: 2}[min(level, 3)]),)))
        if not self.nodes:
            out.append(Line("  (no /diagnostics yet)"))
        out.append(Line(""))
        out.append(Line("topics (msg/s over the last %.0f s)" % self.rate_window_s, bold=True))
        for topic, hz in sorted(self.rates(now).items()):
            out.append(Line(f"  {topic:<24} {hz:6.1f}"))
        out.append(Line(""))
        out.append(Line("last warnings", bold=True))
        out.extend(Line("  " + w) for w in self.warnings)
        if not self.warnings:
            out.append(Line("  (none)"))
        return [Line(li.text[: max(1, width - 1)], li.runs, li.bold) for li in out]

    def plain_events(self, flush: bool = False) -> list[str]:
        """Lines for a non-terminal: the new warnings, and one line per iteration, printed once
        the quality of its geometry is in (or a later iteration came first, or ``flush``)."""
        out = [f"warning: {w}" for w in self.new_warnings]
        self.new_warnings.clear()
        while self._unprinted:
            s = self._unprinted[0]
            q = self._quality_of.get(s.iteration)
            if q is None and len(self._unprinted) == 1 and not flush:
                break  # the quality of this geometry is still to come
            self._unprinted.pop(0)
            text = (f"iteration {s.iteration}: N = {s.load_cycles:,.0f} cycles, settlement max {_mm(s.settlement_max_m)} "
                    f"mean {_mm(s.settlement_mean_m)}")
            if q is not None:
                text += (f", quality {q.quality_class} (D1 max {_mm(q.d1_max_m)}), "
                         f"IL {_cycles(q.cycles_to_intervention_limit, q.date_intervention_limit)}")
            if s.stop:
                text += f", stopped: {s.stop_reason}"
            out.append(text)
        return out


class _Subscriber:
    """The in-process node that feeds a :class:`WatchModel`."""

    def __init__(self, model: WatchModel, domain_id: int, namespace: str):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.qos import QoSProfile

        from ..bag import message_class
        from ..nodes.topics import TOPICS, qos_profile
        from ..ros_env import node_defaults

        node_defaults()
        self.ctx = Context()
        rclpy.init(args=[], context=self.ctx, domain_id=domain_id,
                   signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        self.node = Node("track_twin_watch", namespace=namespace or None, context=self.ctx,
                         start_parameter_services=False)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        decoded: dict[str, Callable[[Any], None]] = {
            "track/settlement": model.on_settlement, "track/quality": model.on_quality,
            "diagnostics": lambda m: model.on_diagnostics(m, time.monotonic()),
        }
        from rclpy.serialization import deserialize_message

        for t in TOPICS:
            cls = message_class(t.type)
            name = self.node.resolve_topic_name(t.name)
            fn = decoded.get(t.name)

            def callback(data: bytes, name=name, cls=cls, fn=fn) -> None:
                model.on_message(name, time.monotonic())
                if fn is not None:  # only the small messages are decoded; rates need no decoding
                    fn(deserialize_message(data, cls))

            self.node.create_subscription(cls, t.name, callback, qos_profile(t), raw=True)
        from rcl_interfaces.msg import Log

        self.node.create_subscription(Log, "/rosout", model.on_log, QoSProfile(depth=50))

    def spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=max(0.0, min(0.05, end - time.monotonic())))

    def close(self) -> None:
        import rclpy

        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)


def _curses_loop(model: WatchModel, sub: _Subscriber, refresh_s: float, duration_s: float | None) -> None:
    import curses

    def main(scr: Any) -> None:
        curses.curs_set(0)
        scr.nodelay(True)
        colours = {}
        if curses.has_colors():
            curses.start_color()
            curses.use_default_colors()
            for i, c in enumerate((curses.COLOR_GREEN, curses.COLOR_YELLOW, curses.COLOR_MAGENTA, curses.COLOR_RED)):
                curses.init_pair(i + 1, curses.COLOR_BLACK, c)
                colours[i] = curses.color_pair(i + 1)
        end = None if duration_s is None else time.monotonic() + duration_s
        while end is None or time.monotonic() < end:
            sub.spin(refresh_s)
            key = scr.getch()
            if key in (ord("q"), ord("Q")):
                return
            h, w = scr.getmaxyx()
            scr.erase()
            for row, line in enumerate(model.lines(w, time.monotonic())[: h]):
                try:
                    scr.addstr(row, 0, line.text, curses.A_BOLD if line.bold else 0)
                    for start, n, c in line.runs:
                        if c in colours and start < w - 1:
                            scr.addstr(row, start, line.text[start:start + n][: w - 1 - start], colours[c])
                except curses.error:
                    pass  # a line that does not fit a tiny window
            scr.refresh()

    curses.wrapper(main)


def watch(domain_id: int, *, namespace: str = "", refresh_s: float = 0.25, duration_s: float | None = None,
          stream: TextIO | None = None, tty: bool | None = None) -> int:
    """Watch the twin on ``domain_id`` until ``q`` (terminal), the loop's end (plain lines) or
    ``duration_s``.  Returns the exit code (0)."""
    stream = sys.stdout if stream is None else stream
    tty = stream.isatty() if tty is None else tty
    model = WatchModel(domain_id)
    sub = _Subscriber(model, domain_id, namespace)
    try:
        if tty:
            _curses_loop(model, sub, refresh_s, duration_s)
            return 0
        stream.write(f"track-twin watch: watching ROS_DOMAIN_ID={domain_id}{' namespace ' + namespace if namespace else ''}\n")
        stream.flush()
        end = None if duration_s is None else time.monotonic() + duration_s
        while end is None or time.monotonic() < end:
            sub.spin(refresh_s)
            for line in model.plain_events():
                stream.write(line + "\n")
            stream.flush()
            if model.finished():
                stream.write("track-twin watch: the loop has finished\n")
                return 0
        for line in model.plain_events(flush=True):
            stream.write(line + "\n")
        return 0
    finally:
        sub.close()
