"""``live_bridge`` node: the twin's topics over the Foxglove WebSocket protocol, and the dashboard.

Every twin topic (and, with ``all_topics``, every topic of the graph) is subscribed *raw* once a
publisher of it is seen, with the QoS its publishers offer (the recorder's rule), and each
message's CDR bytes go unchanged to a Foxglove channel of the same name, advertised with the
``ros2msg`` schema rosbag2 embeds in a bag (:func:`track_twin.bag.schema.message_definition`) and
``cdr`` encoding: Foxglove (or any client of the protocol) decodes them as it decodes the bags.
Nothing is deserialised on this path, so the bridge costs the graph one more subscriber.

Latched topics (all publishers transient-local: geometry, settlement, quality) keep their last
message; a client that subscribes to one of them later is sent that message at once (to that
client only), as a transient-local subscription would be.

The same process serves the web dashboard (:mod:`.dashboard`) over HTTP and feeds its JSON
channel ``/live/dashboard``, built only while a client is subscribed to it.

The servers bind to ``host`` (127.0.0.1 unless asked otherwise).  Run:
``live_bridge --ros-args -p port:=8765 -p http_port:=8766`` (``port:=0``: any free port; the
chosen ports are logged).
"""

from __future__ import annotations

import functools
import json
import sys
import threading
import time
from dataclasses import dataclass
from typing import Any

from ..core.errors import ConfigError
from ..core.params import Config, param

__all__ = ["LiveBridge", "LiveBridgeConfig", "main", "usage"]

NODE_NAME = "live_bridge"


@dataclass(frozen=True)
class LiveBridgeConfig(Config):
    """Live bridge parameters (ROS parameters of the same names, no prefix)."""

    SECTION = "live_bridge"
    host: str = param("127.0.0.1", unit="-", doc="address the WebSocket and HTTP servers bind to")
    port: int = param(8765, unit="-", doc="Foxglove WebSocket port (0: any free port)", ge=0, le=65535)
    http_port: int = param(8766, unit="-", doc="dashboard HTTP port (0: any free port, -1: no dashboard)", ge=-1, le=65535)
    all_topics: bool = param(False, unit="-", doc="bridge every topic of the graph, not only the twin's")
    discovery_period_s: float = param(0.2, unit="s", doc="how often the graph is searched for new topics", gt=0.0, le=60.0)


def usage() -> str:
    """The ``--help`` text: how to run it and its parameters (the nodes' common layout)."""
    from ..nodes.cli_args import node_usage

    return node_usage(
        "live_bridge",
        "Serve the twin's topics over the Foxglove WebSocket protocol (ros2msg schemas, cdr payloads) "
        "and the web dashboard over HTTP, bound to 127.0.0.1 unless `host` says otherwise. Open "
        "ws://HOST:PORT in Foxglove (Open connection > Foxglove WebSocket); the dashboard is "
        "http://HOST:HTTP_PORT/.",
        [("", LiveBridgeConfig)],
    )


