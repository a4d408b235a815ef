"""The environment of every process that starts a ROS 2 node: installed prefix, isolation.

ROS 2 Jazzy from PyPI wheels lives in the virtual environment's prefix (``sys.prefix``), but
nothing sets ``AMENT_PREFIX_PATH``, which ``ament_index_python`` and the message-definition
look-ups of the bag writer need.  And every node started here must stay on this machine:
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` unless the user chose otherwise, and a graph of
processes started together (a test, the launcher) gets its own ``ROS_DOMAIN_ID`` so that it
neither sees nor disturbs another graph on the same host.

Discovery: Fast DDS (the default RMW) announces a new participant 5 times 100 ms apart, then
every 3 s; when the graph's processes start together on a busy machine, a participant that
missed another's first announcements finds it 3 s later.  Unless the user points Fast DDS at
their own XML profiles, ``FASTRTPS_DEFAULT_PROFILES_FILE`` names the shipped
``track_twin/data/fastdds_discovery.xml`` (announcements for the first 2 s, then every second;
nothing else changes, the discovery range is applied by the RMW on top of it).

No ROS import here: this module is used before ``rclpy`` is loaded.
"""

from __future__ import annotations

import os
import sys
from typing import Mapping, MutableMapping

__all__ = [
    "DISCOVERY_PROFILE",
    "GRAPH_KEYS",
    "DOMAIN_ID_MAX",
    "DOMAIN_ID_LIMIT",
    "DOMAIN_ID_MIN",
    "ament_prefixes",
    "domain_candidates",
    "node_defaults",
    "normalize_namespace",
    "parse_domain_id",
    "pick_domain_id",
    "ros_env",
]

#: Fast DDS participant profile with quicker discovery announcements (see the module docstring).
DISCOVERY_PROFILE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data", "fastdds_discovery.xml")
#: What :func:`ros_env` sets for a graph: copy these into ``os.environ`` to put an in-process
#: node into the same graph as the processes started with that environment.
GRAPH_KEYS = ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "AMENT_PREFIX_PATH", "FASTRTPS_DEFAULT_PROFILES_FILE",
              "ROS_LOG_DIR")
#: Variables through which a user chooses their own Fast DDS XML profiles.
_PROFILE_VARS = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")

#: Domain ids handed out by :func:`pick_domain_id` (all safe with the default DDS port mapping).
DOMAIN_ID_MIN = 1
DOMAIN_ID_MAX = 101


def pick_domain_id(seed: int | None = None) -> int:
    """A domain id in ``[DOMAIN_ID_MIN, DOMAIN_ID_MAX]`` derived from ``seed`` (default: the pid)."""
    seed = os.getpid() if seed is None else int(seed)
    return DOMAIN_ID_MIN + seed % (DOMAIN_ID_MAX - DOMAIN_ID_MIN + 1)


#: Largest ROS_DOMAIN_ID whose DDS ports fit the default port mapping (ROS 2 documents 0..232
#: on Linux; above 101 they may collide with the ephemeral port range, hence the smaller pool
#: for the automatic choice).
DOMAIN_ID_LIMIT = 232


