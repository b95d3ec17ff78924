"""`GroupTracker`: groups people near the agent each step and remembers groups over time."""

import math
import warnings

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sango_grouping.config import GroupingConfig, GroupingError
from sango_grouping.dbscan import dbscan_checked, dbscan_sklearn
from sango_grouping.groups import Group, groups_from_labels, with_changes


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
        if agent.shape != (2,) or not np.isfinite(agent).all():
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

        rows = self._rows_to_cluster(pos, vel, agent)
        features = pos[rows]
        if cfg.use_velocity:
            moving = vel[rows] if vel is not None else np.zeros_like(features)
            features = np.hstack((features, cfg.velocity_weight_s * moving))
        labels, core = self._cluster(features, cfg.eps_m, cfg.min_samples)
        clusters = groups_from_labels(pos[rows], labels, core, rows, t)

        memory = {
            gid: g for gid, g in self._memory.items() if t - g.last_seen_s <= cfg.forget_after_s
        }
        visible = self._assign_ids(clusters, list(memory.values()))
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
            self.dropped_nonfinite += dropped
            warnings.warn(
                f"GroupTracker: skipped {dropped} people with non-finite position or velocity",
                RuntimeWarning,
                stacklevel=3,
            )
        rows = np.flatnonzero(finite)
        offset = pos[rows] - agent
        near = np.hypot(offset[:, 0], offset[:, 1]) <= self.config.vicinity_m
        return rows[near]

    def _assign_ids(self, clusters: list[Group], known: list[Group]) -> list[Group]:
        """Give each cluster a remembered id (most shared members, else nearest centroid) or a
        new one; every remembered id is used at most once."""
        ids: list[int | None] = [None] * len(clusters)
        taken: set[int] = set()
        if clusters and known:
            by_member: dict[int, list[int]] = {}
            for k, g in enumerate(known):
                for m in g.members:
                    by_member.setdefault(m, []).append(k)
            cc = np.array([c.centroid for c in clusters])
            kc = np.array([g.centroid for g in known])
            dist = np.hypot(
                cc[:, None, 0] - kc[None, :, 0], cc[:, None, 1] - kc[None, :, 1]
            ).tolist()
            known_ids = [g.id for g in known]
            shared = []
            for i, c in enumerate(clusters):
                counts: dict[int, int] = {}
                for m in c.members:
                    for k in by_member.get(m, ()):
                        counts[k] = counts.get(k, 0) + 1
                row = dist[i]
                shared += [(-n, row[k], known_ids[k], i, k) for k, n in counts.items()]
            limit = self.config.match_distance_m
            by_distance = sorted(
                (d, known_ids[k], i, k)
                for i, row in enumerate(dist)
                for k, d in enumerate(row)
                if d <= limit
            )
            # Member overlap decides first; centroid distance only for what is left.
            for *_, i, k in sorted(shared) + by_distance:
                if ids[i] is None and known_ids[k] not in taken:
                    ids[i] = known_ids[k]
                    taken.add(known_ids[k])
        out = []
        for c, gid in zip(clusters, ids, strict=True):
            if gid is None:
                # Every id ever handed out came from this counter, so it never repeats one.
                gid = self._next_id
                self._next_id += 1
            out.append(c if c.id == gid else with_changes(c, id=gid))
        return out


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
