"""``/diagnostics`` for every node: ``diagnostic_msgs/DiagnosticArray`` the way users expect.

Status names are ``"<node>: <task>"``; levels OK=0, WARN=1, ERROR=2, STALE=3; values are
key/value strings (numbers with 6 significant digits and their unit in the key when given).
There is no ``diagnostic_updater`` wheel, hence this small helper.
"""

from __future__ import annotations

import enum
import math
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
    """Publishes a node's statuses on ``/diagnostics`` (stamped with the node's clock)."""

    def __init__(self, node: Any):
        from diagnostic_msgs.msg import DiagnosticArray

        from .topics import qos_profile, spec

        self._node = node
        self._pub = node.create_publisher(DiagnosticArray, "/diagnostics", qos_profile(spec("/diagnostics")))

    @property
    def node_name(self) -> str:
        return self._node.get_name()

    @property
    def publisher(self) -> Any:
        """The ``/diagnostics`` publisher (e.g. to wait until what it sent is acknowledged)."""
        return self._pub

    def status(self, task: str, level: Level | int, message: str, values: Mapping[str, Any] | None = None):
        """A status of this node (see :func:`diagnostic_status`)."""
        return diagnostic_status(self.node_name, task, level, message, values)

    def publish(self, *statuses: Any) -> None:
        """Publish ``statuses`` (``DiagnosticStatus``) in one array."""
        stamp = self._node.get_clock().now().to_msg()
        self._pub.publish(diagnostic_array(statuses, stamp))

    def report(self, task: str, level: Level | int, message: str, values: Mapping[str, Any] | None = None) -> None:
        """Publish one status of ``task``."""
        self.publish(self.status(task, level, message, values))
