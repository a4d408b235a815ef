"""What the four twin nodes share: the scenario from ``config_file``, QoS, stamps, ``main()``.

* :func:`load_setup` builds the :class:`~track_twin.scenario.prediction.PredictionSetup` of a scenario
  YAML (``""`` = the paper's default case), so every node of one graph works on the same track,
  traffic, profile and law as ``track-twin predict`` does with that config.
* :func:`node_main` is the Jazzy ``main()`` pattern every node module calls: a bad parameter or
  config (:class:`~track_twin.core.errors.TrackTwinError`) is one ``[FATAL]`` line naming it and
  exit code 1; Ctrl-C / SIGTERM (rclpy's handlers) / external shutdown end the node cleanly with 0.
* :func:`wait_matched` holds a publication until enough subscriptions are matched (the launcher
  asks for it on volatile topics, so that the recorder and the next node miss nothing).
* Run id: a node started by the launcher gets the read-only parameter ``run_id``; every message
  it stamps carries it in ``header.frame_id`` (``<run_id>/track``, a prefixed frame as in
  multi-robot graphs; plain ``track`` without a run id), and :func:`same_run` makes it ignore
  what another run publishes on the same names.  The message definitions are unchanged.
* :func:`bind_to_launcher`: a node started by the launcher dies with it (``PR_SET_PDEATHSIG``).
"""

from __future__ import annotations

import array
import os
import signal
import sys
import time
from typing import Any, Callable, Mapping

import numpy as np

from ..core.errors import ConfigError, InputError, TrackTwinError
from ..ros_env import node_defaults
from .topics import qos_profile, spec

__all__ = ["LAUNCHER_PID_ENV", "bind_to_launcher", "float64_array", "frame_id", "load_setup", "level_on_grid",
           "node_main", "publisher_qos", "run_id_of", "run_id_of_frame", "same_run", "stamp_plus", "time_msg",
           "wait_matched"]

FRAME_ID = "track"
#: Environment variable through which the launcher gives its pid to the processes it starts.
LAUNCHER_PID_ENV = "TRACK_TWIN_LAUNCHER_PID"
_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


def bind_to_launcher(env: Mapping[str, str] | None = None) -> bool:
    """Die with the launcher that started this process (Linux ``PR_SET_PDEATHSIG`` = SIGTERM).

    Only when ``TRACK_TWIN_LAUNCHER_PID`` is set (the launcher sets it).  SIGTERM is what rclpy
    turns into a clean shutdown, so the recorder still closes its bag when the launcher is killed
    with ``kill -9``.  If the launcher died before this call (between fork and here), the parent
    is no longer that pid: exit at once.  Returns whether the binding is in place.
    """
    env = os.environ if env is None else env
    pid = env.get(LAUNCHER_PID_ENV, "")
    if not pid.isdigit() or not sys.platform.startswith("linux"):
        return False
    import ctypes

    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0) != 0:
        return False
    if os.getppid() != int(pid):  # the launcher is gone already: do not start orphaned
        os._exit(143)
    return True


def run_id_of(node: Any) -> str:
    """The node's ``run_id`` parameter (read-only string, ``""`` = not started by a launcher);
    declared on first use."""
    cached = getattr(node, "_track_twin_run_id", None)
    if cached is not None:
        return cached
    from rcl_interfaces.msg import ParameterDescriptor
    from rclpy.parameter import Parameter

    if node.has_parameter("run_id"):
        value = node.get_parameter("run_id").value
    else:
        desc = ParameterDescriptor(name="run_id", type=Parameter.Type.STRING.value, read_only=True,
                                   description="id of the launcher's run; messages of another run are ignored "
                                   "('' = accept every message)")
        value = node.declare_parameter("run_id", "", desc).value
    value = str(value or "")
    node._track_twin_run_id = value
    return value


def frame_id(run_id: str) -> str:
    """``header.frame_id`` of a twin message of run ``run_id``: ``<run_id>/track`` (``track``)."""
    return f"{run_id}/{FRAME_ID}" if run_id else FRAME_ID


def run_id_of_frame(frame: str) -> str:
    """The run id a ``header.frame_id`` carries (``""`` for plain ``track``)."""
    return frame.rpartition("/")[0]


def same_run(node: Any, msg: Any) -> bool:
    """Whether ``msg`` (a twin message, with a header) belongs to ``node``'s run; a node without a
    run id accepts everything.  An ignored message is logged (once per other run id)."""
    mine = run_id_of(node)
    if not mine:
        return True
    theirs = run_id_of_frame(str(msg.header.frame_id))
    if theirs == mine:
        return True
    seen = node.__dict__.setdefault("_track_twin_foreign_runs", set())
    if theirs not in seen:
        seen.add(theirs)
        node.get_logger().warning(f"ignoring messages of another run ({theirs or 'no run id'}; this run is {mine})")
    return False


def truth_of(config_file: str) -> dict | None:
    """The mapping of ``config_file`` when it is a synthetic run's ``truth.yaml`` (``track-twin
    field simulate``: keys ``config`` and ``ballast_stiffness``), else None."""
    if not config_file:
        return None
    import yaml

    try:
        data = yaml.safe_load(open(config_file, encoding="utf-8"))
    except (OSError, yaml.YAMLError):
        return None  # load_config says what is wrong with it
    return data if isinstance(data, dict) and {"config", "ballast_stiffness"} <= set(data) else None


