"""rosbag2-compatible MCAP bags: writer, reader, recovery of a killed writer's file.

A bag is a directory with ``metadata.yaml`` and ``<name>_0.mcap`` as rosbag2's MCAP storage
plugin in ROS 2 Jazzy writes them, so that it opens in Foxglove, with ``ros2 bag info/play``
and with readers nobody here wrote (``rosbags``, ``mcap-ros2-support``).

>>> from track_twin.bag import BagWriter, BagReader             # doctest: +SKIP
>>> with BagWriter("bags/run1") as w:                            # doctest: +SKIP
...     w.write_message("/chatter", std_msgs.msg.String(data="hi"))
>>> BagReader("bags/run1").topics["/chatter"].message_count      # doctest: +SKIP
1

May import: the standard library, mcap, PyYAML, :mod:`track_twin.core` (errors), the pure
:mod:`track_twin.field` types (a measured run written to and read from a bag, :mod:`.measured`),
:mod:`track_twin.ros_env` (where the message definitions are installed) and, lazily, rclpy's
message serialisation and the message packages; never an rclpy node or executor, so that bags
are written and read without a running ROS graph.
"""

from .cdr import cdr_size, serialize
from .errors import BagError, DamagedBagError, TruncatedBagError, UnknownTypeError
from .reader import BagMessage, BagReader, TopicInfo, deserialize
from .schema import message_definition, type_hash
from .types import message_class, type_name_of
from .writer import BagWriter



def __getattr__(name: str):
    # recover is imported on first use, so that `python -m track_twin.bag.recover` runs the
    # module once (runpy warns when the package has imported it already)
    if name in ("RecoveryReport", "recover_bag"):
        from . import recover

        return getattr(recover, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "BagError",
    "BagMessage",
    "BagReader",
    "BagWriter",
    "DamagedBagError",
    "cdr_size",
    "serialize",
    "RecoveryReport",
    "TopicInfo",
    "TruncatedBagError",
    "UnknownTypeError",
    "deserialize",
    "message_class",
    "message_definition",
    "recover_bag",
    "type_hash",
    "type_name_of",
]
