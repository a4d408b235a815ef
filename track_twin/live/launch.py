"""The live bridge as one more child of the launcher: ``track-twin run --live [--port 8765]``.

:func:`add_live_arguments` adds ``--live``, ``--port``, ``--http-port`` and ``--host`` to a verb;
:func:`live_children` turns them into the ``extra_children`` of
:class:`~track_twin.nodes.launcher.GraphLauncher` (``{}`` without ``--live``), after checking
that ``foxglove-sdk`` is installed and the ports are free, so that a run that cannot be served
fails before anything starts, in one line.
"""

from __future__ import annotations

import argparse
import socket
import sys
from pathlib import Path

from ..core.errors import ConfigError

__all__ = ["LIVE_WAITS", "add_live_arguments", "bridge_command", "live_children", "live_urls"]

NAME = "live_bridge"


def add_live_arguments(parser: argparse.ArgumentParser) -> None:
    """``--live``, ``--port``, ``--http-port``, ``--host`` (the bridge's servers)."""
    parser.add_argument("--live", action="store_true",
                        help="also start the live bridge: every topic over the Foxglove WebSocket protocol "
                        "(ws://HOST:PORT) and the web dashboard (http://HOST:HTTP_PORT/); needs the [live] extra")
    parser.add_argument("--port", type=int, default=8765, metavar="PORT",
                        help="Foxglove WebSocket port of --live (default 8765)")
    parser.add_argument("--http-port", type=int, default=None, metavar="PORT",
                        help="dashboard HTTP port of --live (default PORT + 1; -1: no dashboard)")
    parser.add_argument("--host", default="127.0.0.1",
                        help="address the --live servers bind to (default 127.0.0.1: this machine only)")


#: Topics the bridge must have subscribed to before the loop starts: what the dashboard draws
#: (the history of D1 max is built from every quality message) and what a Foxglove layout plots.
LIVE_WAITS = ("track/geometry", "track/settlement", "track/quality", "train/passage")


def bridge_command(*, host: str = "127.0.0.1", port: int = 8765, http_port: int = 8766,
                   params_file: Path | None = None) -> list[str]:
    """The command line that runs the bridge node (same interpreter)."""
    cmd = [sys.executable, "-m", "track_twin.live.bridge", "--ros-args", "-r", f"__node:={NAME}"]
    if params_file is not None:
        cmd += ["--params-file", str(params_file)]
    return cmd + ["-p", f"host:={host}", "-p", f"port:={int(port)}", "-p", f"http_port:={int(http_port)}"]


def _check_port(host: str, port: int, what: str) -> None:
    if not 0 <= port <= 65535:
        raise ConfigError(f"`{what}` must be 0-65535, got {port}")
    if port == 0:
        return
    with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind((host, port))
        except OSError as exc:
            raise ConfigError(f"`{what}` {port} on {host} is not available: {exc.strerror or exc}") from None


def _http_port(args: argparse.Namespace) -> int:
    return args.port + 1 if args.http_port is None and args.port else (0 if args.http_port is None else args.http_port)


def live_children(args: argparse.Namespace, params_file: Path | None = None) -> dict[str, list[str]]:
    """``{"live_bridge": command}`` with ``--live``, else ``{}``; raises ``ConfigError`` when the
    foxglove-sdk is missing or a port is taken."""
    if not getattr(args, "live", False):
        return {}
    from . import require_foxglove

    require_foxglove()
    http = _http_port(args)
    _check_port(args.host, args.port, "--port")
    if http != -1:
        _check_port(args.host, http, "--http-port")
    return {NAME: bridge_command(host=args.host, port=args.port, http_port=http, params_file=params_file)}


def live_urls(args: argparse.Namespace) -> str:
    """One line naming where to connect (for the verb's progress output)."""
    http = _http_port(args)
    dash = f", dashboard http://{args.host}:{http}/" if http not in (-1, 0) else ""
    return f"live: Foxglove WebSocket ws://{args.host}:{args.port}{dash}"
