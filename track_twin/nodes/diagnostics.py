"""``/diagnostics`` for every node: ``diagnostic_msgs/DiagnosticArray`` the way users expect.

Status names are ``"<node>: <task>"`` (``<namespace>/<node>: <task>`` for a node in a
namespace, without the leading ``/``); levels OK=0, WARN=1, ERROR=2, STALE=3; values are
key/value strings (numbers with 6 significant digits and their unit in the key when given);
``hardware_id`` is the run id the launcher gave the node (parameter ``run_id``), else
``track_twin`` + the node's namespace, so a monitor can tell two sections or runs apart.
There is no ``diagnostic_updater`` wheel, hence this small helper.

Heartbeat: besides its event statuses, every :class:`DiagnosticsPublisher` publishes
``<node>: heartbeat`` (OK, ``alive``) every ``diagnostics_period_s`` (node parameter, 1 s by
default, 0 = off), as ``diagnostic_updater`` does at its steady rate, so that a monitor (the
launcher) can tell a stalled node from a quiet one.  It is sent from a thread of its own, not by
the executor: a node busy in a long computation (a passage in the C kernel releases the GIL) is
still alive, while a stopped (SIGSTOP), frozen or dead process goes silent.

The topic is ``diagnostics`` relative to the node's namespace: ``/diagnostics`` for the default
graph, ``/section_a/diagnostics`` for a graph launched in ``/section_a``, so that the bag of one
section holds no status of another (remap ``diagnostics:=/diagnostics`` to merge them).
"""

from __future__ import annotations

import enum
import math
import os
import threading
import time
from typing import Any, Iterable, Mapping

__all__ = ["Level", "DiagnosticsPublisher", "diagnostic_array", "diagnostic_status", "format_value"]


class Level(enum.IntEnum):
    """``diagnostic_msgs/DiagnosticStatus`` levels."""

    OK = 0
    WARN = 1
    ERROR = 2
    STALE = 3


def format_value(value: Any) -> str:
    """A value as diagnostics show it: bools lower case, floats with 6 significant digits."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else f"{value:.6g}"
    return str(value)


def diagnostic_status(
    node: str,
    task: str,
    level: Level | int,
    message: str,
    values: Mapping[str, Any] | None = None,
    hardware_id: str = "",
):
    """One ``DiagnosticStatus`` named ``"<node>: <task>"``."""
    from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

    level = Level(level)
    return DiagnosticStatus(
        level=bytes([int(level)]),
        name=f"{node}: {task}",
        message=message,
        hardware_id=hardware_id,
        values=[KeyValue(key=str(k), value=format_value(v)) for k, v in (values or {}).items()],
    )


def diagnostic_array(statuses: Iterable[Any], stamp=None):
    """A ``DiagnosticArray`` of ``statuses`` stamped ``stamp`` (a ``builtin_interfaces/Time``)."""
    from diagnostic_msgs.msg import DiagnosticArray

    msg = DiagnosticArray(status=list(statuses))
    if stamp is not None:
        msg.header.stamp = stamp
    return msg


class DiagnosticsPublisher:
    """Publishes a node's statuses on ``diagnostics`` (stamped with the node's clock) and its
    heartbeat every ``diagnostics_period_s`` (see the module docstring).

    Parameters
    ----------
    node : the ``rclpy.node.Node`` whose statuses these are
    heartbeat : start the heartbeat thread (when the period parameter is > 0)
    """

    #: Task name of the periodic status.
    HEARTBEAT = "heartbeat"

    def __init__(self, node: Any, *, heartbeat: bool = True):
        from diagnostic_msgs.msg import DiagnosticArray

        from .common import run_id_of
        from .topics import qos_profile, spec

        self._node = node
        self._pub = node.create_publisher(DiagnosticArray, "diagnostics", qos_profile(spec("diagnostics")))
        self.run_id = run_id_of(node)
        ns = node.get_namespace()
        self.hardware_id = self.run_id or ("track_twin" + (ns if ns != "/" else ""))
        self.period_s = _period_parameter(node)
        self._t0 = time.monotonic()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        if heartbeat and self.period_s > 0:
            self._thread = threading.Thread(target=self._beat, name=f"{node.get_name()}-heartbeat", daemon=True)
            self._thread.start()

    @property
    def node_name(self) -> str:
        """``<node>``, or ``<namespace>/<node>`` for a node in a namespace (no leading ``/``)."""
        return self._node.get_fully_qualified_name().lstrip("/")

    @property
    def publisher(self) -> Any:
        """The ``diagnostics`` publisher (e.g. to wait until what it sent is acknowledged)."""
        return self._pub

    def status(self, task: str, level: Level | int, message: str, values: Mapping[str, Any] | None = None):
        """A status of this node (see :func:`diagnostic_status`), with this run's ``hardware_id``."""
        return diagnostic_status(self.node_name, task, level, message, values, hardware_id=self.hardware_id)

    def publish(self, *statuses: Any) -> None:
        """Publish ``statuses`` (``DiagnosticStatus``) in one array."""
        stamp = self._node.get_clock().now().to_msg()
        self._pub.publish(diagnostic_array(statuses, stamp))

    def report(self, task: str, level: Level | int, message: str, values: Mapping[str, Any] | None = None) -> None:
        """Publish one status of ``task``."""
        self.publish(self.status(task, level, message, values))

    def heartbeat(self) -> None:
        """Publish one ``heartbeat`` status now (the thread calls this every period)."""
        self.report(self.HEARTBEAT, Level.OK, "alive", {
            "period_s": self.period_s, "uptime_s": round(time.monotonic() - self._t0, 3), "pid": os.getpid(),
            "run_id": self.run_id})

    def close(self) -> None:
        """Stop the heartbeat (it also stops by itself once the node's context is shut down)."""
        self._stop.set()

    def _beat(self) -> None:
        ctx = self._node.context
        while not self._stop.is_set() and ctx.ok():
            try:
                self.heartbeat()
            except Exception:  # noqa: BLE001 - the node or its context is being destroyed
                return
            self._stop.wait(self.period_s)


def _period_parameter(node: Any) -> float:
    """The node's ``diagnostics_period_s`` (declared here unless the node did): >= 0, <= 3600 s."""
    from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
    from rclpy.parameter import Parameter

    from ..core.errors import ConfigError

    name = "diagnostics_period_s"
    if node.has_parameter(name):
        value = node.get_parameter(name).value
    else:
        desc = ParameterDescriptor(
            name=name, type=Parameter.Type.DOUBLE.value, read_only=True, dynamic_typing=True,
            description="period of the heartbeat status on diagnostics [s]; 0 = no heartbeat",
            additional_constraints=">= 0 and <= 3600",
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=3600.0, step=0.0)])
        try:
            value = node.declare_parameter(name, 1.0, desc).value
        except Exception as exc:  # noqa: BLE001 - rclpy's range / type errors, said in one line
            override = getattr(node, "_parameter_overrides", {}).get(name)
            got = "" if override is None else f", got {override.value!r}"
            raise ConfigError(f"parameter `{name}` must be a number >= 0 and <= 3600 s{got}") from exc
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"parameter `{name}` must be a number >= 0 and <= 3600 s, got {value!r}") from None
    if not (math.isfinite(value) and 0.0 <= value <= 3600.0):
        raise ConfigError(f"parameter `{name}` must be a number >= 0 and <= 3600 s, got {value!r}")
    return value
