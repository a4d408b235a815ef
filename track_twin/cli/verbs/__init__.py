"""CLI verbs, one module each (``ros2bag/verb`` style); discovered by :mod:`track_twin.cli`.

May import what :mod:`track_twin.cli` may (every layer), ROS and matplotlib lazily in ``run``.
"""
