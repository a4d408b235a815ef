"""Physics core of track_twin: numpy, scipy and the standard library only.

Nothing under this package imports rclpy, ROS messages or mcap (a test enforces it), so the
offline CLI and the ROS graph compute the same numbers through the same code.

May import: numpy, scipy and the standard library, and nothing of track_twin outside the core
(``tests/test_layers.py`` holds this).

Sign convention used throughout the core: vertical displacements, velocities, accelerations and
forces are **positive downward** (the railway convention: a wheel load and the deflection it
causes are positive).  Track *levels* (irregularity profiles, rail-top geometry) are the one
exception and are positive **up**, as measured by recording cars; conversions are explicit.
"""
