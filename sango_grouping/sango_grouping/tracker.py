"""`GroupTracker`: groups people near the agent each step and remembers groups over time."""

import math
import warnings

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sango_grouping.config import GroupingConfig, GroupingError
from sango_grouping.dbscan import NEAR_OK, dbscan_checked, dbscan_sklearn, near_dbscan
from sango_grouping.groups import Group, groups_from_labels, stored_group, with_changes
from sango_grouping.kernels import tracker_clusters

_NO_ROWS = np.empty((0, 2))
"""The (0, 2) stand-in for velocities the compiled step does not read and for no centroids."""

_CompiledArgs = tuple[float, int, float, float, int]
"""A config's `near_dbscan` arguments: vicinity, velocity mode, weight, eps, min_samples."""


class GroupTracker:
    """Clusters the people within `vicinity_m` of the agent and keeps group ids stable.

    Each `update` clusters the finite positions near the agent with DBSCAN, then gives every
    cluster the id of the remembered group it shares most members with, else of the nearest
    remembered centroid within `match_distance_m`, else a new id; each remembered id is
    taken at most once. Groups not clustered in a step stay in memory (returned with
    `visible=False` and their last known members and geometry) until they have not been seen
    for more than `forget_after_s`. Time running backwards (a simulator reset) clears memory.
    """

    dropped_nonfinite: int
    """People skipped since construction or the last `reset` because their row had NaN/inf."""

    def __init__(self, config: GroupingConfig | None = None) -> None:
        self.config = config if config is not None else GroupingConfig()
        # The positions reaching the clustering are finite float64 rows and the config was
        # validated, so the fast path skips dbscan's input checks.
        self._cluster = dbscan_checked if self.config.backend == "fast" else dbscan_sklearn
        self._compiled_for: GroupingConfig | None = None
        self._compiled: _CompiledArgs | None = None
        self.reset()

    def reset(self) -> None:
        """Forget all groups, restart ids at 0 and zero `dropped_nonfinite`."""
        self._memory: dict[int, Group] = {}
        self._current: list[Group] = []
        self._previous: list[Group] = []
        self._next_id = 0
        self._last_t_s: float | None = None
        self.dropped_nonfinite = 0

    @property
    def current(self) -> list[Group]:
        """Groups returned by the last `update`."""
        return list(self._current)

    @property
    def previous(self) -> list[Group]:
        """Groups returned by the `update` before the last one."""
        return list(self._previous)

    def update(
        self,
        positions: ArrayLike,
        velocities: ArrayLike | None,
        agent_xy: ArrayLike,
        t_s: float,
    ) -> list[Group]:
        """Cluster this step's people and return the visible groups, then the remembered ones.

        `positions` (n, 2) in metres; row i is person i, and members are these row indices.
        `velocities` (n, 2) in m/s, or None; read only when `use_velocity` is set, and None
        then means everyone stands still. `agent_xy` (2,); `t_s` sim time in seconds. Rows with
        a NaN or inf (in the position, or in the velocity when it is used) are skipped,
        counted in `dropped_nonfinite` and reported in one warning per call.
        """
        cfg = self.config
        pos = _as_rows("positions", positions)
        vel = None
        if cfg.use_velocity and velocities is not None:
            vel = _as_rows("velocities", velocities)
            if vel.shape != pos.shape:
                raise GroupingError(
                    f"velocities must have the shape of positions {pos.shape}, got {vel.shape}"
                )
        agent = np.asarray(agent_xy, dtype=np.float64)
        if agent.shape != (2,):
            raise GroupingError(f"agent_xy must be a finite (2,) point, got {agent_xy!r}")
        ax, ay = agent.tolist()
        if not (math.isfinite(ax) and math.isfinite(ay)):
            raise GroupingError(f"agent_xy must be a finite (2,) point, got {agent_xy!r}")
        try:
            t = float(t_s)
        except (TypeError, ValueError) as exc:
            raise GroupingError(f"t_s must be a number, got {t_s!r}") from exc
        if not math.isfinite(t):
            raise GroupingError(f"t_s must be finite, got {t_s!r}")
        if self._last_t_s is not None and t < self._last_t_s:
            warnings.warn(
                f"GroupTracker: time went back from {self._last_t_s} s to {t} s; "
                "forgetting remembered groups",
                RuntimeWarning,
                stacklevel=2,
            )
            self._memory = {}
        self._last_t_s = t

        if cfg is not self._compiled_for:
            self._compiled_for = cfg
            self._compiled = _compiled_args(cfg)
        if self._compiled is not None and self._cluster is dbscan_checked:
            # Compiled calls select, cluster and measure; numpy's route below stays for what
            # they leave to it (many people near, extreme coordinates), with the same results.
            if not pos.flags.carray:
                pos = pos.copy()
            vicinity, velocity, weight, eps, min_samples = self._compiled
            if velocity and vel is None:
                velocity = 2
            elif vel is not None and not vel.flags.carray:
                vel = vel.copy()
            near = near_dbscan(
                pos,
                _NO_ROWS if vel is None else vel,
                ax,
                ay,
                vicinity,
                velocity,
                weight,
                eps,
                min_samples,
            )
            status, dropped, _, n_clusters = near[:4].tolist()
            if status == NEAR_OK:
                if dropped:
                    self._count_dropped(dropped, stacklevel=3)
                memory = self._live_memory(t)
                known = list(memory.values())
                visible = self._compiled_clusters(pos, near, known, t) if n_clusters else []
                return self._store(visible, memory)

        rows = self._rows_to_cluster(pos, vel, agent)
        features = pos[rows]
        if cfg.use_velocity:
            moving = vel[rows] if vel is not None else np.zeros_like(features)
            features = np.hstack((features, cfg.velocity_weight_s * moving))
        labels, core = self._cluster(features, cfg.eps_m, cfg.min_samples)
        clusters = groups_from_labels(pos[rows], labels, core, rows, t)

        memory = self._live_memory(t)
        return self._store(self._assign_ids(clusters, list(memory.values())), memory)

    def _live_memory(self, t: float) -> dict[int, Group]:
        limit = self.config.forget_after_s
        return {gid: g for gid, g in self._memory.items() if t - g.last_seen_s <= limit}

    def _store(self, visible: list[Group], memory: dict[int, Group]) -> list[Group]:
        """Remember this step's `visible` groups and the still remembered rest of `memory`;
        return them all."""
        seen_ids = {g.id for g in visible}
        remembered = [
            with_changes(g, visible=False) if g.visible else g
            for gid, g in sorted(memory.items())
            if gid not in seen_ids
        ]
        visible.sort(key=lambda g: g.id)
        self._memory = {g.id: g for g in visible + remembered}
        self._previous = self._current
        self._current = visible + remembered
        return list(self._current)

    def _rows_to_cluster(
        self, pos: NDArray[np.float64], vel: NDArray[np.float64] | None, agent: NDArray[np.float64]
    ) -> NDArray[np.intp]:
        finite = np.isfinite(pos).all(axis=1)
        if vel is not None:
            finite &= np.isfinite(vel).all(axis=1)
        dropped = int(finite.size - np.count_nonzero(finite))
        if dropped:
            self._count_dropped(dropped, stacklevel=4)
        rows = np.flatnonzero(finite)
        offset = pos[rows] - agent
        near = np.hypot(offset[:, 0], offset[:, 1]) <= self.config.vicinity_m
        return rows[near]

    def _count_dropped(self, dropped: int, stacklevel: int) -> None:
        self.dropped_nonfinite += dropped
        warnings.warn(
            f"GroupTracker: skipped {dropped} people with non-finite position or velocity",
            RuntimeWarning,
            stacklevel=stacklevel,
        )

    def _compiled_clusters(
        self, pos: NDArray[np.float64], near: NDArray[np.int64], known: list[Group], t: float
    ) -> list[Group]:
        """The groups of `near_dbscan`'s clusters, with their ids matched to `known`."""
        known_xy = np.array([g.centroid for g in known]) if known else _NO_ROWS
        packed, values, hull_xy = tracker_clusters(pos, near, known_xy)
        hull_xy.setflags(write=False)  # every group's hull is a read-only view of this
        ints = packed.tolist()
        floats = values.tolist()
        unsafe, n_c = ints[0], ints[1]
        starts = ints[2 : 3 + n_c]
        n_core = ints[3 + n_c : 3 + 2 * n_c]
        hull_starts = ints[3 + 2 * n_c : 4 + 3 * n_c]
        mo = 4 + 3 * n_c
        so = mo + starts[n_c]
        members = [tuple(ints[mo + a : mo + b]) for a, b in zip(starts, starts[1:])]
        dist: list[list[float]] = []
        if known:
            if unsafe:
                dist = _centroid_distances(
                    [(floats[2 * c], floats[2 * c + 1]) for c in range(n_c)], known
                )
            else:
                k = len(known)
                at = 3 * n_c
                dist = [floats[at + c * k : at + (c + 1) * k] for c in range(n_c)]
        ids = self._matched_ids(members, dist, known)
        groups = []
        for c in range(n_c):
            a = so + starts[c]
            b = a + n_core[c]
            groups.append(
                stored_group(
                    ids[c],
                    members[c],
                    tuple(ints[a:b]),
                    tuple(ints[b : so + starts[c + 1]]),
                    (floats[2 * c], floats[2 * c + 1]),
                    floats[2 * n_c + c],
                    hull_xy[hull_starts[c] : hull_starts[c + 1]],
                    t,
                    True,
                )
            )
        return groups

    def _assign_ids(self, clusters: list[Group], known: list[Group]) -> list[Group]:
        """Give each cluster a remembered id (most shared members, else nearest centroid) or a
        new one; every remembered id is used at most once."""
        dist: list[list[float]] = []
        if clusters and known:
            dist = _centroid_distances([c.centroid for c in clusters], known)
        ids = self._matched_ids([c.members for c in clusters], dist, known)
        return [
            c if c.id == gid else with_changes(c, id=gid)
            for c, gid in zip(clusters, ids, strict=True)
        ]

    def _matched_ids(
        self, members: list[tuple[int, ...]], dist: list[list[float]], known: list[Group]
    ) -> list[int]:
        """The ids of the clusters with these `members` and centroid distances `dist` (cluster
        by known group) to the `known` groups, as `_assign_ids` gives them."""
        ids: list[int | None] = [None] * len(members)
        taken: set[int] = set()
        if members and known:
            by_member: dict[int, list[int]] = {}
            for k, g in enumerate(known):
                for m in g.members:
                    by_member.setdefault(m, []).append(k)
            known_ids = [g.id for g in known]
            shared = []
            for i, cm in enumerate(members):
                counts: dict[int, int] = {}
                for m in cm:
                    for k in by_member.get(m, ()):
                        counts[k] = counts.get(k, 0) + 1
                row = dist[i]
                shared += [(-n, row[k], known_ids[k], i, k) for k, n in counts.items()]
            left = len(members)
            # Member overlap decides first; centroid distance only for what is left.
            for *_, i, k in sorted(shared):
                if ids[i] is None and known_ids[k] not in taken:
                    ids[i] = known_ids[k]
                    taken.add(known_ids[k])
                    left -= 1
            if left:
                limit = self.config.match_distance_m
                by_distance = sorted(
                    (d, known_ids[k], i, k)
                    for i, row in enumerate(dist)
                    for k, d in enumerate(row)
                    if d <= limit
                )
                for *_, i, k in by_distance:
                    if ids[i] is None and known_ids[k] not in taken:
                        ids[i] = known_ids[k]
                        taken.add(known_ids[k])
        out = []
        for gid in ids:
            if gid is None:
                # Every id ever handed out came from this counter, so it never repeats one.
                gid = self._next_id
                self._next_id += 1
            out.append(gid)
        return out


