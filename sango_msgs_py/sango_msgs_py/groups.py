"""``groups``: sango_grouping.Group records as a sensor_msgs/PointCloud2, frame ``map``.

Each group is a block of rows, groups in list order: first one ``kind = 0`` row per member
(ascending member id), then one ``kind = 1`` row per hull vertex (in hull order).

| field | type | member row (kind 0) | hull row (kind 1) |
|---|---|---|---|
| x, y, z | float64 | member position (NaN if unknown), z = 0 | vertex, z = 0 |
| centroid_x, centroid_y | float64 | group centroid | same |
| radius | float64 | group radius (m) | same |
| last_seen | float64 | sim time (s) the group was last clustered | same |
| group_id | int32 | stable group id | same |
| index | int32 | person id | vertex index |
| kind | uint8 | 0 | 1 |
| is_core | uint8 | 1 for a DBSCAN core member, 0 for a border member | 0 |
| visible | uint8 | 1 when clustered in this step, 0 when only remembered | same |

Decoding gives the Group records back exactly (float64 throughout) and the member
positions, which the policy needs for the nearest-member distance.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header

from sango_grouping.groups import Group

from . import names
from .cloud import cloud_dtype, from_cloud, to_cloud
from .errors import MessageError
from .limits import MAX_CLOUD_PEOPLE, MAX_COORD_M, MAX_PERSON_ID, MAX_RADIUS_M, check_xy
from .stamps import check_frame, from_stamp, to_stamp

MEMBER, HULL = 0, 1
GROUP_FIELDS = [
    ("x", "f8"),
    ("y", "f8"),
    ("z", "f8"),
    ("centroid_x", "f8"),
    ("centroid_y", "f8"),
    ("radius", "f8"),
    ("last_seen", "f8"),
    ("group_id", "i4"),
    ("index", "i4"),
    ("kind", "u1"),
    ("is_core", "u1"),
    ("visible", "u1"),
]
GROUP_DTYPE = cloud_dtype(GROUP_FIELDS)


@dataclass(frozen=True, eq=False)
class GroupsData:
    groups: list[Group]
    member_xy: list[NDArray[np.float64]]
    """Per group, (len(members), 2) member positions in member order (NaN if unknown)."""
    stamp_ns: int


def groups_to_msg(
    groups: Sequence[Group],
    stamp_ns: int,
    member_xy: Callable[[Group], NDArray[np.float64] | None] | None = None,
) -> PointCloud2:
    """Encode groups; ``member_xy(group)`` gives (len(members), 2) positions or None."""
    total = sum(len(g.members) + len(g.hull) for g in groups)
    rows = np.zeros(total, dtype=GROUP_DTYPE)
    k = 0
    for g in groups:
        nm, nh = len(g.members), len(g.hull)
        block = rows[k : k + nm + nh]
        block["centroid_x"], block["centroid_y"] = g.centroid
        block["radius"] = g.radius_m
        block["last_seen"] = g.last_seen_s
        block["group_id"] = g.id
        block["visible"] = bool(g.visible)
        mem = block[:nm]
        mem["kind"] = MEMBER
        mem["index"] = g.members
        core = set(g.core)
        mem["is_core"] = [m in core for m in g.members]
        pos = member_xy(g) if member_xy is not None else None
        if pos is None:
            mem["x"] = mem["y"] = np.nan
        else:
            pos = np.asarray(pos, dtype=np.float64).reshape(nm, 2)
            mem["x"], mem["y"] = pos[:, 0], pos[:, 1]
        hull = block[nm:]
        hull["kind"] = HULL
        hull["index"] = np.arange(nh)
        if nh:
            hull["x"], hull["y"] = g.hull[:, 0], g.hull[:, 1]
        k += nm + nh
    return to_cloud(rows, Header(stamp=to_stamp(stamp_ns), frame_id=names.MAP_FRAME))


def groups_from_msg(msg: PointCloud2) -> GroupsData:
    """Decode and check: frame ``map``, the fields above, contiguous blocks, finite geometry
    (member positions may be NaN, unknown, only for groups out of view)."""
    check_frame("groups", msg.header.frame_id, names.MAP_FRAME)
    rows = from_cloud(msg, dict(GROUP_FIELDS), "groups")
    stamp = from_stamp(msg.header.stamp)
    if len(rows) == 0:
        return GroupsData([], [], stamp)
    if len(rows) > 2 * MAX_CLOUD_PEOPLE:  # every person a member, with a hull vertex each
        raise MessageError(f"groups: {len(rows)} rows, more than {2 * MAX_CLOUD_PEOPLE:,}")
    gid = rows["group_id"]
    starts = np.flatnonzero(np.diff(gid, prepend=gid[0] - 1))
    if len(np.unique(gid[starts])) != len(starts):
        raise MessageError("groups: the rows of a group must be contiguous")
    groups, member_xy = [], []
    for block in np.split(rows, starts[1:]):
        kinds = block["kind"]
        if not set(kinds.tolist()) <= {MEMBER, HULL}:
            raise MessageError("groups: kind must be 0 (member) or 1 (hull vertex)")
        nm = int((kinds == MEMBER).sum())
        if nm == 0 or (kinds[:nm] != MEMBER).any():
            raise MessageError(
                f"groups: group {int(block['group_id'][0])} needs member rows before its hull rows"
            )
        first = block[0]
        for f in ("centroid_x", "centroid_y", "radius", "last_seen", "visible"):
            if not np.array_equal(block[f], np.full(len(block), first[f]), equal_nan=True):
                raise MessageError(f"groups: {f} differs within group {int(first['group_id'])}")
        centroid = (float(first["centroid_x"]), float(first["centroid_y"]))
        check_xy("groups: a centroid", *centroid)
        if not 0 <= float(first["radius"]) <= MAX_RADIUS_M:  # False for NaN too
            raise MessageError(f"groups: a radius is not in [0, {MAX_RADIUS_M:g}] m")
        mem, hull = block[:nm], block[nm:]
        if not np.array_equal(hull["index"], np.arange(len(hull))):
            raise MessageError("groups: hull vertices must be numbered 0..k-1 in order")
        hull_xy = np.stack([hull["x"], hull["y"]], axis=1) if len(hull) else np.empty((0, 2))
        if not (np.abs(hull_xy) <= MAX_COORD_M).all():  # False for NaN too
            raise MessageError(
                f"groups: a hull vertex is not finite or over {MAX_COORD_M:g} m from the origin"
            )
        members = tuple(int(m) for m in mem["index"])
        if list(members) != sorted(set(members)) or members[0] < 0:
            raise MessageError("groups: member ids must be >= 0, unique and ascending")
        if members[-1] > MAX_PERSON_ID:
            raise MessageError(f"groups: member ids must be in 0..{MAX_PERSON_ID}")
        xy = np.stack([mem["x"], mem["y"]], axis=1)
        known = bool((np.abs(xy) <= MAX_COORD_M).all())
        if not (known or np.isnan(xy).all()) or (bool(first["visible"]) and not known):
            raise MessageError(
                f"groups: member positions of group {int(first['group_id'])} must be finite "
                "(or all NaN, unknown, for a group out of view)"
            )
        core = mem["is_core"].astype(bool)
        groups.append(
            Group(
                id=int(first["group_id"]),
                members=members,
                core=tuple(m for m, c in zip(members, core) if c),
                boundary=tuple(m for m, c in zip(members, core) if not c),
                centroid=centroid,
                radius_m=float(first["radius"]),
                hull=hull_xy,
                last_seen_s=float(first["last_seen"]),
                visible=bool(first["visible"]),
            )
        )
        member_xy.append(xy)
    return GroupsData(groups, member_xy, stamp)
