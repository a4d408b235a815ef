"""The twin's topics: one table of name, message type and QoS, used by every node and the recorder.

Names are relative (resolved in the node's namespace), ``diagnostics`` included (``/diagnostics``
in the default graph; per section in a namespace, see :mod:`track_twin.nodes.diagnostics`), except
``/clock``, which ``use_sim_time`` reads under that absolute name (the launcher remaps it per
namespace).  State that a late joiner needs (the geometry, the settlement, the quality) is
latched: reliable + transient-local, depth 1.  The live vehicle state is best-effort.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["TOPICS", "TopicSpec", "qos_profile", "spec"]


@dataclass(frozen=True)
class TopicSpec:
    """One topic: name, ``pkg/msg/Type``, QoS and what it carries."""

    name: str
    type: str
    reliability: str  # "reliable" | "best_effort"
    durability: str  # "volatile" | "transient_local"
    depth: int
    doc: str

    @property
    def latched(self) -> bool:
        return self.durability == "transient_local"


TOPICS: tuple[TopicSpec, ...] = (
    TopicSpec("track/geometry", "track_twin_msgs/msg/TrackGeometry", "reliable", "transient_local", 1,
              "current vertical geometry (level UP, settlement DOWN); published by settlement_accumulator"),
    TopicSpec("train/passage", "track_twin_msgs/msg/TrainPassage", "reliable", "volatile", 10,
              "contact-force histories per axle of one passage; published by train_passage"),
    TopicSpec("track/response", "track_twin_msgs/msg/TrackResponse", "reliable", "volatile", 10,
              "per-sleeper maxima (deflection d, ballast, rail, rail-seat load); by track_response"),
    TopicSpec("track/settlement", "track_twin_msgs/msg/SettlementState", "reliable", "transient_local", 1,
              "settlement after each increment of cycles, stop flag; by settlement_accumulator"),
    TopicSpec("track/quality", "track_twin_msgs/msg/TrackQuality", "reliable", "transient_local", 1,
              "EN 13848 quality, limits and predicted cycles to them; by irregularity_monitor"),
    TopicSpec("field/quality", "track_twin_msgs/msg/TrackQuality", "reliable", "transient_local", 16,
              "EN 13848 quality of each measured survey (field/survey) on 200 m segments of the line's "
              "chainage; by irregularity_monitor (source \"measured\"; latched, every survey of a run)"),
    TopicSpec("track/settlement_band", "track_twin_msgs/msg/SettlementBand", "reliable", "transient_local", 1,
              "with a posterior (posterior_file): the 5/50/95 % settlement and SD per segment over an ensemble "
              "of posterior draws, per increment; by settlement_accumulator"),
    TopicSpec("track/quality_band", "track_twin_msgs/msg/QualityBand", "reliable", "transient_local", 1,
              "cycles and dates to AL and IL at 5/50/95 % over the ensemble (track/settlement_band); "
              "by irregularity_monitor"),
    TopicSpec("vehicle/state", "track_twin_msgs/msg/VehicleState", "best_effort", "volatile", 10,
              "decimated live vehicle state for plots; by train_passage"),
    TopicSpec("diagnostics", "diagnostic_msgs/msg/DiagnosticArray", "reliable", "volatile", 10,
              "OK/WARN/ERROR/STALE per node task, and a heartbeat per node every diagnostics_period_s; by every node"),
    TopicSpec("/clock", "rosgraph_msgs/msg/Clock", "reliable", "volatile", 10,
              "service time of the section (N / traffic rate since N = 0) for use_sim_time; by "
              "settlement_accumulator with publish_clock (reliable, so the recorder keeps every tick; "
              "rclpy's best-effort clock subscriptions match it)"),
)  # fmt: skip

_BY_NAME = {t.name: t for t in TOPICS}


def spec(name: str) -> TopicSpec:
    """The :class:`TopicSpec` of ``name`` (with or without the leading ``/``)."""
    if name in _BY_NAME:
        return _BY_NAME[name]
    key = name.lstrip("/")
    for t in TOPICS:
        if t.name.lstrip("/") == key:
            return t
    raise KeyError(name)


def qos_profile(topic: TopicSpec):
    """The ``rclpy.qos.QoSProfile`` publishers and subscribers of ``topic`` use."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=topic.depth,
        reliability=ReliabilityPolicy.RELIABLE if topic.reliability == "reliable" else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if topic.latched else DurabilityPolicy.VOLATILE,
    )