def _make_node_class():
    """The node class (built lazily: rclpy and foxglove are imported only when it runs)."""
    from rclpy.node import Node

    from ..bag import BagError, message_class
    from ..bag.schema import message_definition
    from ..nodes.diagnostics import DiagnosticsPublisher, Level
    from ..nodes.params import ConfigParameters
    from ..nodes.recorder import adapted_qos
    from ..nodes.topics import TOPICS
    from . import require_foxglove
    from .dashboard import DASHBOARD_SCHEMA, DASHBOARD_TOPIC, DashboardServer, DashboardState

    foxglove = require_foxglove()
    from foxglove.websocket import ServerListener
    from rclpy.qos import DurabilityPolicy

    class _Listener(ServerListener):
        def __init__(self, bridge: "LiveBridge"):
            self.bridge = bridge

        def on_subscribe(self, client: Any, channel: Any) -> None:
            self.bridge._on_client_subscribe(client.id, channel.id)

        def on_unsubscribe(self, client: Any, channel: Any) -> None:
            self.bridge._on_client_unsubscribe(client.id, channel.id)

    class LiveBridge(Node):
        """Bridges the twin's topics to Foxglove clients and serves the dashboard (module docstring)."""

        #: dashboard inputs: topic -> DashboardState method
        DASHBOARD_INPUTS = {"track/geometry": "on_geometry", "track/settlement": "on_settlement",
                            "track/quality": "on_quality"}

        def __init__(self, node_name: str = NODE_NAME, **kwargs: Any):
            super().__init__(node_name, **kwargs)
            self._params = ConfigParameters(self, LiveBridgeConfig, prefix="", read_only=("host", "port", "http_port"))
            cfg = self._params.config
            self._ctx = foxglove.Context()
            self._lock = threading.Lock()
            self._channels: dict[str, Any] = {}  # ROS topic -> foxglove Channel
            self._topic_of_channel: dict[int, str] = {}
            self._latched: dict[str, tuple[bytes, int]] = {}  # topic -> (last CDR bytes, log time ns)
            self._subs: dict[str, Any] = {}
            self._skipped: set[str] = set()
            self._subscribed: set[tuple[int, int]] = set()
            self._counts: dict[str, int] = {}
            self._wanted = {self.resolve_topic_name(t.name) for t in TOPICS}
            self._dashboard_inputs = {self.resolve_topic_name(k): v for k, v in self.DASHBOARD_INPUTS.items()}
            self._dash_state = DashboardState()
            self._dash_json: str | None = None
            try:
                self._server = foxglove.start_server(name="track_twin", host=cfg.host, port=cfg.port, context=self._ctx,
                                                     server_listener=_Listener(self))
            except Exception as exc:  # the SDK raises a RuntimeError naming the OS error
                raise ConfigError(f"cannot serve the Foxglove WebSocket on {cfg.host}:{cfg.port}: {exc}") from None
            self.ws_port = int(self._server.port)
            self._dash_channel = foxglove.Channel(DASHBOARD_TOPIC, schema=DASHBOARD_SCHEMA, context=self._ctx)
            self._topic_of_channel[self._dash_channel.id()] = DASHBOARD_TOPIC
            self._http = None
            self.http_port = None
            if cfg.http_port >= 0:
                try:
                    self._http = DashboardServer(cfg.host, cfg.http_port, self.ws_port)
                except OSError as exc:
                    self._server.stop()
                    raise ConfigError(f"cannot serve the dashboard on {cfg.host}:{cfg.http_port}: {exc.strerror or exc}") from None
                self.http_port = self._http.port
            self._diag = DiagnosticsPublisher(self)
            self._discover()
            self._discovery_timer = self.create_timer(cfg.discovery_period_s, self._discover)
            self._status_timer = self.create_timer(1.0, self._report)
            dash = f"; dashboard on http://{cfg.host}:{self.http_port}/" if self.http_port is not None else ""
            self.get_logger().info(f"Foxglove WebSocket on ws://{cfg.host}:{self.ws_port}{dash}")

        # -- ROS side ----------------------------------------------------------------------------
        def _discover(self) -> None:
            for name, types in self.get_topic_names_and_types():
                if name in self._subs or name in self._skipped:
                    continue
                if not (self._params.config.all_topics or name in self._wanted):
                    continue
                publishers = self.get_publishers_info_by_topic(name)
                if not publishers:
                    continue  # wait for a publisher and its QoS
                if len(types) != 1:
                    self._skip(name, f"has {len(types)} types ({', '.join(types)})")
                    continue
                type_name = types[0]
                try:
                    cls = message_class(type_name)
                    definition = message_definition(type_name)
                except BagError as exc:
                    self._skip(name, str(exc))
                    continue
                offered = [p.qos_profile for p in publishers]
                qos = adapted_qos(offered, depth=10)
                channel = foxglove.Channel(
                    name, message_encoding="cdr", context=self._ctx,
                    schema=foxglove.Schema(name=type_name, encoding="ros2msg", data=definition.encode("utf-8")),
                )
                latched = qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
                with self._lock:
                    self._channels[name] = channel
                    self._topic_of_channel[channel.id()] = name
                self._subs[name] = self.create_subscription(
                    cls, name, functools.partial(self._on_message, name, channel, latched, cls), qos, raw=True)
                self.get_logger().info(f"bridging {name} ({type_name}{', latched' if latched else ''})")

        def _skip(self, name: str, reason: str) -> None:
            self._skipped.add(name)
            self.get_logger().warning(f"not bridging {name}: {reason}")

        def _on_message(self, topic: str, channel: Any, latched: bool, cls: type, data: bytes) -> None:
            now = time.time_ns()
            if latched:
                with self._lock:
                    self._latched[topic] = (data, now)
            self._counts[topic] = self._counts.get(topic, 0) + 1
            channel.log(data, log_time=now)
            method = self._dashboard_inputs.get(topic)
            if method is not None:
                self._dashboard_update(method, cls, data, now)

        def _dashboard_update(self, method: str, cls: type, data: bytes, now: int) -> None:
            from rclpy.serialization import deserialize_message

            # the state is kept up to date always (three small messages per iteration), so
            # that a dashboard opened late draws the history it missed; the JSON is built
            # only for a subscribed page
            msg = deserialize_message(data, cls)
            with self._lock:  # the server threads read the state too (late subscribers)
                getattr(self._dash_state, method)(msg)
                if not self._dash_state.ready:
                    return
                if not self._dash_channel.has_sinks():
                    self._dash_json = None  # stale: rebuilt for the next page that subscribes
                    return
                self._dash_json = text = json.dumps(self._dash_state.snapshot(), allow_nan=False)
            self._dash_channel.log(text.encode("utf-8"), log_time=now)

        # -- Foxglove side (server threads) ---------------------------------------------------------
        def _on_client_subscribe(self, client_id: int, channel_id: int) -> None:
            with self._lock:
                self._subscribed.add((client_id, channel_id))
                topic = self._topic_of_channel.get(channel_id)
                if topic is None:
                    return
                if topic == DASHBOARD_TOPIC:
                    channel, last = self._dash_channel, None
                    if self._dash_json is None and self._dash_state.ready:
                        self._dash_json = json.dumps(self._dash_state.snapshot(), allow_nan=False)
                    if self._dash_json is not None:
                        last = (self._dash_json.encode("utf-8"), time.time_ns())
                else:
                    last = self._latched.get(topic)
                    channel = self._channels.get(topic)
            if last is not None and channel is not None:
                # the latched state, to this client only (its sink id is its client id)
                channel.log(last[0], log_time=last[1], sink_id=client_id)

        def _on_client_unsubscribe(self, client_id: int, channel_id: int) -> None:
            with self._lock:
                self._subscribed.discard((client_id, channel_id))

        def _report(self) -> None:
            with self._lock:
                subs = len(self._subscribed)
                clients = len({c for c, _ in self._subscribed})
            self._diag.report("server", Level.OK, f"serving {len(self._channels)} topics to {clients} client(s)", {
                "websocket": f"ws://{self._params.config.host}:{self.ws_port}",
                "dashboard": "" if self.http_port is None else f"http://{self._params.config.host}:{self.http_port}/",
                "channels": len(self._channels), "subscriptions": subs, "clients": clients,
                "messages": sum(self._counts.values()),
            })

        def destroy_node(self) -> None:
            if getattr(self, "_http", None) is not None:
                self._http.stop()
                self._http = None
            if getattr(self, "_server", None) is not None:
                self._server.stop()
                self._server = None
            super().destroy_node()

    return LiveBridge


def __getattr__(name: str):
    if name == "LiveBridge":
        return _make_node_class()
    raise AttributeError(name)


def main(args: list[str] | None = None) -> int:
    argv = sys.argv[1:] if args is None else list(args)
    if "-h" in argv or "--help" in argv:
        # before rclpy: `--ros-args --help` would otherwise be rcl's own usage or a traceback
        sys.stdout.write(usage())
        return 0
    from ..nodes.common import node_main
    from . import FOXGLOVE_MISSING

    try:
        import foxglove  # noqa: F401
    except ImportError:
        sys.stderr.write(f"[FATAL] [{NODE_NAME}]: {FOXGLOVE_MISSING}\n")
        return 1
    cls = _make_node_class()
    return node_main(cls, NODE_NAME, None if args is None else [sys.argv[0], *argv])


if __name__ == "__main__":
    sys.exit(main())
