"""ROS 2 nodes of the twin (one per module, each its own process) and their shared helpers.

:mod:`.topics` names every topic with its type and QoS, :mod:`.params` declares ROS parameters
from a core :class:`~track_twin.core.params.Config`, :mod:`.diagnostics` builds
``/diagnostics`` messages.  Physics never lives here: the nodes call :mod:`track_twin.core`.

May import rclpy, the message packages (``track_twin_msgs``, ``diagnostic_msgs``, ...),
:mod:`track_twin.core`, :mod:`track_twin.scenario` (the resolved scenario), :mod:`track_twin.bag`
(recorder, player, run report) and :mod:`track_twin.ros_env`; never the CLI.
"""
