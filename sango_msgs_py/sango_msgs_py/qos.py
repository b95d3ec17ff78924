"""QoS of every SANGO topic, as plain data; :func:`to_profile` builds the rclpy profile.

- sensor data (``scan``): best effort, volatile, keep last 5 (``qos_profile_sensor_data``);
- latched (``map``, ``goal_pose``): reliable, transient local, keep last 1, so a node that
  starts late still receives the current map and goal;
- everything else: reliable, volatile, keep last 10.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from . import names


@dataclass(frozen=True)
class QosSpec:
    """What a topic's QoS profile is, without importing rclpy."""

    reliable: bool
    transient_local: bool
    depth: int


SENSOR = QosSpec(reliable=False, transient_local=False, depth=5)
LATCHED = QosSpec(reliable=True, transient_local=True, depth=1)
DEFAULT = QosSpec(reliable=True, transient_local=False, depth=10)

TOPIC_QOS: dict[str, QosSpec] = {
    names.SCAN: SENSOR,
    names.MAP: LATCHED,
    names.GOAL_POSE: LATCHED,
}


def qos_for(topic: str) -> QosSpec:
    """The QoS of a SANGO topic, by its name in :mod:`.names` or its full name (``/scan``);
    ``DEFAULT`` for any topic not listed."""
    return TOPIC_QOS.get(topic, TOPIC_QOS.get(topic.removeprefix("/"), DEFAULT))


def to_profile(spec: QosSpec) -> Any:
    """The ``rclpy.qos.QoSProfile`` of a spec (imports rclpy, so only nodes call it)."""
    from rclpy.qos import (
        DurabilityPolicy,
        HistoryPolicy,
        QoSProfile,
        ReliabilityPolicy,
        qos_profile_sensor_data,
    )

    if spec == SENSOR:
        return qos_profile_sensor_data
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=spec.depth,
        reliability=ReliabilityPolicy.RELIABLE if spec.reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=(
            DurabilityPolicy.TRANSIENT_LOCAL if spec.transient_local else DurabilityPolicy.VOLATILE
        ),
    )


def profile_for(topic: str) -> Any:
    """Shorthand for ``to_profile(qos_for(topic))``."""
    return to_profile(qos_for(topic))