def _centroid_distances(
    centroids: list[tuple[float, float]], known: list[Group]
) -> list[list[float]]:
    cc = np.array(centroids)
    kc = np.array([g.centroid for g in known])
    return np.hypot(cc[:, None, 0] - kc[None, :, 0], cc[:, None, 1] - kc[None, :, 1]).tolist()


def _compiled_args(cfg: GroupingConfig) -> _CompiledArgs | None:
    """`near_dbscan`'s arguments for `cfg`, or None when a value is not a plain float or int
    (one numpy could convert differently from `float`) and numpy's route must run."""
    plain = all(
        type(v) is float or (type(v) is int and abs(v) <= 2**53)
        for v in (cfg.vicinity_m, cfg.velocity_weight_s, cfg.eps_m)
    )
    if not plain or type(cfg.min_samples) is not int or not 1 <= cfg.min_samples < 2**62:
        return None
    return (
        float(cfg.vicinity_m),
        1 if cfg.use_velocity else 0,
        float(cfg.velocity_weight_s),
        float(cfg.eps_m),
        cfg.min_samples,
    )


def _as_rows(name: str, values: ArrayLike) -> NDArray[np.float64]:
    try:
        arr = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise GroupingError(f"{name} must be an (n, 2) array of numbers: {exc}") from exc
    if arr.ndim == 1 and arr.size == 0:
        arr = arr.reshape(0, 2)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise GroupingError(f"{name} must have shape (n, 2), got {arr.shape}")
    return arr
