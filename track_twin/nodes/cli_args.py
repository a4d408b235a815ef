"""Command lines of the console scripts: ``--help`` without a ROS context, flags -> parameters.

Every node script answers ``-h`` / ``--help`` — also after ``--ros-args``, where rcl itself
would fail on the unknown argument — with its usage and its parameter table, and exits 0
before rclpy is initialised (so ``recorder --help`` records nothing).  The recorder and the
player also take ``ros2 bag``-style flags (``player BAG --rate 2 --start-paused``); they are
turned into ``-p name:=value`` overrides appended after the user's own ROS arguments, so a
flag and a parameter are one thing, validated in one place (the node's ``Config``).
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any, Callable, Iterable, Sequence

__all__ = ["HELP_FLAGS", "help_exit", "node_usage", "parameter_args", "run_with_flags"]

HELP_FLAGS = ("-h", "--help")


def _params_text(configs: Iterable[tuple[str, Any]], extra: Sequence[tuple[str, str, str]] = ()) -> list[str]:
    rows = []
    for prefix, cls in configs:
        for s in cls.param_table():
            unit = "" if s.unit in ("", "-") else f" [{s.unit}]"
            bounds = s.bounds_text()
            default = "''" if s.default == "" else ("unset" if s.default is None else str(s.default))
            rows.append((f"{prefix}{s.name}", f"{s.doc}{unit}" + (f" ({bounds})" if bounds else "") + f"; default {default}"))
    rows += [(name, f"{doc} ({kind})") for name, kind, doc in extra]
    width = max((len(n) for n, _ in rows), default=0)
    return [f"  {n:<{width}}  {d}" for n, d in rows]


def node_usage(
    prog: str, doc: str | None, configs: Iterable[tuple[str, Any]] = (), extra: Sequence[tuple[str, str, str]] = (),
    flags: str = "",
) -> str:
    """The usage text of a node script: synopsis, the module's first paragraph, parameters."""
    first = (doc or "").strip().split("\n\n", 1)[0].replace("\n", " ")
    lines = [
        f"usage: {prog} {flags + ' ' if flags else ''}[--ros-args [-p NAME:=VALUE] [--params-file FILE] [-r FROM:=TO] ...]",
        "",
        first,
        "",
        "ROS parameters (-p NAME:=VALUE, or a --params-file):",
        *_params_text(configs, extra),
    ]
    return "\n".join(lines) + "\n"


def _argv(args: list[str] | None) -> list[str]:
    return list(sys.argv if args is None else args)


def help_exit(prog: str, usage: Callable[[], str], args: list[str] | None = None) -> int | None:
    """0 after printing the usage when ``--help``/``-h`` is anywhere in the command line, else None."""
    argv = _argv(args)
    if any(a in HELP_FLAGS for a in argv[1:]):
        sys.stdout.write(usage())
        return 0
    return None


def _value(v: Any) -> str:
    """A parameter value as rcl parses it (YAML): JSON is a subset that keeps strings strings."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(float(v)) if isinstance(v, float) else str(v)
    if isinstance(v, (list, tuple)):
        return json.dumps([str(x) for x in v])
    return json.dumps(str(v))


def parameter_args(values: dict[str, Any]) -> list[str]:
    """``["--ros-args", "-p", "name:=value", ...]`` for the given values (none -> [])."""
    out: list[str] = []
    for name, v in values.items():
        out += ["-p", f"{name}:={_value(v)}"]
    return ["--ros-args", *out] if out else []


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # noqa: D401 - argparse API: one line, exit 1
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(1)


def run_with_flags(
    prog: str,
    description: str,
    add_flags: Callable[[argparse.ArgumentParser], None],
    to_params: Callable[[argparse.Namespace], dict[str, Any]],
    usage_tail: Callable[[], str],
    start: Callable[[list[str]], int],
    args: list[str] | None = None,
) -> int:
    """Parse a script's own flags, then ``start(rclpy_args)`` with them as parameter overrides.

    ``--help`` anywhere prints the flags and ``usage_tail()`` (the parameters) and returns 0;
    a bad flag or bad ROS arguments is one line on stderr and 1.
    """
    argv = _argv(args)
    parser = _Parser(prog=prog, description=description, add_help=False,
                     epilog="Every flag is also a ROS parameter; see below.")
    add_flags(parser)
    if any(a in HELP_FLAGS for a in argv[1:]):
        sys.stdout.write(parser.format_help() + "\n" + usage_tail())
        return 0
    from rclpy._rclpy_pybind11 import RCLError
    from rclpy.utilities import remove_ros_args

    try:
        own = remove_ros_args(argv)[1:]
    except RCLError as exc:
        sys.stderr.write(f"{prog}: error: bad ROS arguments: {str(exc).splitlines()[0]}\n")
        return 1
    try:
        ns = parser.parse_args(own)
    except SystemExit as exc:
        return int(exc.code or 0)
    return start(argv + parameter_args(to_params(ns)))
