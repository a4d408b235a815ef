"""track_twin: a ROS 2 digital twin of a ballasted high-speed railway track section.

The physics lives in :mod:`track_twin.core` (numpy/scipy only); the CLI, the ROS 2 nodes and
the bag I/O are thin layers on top of it.  The layers and what each may import are in
docs/architecture.md; this root module may import only the standard library.
"""

__version__ = "0.1.0"
