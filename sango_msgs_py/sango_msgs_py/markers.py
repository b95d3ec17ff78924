"""``groups/markers``: groups for RViz, cyan for the current step, dark green for the previous.

Every array starts with a DELETEALL, so groups that ended vanish at once; every marker also
has a lifetime, so the last picture disappears when the grouping node stops.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from sango_grouping.groups import Group

from . import names
from .stamps import NS_PER_S, to_stamp

CURRENT_RGBA = (0.0, 1.0, 1.0, 0.9)
PREVIOUS_RGBA = (0.0, 0.39, 0.0, 0.8)
CURRENT_NS = "groups/current"
PREVIOUS_NS = "groups/previous"
SPACE_MARGIN_M = 0.5
"""The disc drawn around a group's centroid has radius ``radius_m + SPACE_MARGIN_M``, as in
the renderer."""


def _duration(seconds: float) -> Duration:
    ns = max(0, round(seconds * NS_PER_S))
    return Duration(sec=ns // NS_PER_S, nanosec=ns % NS_PER_S)


def _group_markers(
    g: Group, ns: str, rgba: tuple[float, ...], header: Header, lifetime: Duration
) -> list[Marker]:
    color = ColorRGBA(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])
    out = []
    hull = np.asarray(g.hull, dtype=float).reshape(-1, 2)
    if len(hull) >= 2:
        ring = np.vstack([hull, hull[:1]]) if len(hull) >= 3 else hull
        line = Marker(
            header=header,
            ns=ns,
            id=2 * g.id,
            type=Marker.LINE_STRIP,
            action=Marker.ADD,
            color=color,
            lifetime=lifetime,
        )
        line.pose.orientation.w = 1.0
        line.scale.x = 0.06
        line.points = [Point(x=float(x), y=float(y), z=0.05) for x, y in ring]
        out.append(line)
    disc = Marker(
        header=header,
        ns=ns,
        id=2 * g.id + 1,
        type=Marker.CYLINDER,
        action=Marker.ADD,
        lifetime=lifetime,
        color=ColorRGBA(r=rgba[0], g=rgba[1], b=rgba[2], a=0.25),
    )
    disc.pose.position.x, disc.pose.position.y = float(g.centroid[0]), float(g.centroid[1])
    disc.pose.orientation.w = 1.0
    d = 2 * (g.radius_m + SPACE_MARGIN_M)
    disc.scale.x = disc.scale.y = d
    disc.scale.z = 0.02
    out.append(disc)
    return out


def group_markers(
    current: Sequence[Group], previous: Sequence[Group], stamp_ns: int, lifetime_s: float
) -> MarkerArray:
    """DELETEALL, then the visible current groups (cyan) and previous groups (dark green)."""
    header = Header(stamp=to_stamp(stamp_ns), frame_id=names.MAP_FRAME)
    life = _duration(lifetime_s)
    clear = Marker(header=header, action=Marker.DELETEALL)
    markers = [clear]
    for gs, ns, rgba in (
        (previous, PREVIOUS_NS, PREVIOUS_RGBA),
        (current, CURRENT_NS, CURRENT_RGBA),
    ):
        for g in gs:
            if g.visible:
                markers += _group_markers(g, ns, rgba, header, life)
    return MarkerArray(markers=markers)