def load_setup(config_file: str):
    """The prediction set-up of a scenario YAML (``""``: all defaults, the paper's case), or of a
    synthetic run's ``truth.yaml`` (its config, law and per-sleeper support stiffness, its initial
    irregularity: :func:`track_twin.scenario.replay.model_from_truth`), so a replay's graph can
    predict with the truth."""
    from ..scenario.config import load_config
    from ..scenario.prediction import build_prediction

    truth = truth_of(config_file)
    if truth is not None:
        from ..scenario.replay import model_from_truth

        return model_from_truth(truth).setup
    return build_prediction(load_config(config_file or None))


def graph_setting(name: str, parameter: Any, config_value: Any, key: str) -> Any:
    """The value of a setting the whole graph shares, read from the scenario config.

    A node parameter of the same name (``parameter``, None when not set) may only repeat the
    config's value ``config_value`` (of config key ``key``): it is kept for params files that
    spell the value out, but one graph runs one traffic and one calendar, so a parameter that
    differs from the config is refused rather than letting two nodes disagree.

    Raises
    ------
    ConfigError
        ``parameter`` is set and differs from ``config_value``.
    """
    if parameter is None or parameter == config_value:
        return config_value
    shown = "not set" if config_value is None else repr(config_value)
    raise ConfigError(f"parameter `{name}` = {parameter!r} contradicts the config's `{key}` ({shown}): every node "
                      f"of the graph reads it from the config; set it there and leave the parameter unset")


def publisher_qos(name: str, overrides: Mapping[str, Any] | None = None):
    """QoS of topic ``name``: ``overrides[name]`` when given, else the topic table's."""
    if overrides and name in overrides:
        return overrides[name]
    return qos_profile(spec(name))


def float64_array(values) -> array.array:
    """A float64[] message field from an array: ``array.array('d')`` is the generated setters'
    fast path (a list is checked element by element in Python, ~0.4 µs per value)."""
    return array.array("d", np.ascontiguousarray(values, dtype=np.float64).tobytes())


def header(node: Any, msg: Any, stamp: Any = None) -> Any:
    """Stamp ``msg.header``: with ``stamp`` (a ``builtin_interfaces/Time``) when given, else the
    node's clock (sim time under ``use_sim_time``).

    The twin's stamps say which state of the section a message belongs to: the accumulator
    stamps each geometry (with its ``/clock`` when it publishes one); a passage, a response and a
    quality carry the stamp of the geometry (or passage) they were computed from, as derived
    data does in ROS, so a bag lines them up whatever the processing time was.
    """
    msg.header.stamp = node.get_clock().now().to_msg() if stamp is None else stamp
    msg.header.frame_id = frame_id(run_id_of(node))
    return msg


def time_msg(ns: int) -> Any:
    """A ``builtin_interfaces/Time`` of ``ns`` nanoseconds (>= 0)."""
    from builtin_interfaces.msg import Time

    sec, nanosec = divmod(int(ns), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def stamp_plus(stamp: Any, seconds: float) -> Any:
    """``stamp`` (``builtin_interfaces/Time``) + ``seconds`` (>= 0), as a new Time."""
    return time_msg(stamp.sec * 1_000_000_000 + stamp.nanosec + int(round(seconds * 1e9)))


def level_on_grid(x_m, level_m, grid_x_m: np.ndarray) -> np.ndarray:
    """A geometry's level (m, up) on the scenario grid: as is when the grids agree, else
    linearly interpolated (a measured geometry); it must cover the grid."""
    x = np.asarray(x_m, dtype=float)
    z = np.asarray(level_m, dtype=float)
    if x.shape != z.shape or x.ndim != 1 or x.size < 2:
        raise InputError(f"geometry: x_m and level_m must be 1-D of one length >= 2, got {x.shape} and {z.shape}")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(z))):
        raise InputError("geometry: x_m and level_m must be finite")
    if x.shape == grid_x_m.shape and np.array_equal(x, grid_x_m):
        return z
    if x[0] > grid_x_m[0] + 1e-9 or x[-1] < grid_x_m[-1] - 1e-9 or np.any(np.diff(x) <= 0):
        raise InputError(
            f"geometry covers {x[0]:g} to {x[-1]:g} m (increasing x needed) but the section is "
            f"{grid_x_m[0]:g} to {grid_x_m[-1]:g} m"
        )
    return np.interp(grid_x_m, x, z)


def wait_matched(node: Any, publisher: Any, count: int, timeout_s: float) -> bool:
    """Wait (at most ``timeout_s``) until ``publisher`` has ``count`` matched subscriptions.

    Matching is done by the middleware's own threads, so this works inside a callback.
    Returns whether the count was reached; logs a warning when not.
    """
    if count <= 0:
        return True
    end = time.monotonic() + timeout_s
    while publisher.get_subscription_count() < count:
        if time.monotonic() > end:
            node.get_logger().warning(
                f"{publisher.topic_name}: only {publisher.get_subscription_count()} of {count} "
                f"subscriptions matched after {timeout_s:g} s; publishing anyway"
            )
            return False
        time.sleep(0.002)
    return True


def node_main(factory: Callable[[], Any], name: str, args: list[str] | None = None) -> int:
    """The Jazzy ``main()`` of a node: init, build, spin, shut down; returns the exit code."""
    import rclpy
    from rclpy._rclpy_pybind11 import RCLError
    from rclpy.executors import ExternalShutdownException

    bind_to_launcher()
    node_defaults()
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = factory()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except TrackTwinError as exc:
        rclpy.logging.get_logger(name).fatal(str(exc))
        code = 1
    except RCLError:
        # a SIGINT/SIGTERM that lands between two spin iterations shuts the context down
        # before the next wait set is built ("context not valid"): a normal stop, not a crash
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code
