"""Fixtures of the live tests: the isolated ROS graphs of ``tests/nodes/conftest.py``, free ports."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))  # fgclient, cdp
from fgclient import free_port  # noqa: E402

_spec = importlib.util.spec_from_file_location("_nodes_conftest", HERE.parent / "nodes" / "conftest.py")
_nodes = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_nodes)
ros_procs = _nodes.ros_procs
Processes = _nodes.Processes


@pytest.fixture
def graph_context(ros_procs, monkeypatch):
    """An rclpy context in this process, in the graph of ``ros_procs`` (same domain)."""
    from track_twin.ros_env import GRAPH_KEYS

    for key in GRAPH_KEYS:
        if key in ros_procs.env:
            monkeypatch.setenv(key, ros_procs.env[key])
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    try:
        yield ctx
    finally:
        rclpy.try_shutdown(context=ctx)


@pytest.fixture
def ports():
    """Two free TCP ports on 127.0.0.1 (WebSocket, HTTP)."""
    return free_port(), free_port()
