"""The four twin nodes composed in one process (one executor), sharing one scenario set-up.

For tests and quick looks: the same node classes the launcher starts as separate processes,
built with a shared :class:`~track_twin.scenario.prediction.PredictionSetup` (built once) and optional
QoS overrides.  ``python -m track_twin.nodes.composed --ros-args -p config_file:=FILE`` runs the
loop to its end in this process and exits (add the recorder as its own process to record it).
"""

from __future__ import annotations

import sys
from typing import Any, Mapping

from .irregularity_monitor import IrregularityMonitorNode
from .settlement_accumulator import SettlementAccumulatorNode
from .track_response import TrackResponseNode
from .train_passage import TrainPassageNode

__all__ = ["NODE_CLASSES", "compose", "main"]

NODE_CLASSES = (SettlementAccumulatorNode, TrainPassageNode, TrackResponseNode, IrregularityMonitorNode)


def compose(setup: Any, *, context: Any = None, qos: Mapping[str, Any] | None = None,
            parameter_overrides: Mapping[str, list] | None = None) -> list[Any]:
    """The four nodes on ``setup``; ``parameter_overrides`` maps a node name to its
    ``rclpy.parameter.Parameter`` list.  The accumulator comes first."""
    nodes = []
    try:
        for cls in NODE_CLASSES:
            name = cls.__init__.__kwdefaults__["node_name"]
            nodes.append(cls(setup, qos=qos, context=context,
                             parameter_overrides=list((parameter_overrides or {}).get(name, ()))))
    except Exception:
        for n in nodes:
            n.destroy_node()
        raise
    return nodes


def main(args: list[str] | None = None) -> int:
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.node import Node

    from ..core.errors import TrackTwinError
    from ..ros_env import node_defaults
    from .common import load_setup

    node_defaults()
    rclpy.init(args=args)
    nodes: list[Any] = []
    code = 0
    try:
        probe = Node("composed_twin")
        config_file = probe.declare_parameter("config_file", "").value
        probe.destroy_node()
        nodes = compose(load_setup(config_file))
        ex = SingleThreadedExecutor()
        for n in nodes:
            ex.add_node(n)
        while rclpy.ok() and nodes[0].state != "finished":
            ex.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except TrackTwinError as exc:
        rclpy.logging.get_logger("composed_twin").fatal(str(exc))
        code = 1
    finally:
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
