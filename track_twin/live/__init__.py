"""Watching a running twin live: the Foxglove bridge, the web dashboard and the terminal view.

A pip-only ROS 2 install has neither foxglove_bridge nor ``ros2 topic``, so the twin brings its
own ways to be watched while it runs (or while a bag is replayed):

* :mod:`.bridge` -- the ``live_bridge`` node: every twin topic served over the Foxglove
  WebSocket protocol (``foxglove-sdk``, the optional ``[live]`` extra) with the ``ros2msg``
  schemas and ``cdr`` payloads the bags embed; latched state re-sent to a client that
  subscribes late; the web dashboard served over HTTP from the same process.
* :mod:`.dashboard` -- the small JSON state the dashboard page draws (section profile and
  settlement, segment classes, the D1 max history and forecast) and its HTTP server.
* :mod:`.watch` -- the model and the renderers (curses, plain lines) of ``track-twin watch``.
* :mod:`.launch` -- the bridge as one more child of the launcher (``track-twin run --live``).

May import :mod:`track_twin.nodes`, :mod:`track_twin.bag`, ``rclpy`` and ``foxglove``.
"""

FOXGLOVE_MISSING = ("the live bridge needs the foxglove-sdk package: pip install 'track_twin[live]' "
                    "(or pip install foxglove-sdk)")


def require_foxglove():
    """Import and return the ``foxglove`` module, or raise a one-line ``ConfigError``."""
    from ..core.errors import ConfigError

    try:
        import foxglove
    except ImportError:
        raise ConfigError(FOXGLOVE_MISSING) from None
    return foxglove