def domain_candidates(seed: int | None = None, count: int = 8) -> list[int]:
    """``count`` distinct domain ids of ``[DOMAIN_ID_MIN, DOMAIN_ID_MAX]`` to try in turn.

    The first is :func:`pick_domain_id` of ``seed`` (default: the pid); the next ones follow with
    a stride also derived from ``seed``, so two launchers that start on the same id rarely walk
    the same way (the pool has 101 ids, a prime: any stride 1..100 visits all of them).
    """
    seed = os.getpid() if seed is None else int(seed)
    size = DOMAIN_ID_MAX - DOMAIN_ID_MIN + 1
    start = pick_domain_id(seed) - DOMAIN_ID_MIN
    stride = 1 + (seed // size) % (size - 1)
    return [DOMAIN_ID_MIN + (start + k * stride) % size for k in range(min(count, size))]


def parse_domain_id(text: str | int, what: str = "ROS_DOMAIN_ID") -> int:
    """A domain id from user input (``--domain-id``, ``ROS_DOMAIN_ID``): an integer in
    ``0..DOMAIN_ID_LIMIT``; raises ``ValueError`` with a one-line reason otherwise."""
    try:
        value = int(str(text).strip())
    except ValueError:
        raise ValueError(f"{what} must be an integer 0..{DOMAIN_ID_LIMIT}, got {str(text)[:40]!r}") from None
    if not 0 <= value <= DOMAIN_ID_LIMIT:
        raise ValueError(f"{what} must be an integer 0..{DOMAIN_ID_LIMIT}, got {value}")
    return value


def normalize_namespace(text: str) -> str:
    """A ROS namespace as the launcher uses it: ``""``/``"/"`` -> ``"/"``, else absolute
    (``section_a`` -> ``/section_a``), each token ``[A-Za-z_][A-Za-z0-9_]*``; raises
    ``ValueError`` with a one-line reason otherwise."""
    s = (text or "").strip()
    if s in ("", "/"):
        return "/"
    tokens = s.strip("/").split("/")
    for t in tokens:
        if not t or not (t[0].isascii() and (t[0].isalpha() or t[0] == "_")) or not all(
                c.isascii() and (c.isalnum() or c == "_") for c in t):
            raise ValueError(f"namespace must be /name[/name...] with names of letters, digits and _ "
                             f"(not starting with a digit), got {text[:60]!r}")
    return "/" + "/".join(tokens)


def ament_prefixes(env: Mapping[str, str] | None = None) -> list[str]:
    """Install prefixes to search for ``share/<pkg>/...``: ``AMENT_PREFIX_PATH`` + ``sys.prefix``."""
    env = os.environ if env is None else env
    parts = [p for p in env.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    if sys.prefix not in parts:
        parts.append(sys.prefix)
    return parts


def _with_prefix(env: MutableMapping[str, str]) -> None:
    parts = [p for p in env.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    if sys.prefix not in parts:
        parts.insert(0, sys.prefix)
    env["AMENT_PREFIX_PATH"] = os.pathsep.join(parts)


def node_defaults(env: MutableMapping[str, str] | None = None) -> MutableMapping[str, str]:
    """Set, in place, what one node process needs (default: ``os.environ``).

    ``AMENT_PREFIX_PATH`` gains ``sys.prefix``; ``ROS_AUTOMATIC_DISCOVERY_RANGE`` becomes
    ``LOCALHOST`` when unset or empty; ``FASTRTPS_DEFAULT_PROFILES_FILE`` names
    :data:`DISCOVERY_PROFILE` unless the user set it (or ``FASTDDS_DEFAULT_PROFILES_FILE``).
    ``ROS_DOMAIN_ID`` is left alone: nodes started by hand must share the user's domain.  Call
    before ``rclpy.init()``.
    """
    env = os.environ if env is None else env
    _with_prefix(env)
    if not env.get("ROS_AUTOMATIC_DISCOVERY_RANGE"):
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    if not any(env.get(k) for k in _PROFILE_VARS) and os.path.isfile(DISCOVERY_PROFILE):
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = DISCOVERY_PROFILE
    return env


def ros_env(
    base: Mapping[str, str] | None = None, *, domain_id: int | None = None
) -> dict[str, str]:
    """The environment for a graph of processes started together (tests, the launcher).

    A copy of ``base`` (default: ``os.environ``) with :func:`node_defaults` applied and
    ``ROS_DOMAIN_ID`` set to ``domain_id`` (default: :func:`pick_domain_id` of this process)
    unless ``base`` already sets it.  Pass the result as ``env=`` to ``subprocess``.
    """
    env = dict(os.environ if base is None else base)
    node_defaults(env)
    if not env.get("ROS_DOMAIN_ID"):
        env["ROS_DOMAIN_ID"] = str(pick_domain_id() if domain_id is None else int(domain_id))
    return env
