"""The crowd: places people (alone, in walking groups, in standing groups) and moves them.

Every person heads for one of a fixed set of destinations along the optimal path of that
destination's flow field (noisy-A* people use a field with noisy cell costs and jittered
waypoints). On arrival a person, or a walking group together, takes a new destination, so
motion never stops before the horizon. After every substep a wall constraint keeps each
person at least its radius away from walls and static obstacles.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from ..config import PeopleConfig
from ..errors import PlacementError
from ..planning.flow import FlowField, GridEdges
from ..planning.plan_grid import PlanGrid
from ..worlds.grid import GridMap
from .orca import OrcaCrowd
from .sfm import sfm_acceleration

ASTAR, SFM, ORCA = 0, 1, 2
MODEL_NAMES = ("astar", "sfm", "orca")
N_DESTINATIONS = 8
ARRIVE_M = 0.6


class Crowd:
    """People positions, velocities, models and groups; ``step`` advances them by dt."""

    def __init__(
        self,
        cfg: PeopleConfig,
        grid: GridMap,
        rng: np.random.Generator,
        keep_clear: list[NDArray[np.float64]] | None = None,
        keep_clear_m: float = 1.0,
    ) -> None:
        self.cfg = cfg
        self.grid = grid
        self.rng = rng
        self.radius_m = cfg.radius_m
        self.plan = PlanGrid(grid, cfg.plan_cell_m, cfg.radius_m + 0.02)
        n = cfg.n_dynamic
        self.n = n
        self.pos = np.zeros((n, 2))
        self.vel = np.zeros((n, 2))
        self.speed = np.zeros(n)
        self.model = np.zeros(n, dtype=np.int64)
        self.group_of = np.full(n, -1, dtype=np.int64)
        self.standing = np.zeros(n, dtype=bool)
        self.dest_k = np.zeros(n, dtype=np.int64)
        self.offset = np.zeros((n, 2))
        self.groups: list[NDArray[np.int64]] = []
        self.arrivals = 0
        self._wall: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
        if n == 0:
            self._orca = None
            return
        if self.plan.n_main == 0:
            raise PlacementError("people: no free space wide enough for a person to stand")
        self._build_fields()
        self._place(keep_clear or [], keep_clear_m)
        # Nearest free planning cell of every planning cell (people pushed into a blocked cell).
        _, idx = ndimage.distance_transform_edt(~self.plan.free, return_indices=True)
        self._nearest_free = idx[0] * self.plan.cols + idx[1]
        leaders, followers, slots = [], [], []
        for idx in self.groups:
            if self.standing[idx[0]]:
                continue
            for k, i in enumerate(idx[1:], start=1):
                leaders.append(idx[0])
                followers.append(i)
                # slots: alternating left/right, each row 0.7 m further back
                slots.append((-0.7 * ((k + 1) // 2), 0.7 if k % 2 else -0.7))
        self._walk_leader = np.array(leaders, dtype=np.int64)
        self._walk_followers = np.array(followers, dtype=np.int64)
        self._slot = np.array(slots, dtype=float).reshape(-1, 2)
        orca_idx = np.nonzero((self.model == ORCA) & ~self.standing)[0]
        self._orca_idx = orca_idx
        self._orca = (
            OrcaCrowd(self.pos, self.speed * 1.3, self.radius_m, cfg, cfg.substep_s)
            if len(orca_idx)
            else None
        )

    # ----------------------------------------------------------------- set-up
    def _build_fields(self) -> None:
        k = min(N_DESTINATIONS, self.plan.n_main)
        self.destinations = np.array([self.plan.random_free(self.rng) for _ in range(k)])
        fields: list[FlowField] = []
        shape = self.plan.free.shape
        edges = GridEdges(self.plan.free)
        for d in self.destinations:
            cell = self.plan.cell_of(d)
            fields.append(FlowField(self.plan.free, cell, None, edges))
            noisy = 1.0 + self.cfg.astar_cost_noise * self.rng.random(shape)
            fields.append(FlowField(self.plan.free, cell, noisy, edges))
        self.fields = fields
        self._next_all = np.stack([f.next_flat for f in fields])
        self._dest_flat = np.array(
            [
                self.plan.cell_of(d)[0] * self.plan.cols + self.plan.cell_of(d)[1]
                for d in self.destinations
            ]
        )

    def _choose_model(self) -> int:
        w = np.array([self.cfg.weight_astar, self.cfg.weight_sfm, self.cfg.weight_orca], float)
        return int(self.rng.choice(3, p=w / w.sum()))

    def _fits(
        self,
        p: NDArray[np.float64],
        placed: NDArray[np.float64],
        keep_clear: list[NDArray[np.float64]],
        keep_m: float,
    ) -> bool:
        d, _ = self.grid.obstacle_distance(p[None, :])
        if d[0] < self.radius_m + 0.02:
            return False
        if len(placed) and np.min(np.hypot(*(placed - p).T)) < 2 * self.radius_m + 0.1:
            return False
        return all(math.dist(p, q) >= keep_m for q in keep_clear)

    def _place(self, keep_clear: list[NDArray[np.float64]], keep_m: float) -> None:
        cfg, rng, n = self.cfg, self.rng, self.n
        n_stand = round(n * cfg.standing_group_fraction)
        n_walk_g = round(n * cfg.walking_group_fraction)
        sizes: list[tuple[int, bool]] = []  # (size, standing)
        for total, standing in ((n_stand, True), (n_walk_g, False)):
            left = total
            while left >= cfg.group_size_min:
                s = int(rng.integers(cfg.group_size_min, cfg.group_size_max + 1))
                s = min(s, left)
                if s < cfg.group_size_min:
                    break
                sizes.append((s, standing))
                left -= s
        used = sum(s for s, _ in sizes)
        sizes += [(1, False)] * (n - used)
        placed = np.zeros((0, 2))
        i = 0
        for size, standing in sizes:
            for _attempt in range(200):
                c = self.plan.random_free(rng) + rng.uniform(-0.2, 0.2, 2) * self.plan.cell_m
                if size == 1:
                    pts = c[None, :]
                else:
                    ring = 0.45 + 0.1 * size if standing else 0.35 + 0.08 * size
                    ang = rng.uniform(0, 2 * np.pi) + np.arange(size) * 2 * np.pi / size
                    pts = c + ring * np.stack([np.cos(ang), np.sin(ang)], 1)
                ok = True
                trial = placed
                for p in pts:
                    if not self._fits(p, trial, keep_clear, keep_m):
                        ok = False
                        break
                    trial = np.vstack([trial, p])
                if ok:
                    break
            else:
                raise PlacementError(
                    f"people.n_dynamic: could place only {i} of {n} people in this world; "
                    "lower n_dynamic or use a larger world"
                )
            placed = trial
            idx = np.arange(i, i + size)
            self.pos[idx] = pts
            model = self._choose_model()
            self.model[idx] = model
            self.speed[idx] = rng.uniform(cfg.speed_min_mps, cfg.speed_max_mps)
            self.standing[idx] = standing
            dk = int(rng.integers(len(self.destinations)))
            self.dest_k[idx] = dk
            if size > 1:
                self.group_of[idx] = len(self.groups)
                self.groups.append(idx)
            self._new_offsets(idx)
            i += size

    def _new_offsets(self, idx: NDArray[np.int64]) -> None:
        noisy = self.model[idx] == ASTAR
        jit = self.rng.normal(0.0, self.cfg.waypoint_noise_m, (len(idx), 2))
        self.offset[idx] = np.where(noisy[:, None], jit, 0.0)

    # ----------------------------------------------------------------- motion
    def _targets(self, moving: NDArray[np.int64]) -> NDArray[np.float64]:
        plan = self.plan
        p = self.pos[moving]
        cols = np.minimum(np.maximum((p[:, 0] / plan.cell_m).astype(np.int64), 0), plan.cols - 1)
        rows = np.minimum(np.maximum((p[:, 1] / plan.cell_m).astype(np.int64), 0), plan.rows - 1)
        flat = self._nearest_free[rows, cols]
        fid = 2 * self.dest_k[moving] + (self.model[moving] == ASTAR)
        nxt = self._next_all[fid, flat]
        nxt = self._next_all[fid, nxt]  # look two cells ahead: smoother than cell centres
        tgt = np.stack(
            [(nxt % plan.cols + 0.5) * plan.cell_m, (nxt // plan.cols + 0.5) * plan.cell_m], 1
        )
        tgt += self.offset[moving]
        at_dest = nxt == self._dest_flat[self.dest_k[moving]]
        tgt[at_dest] = self.destinations[self.dest_k[moving][at_dest]]
        return tgt

    def _respawn(self, moving: NDArray[np.int64]) -> None:
        d = np.hypot(*(self.pos[moving] - self.destinations[self.dest_k[moving]]).T)
        arrived = moving[d < ARRIVE_M]
        done: set[int] = set()
        for i in arrived.tolist():
            if i in done:
                continue
            g = self.group_of[i]
            idx = self.groups[g] if g >= 0 else np.array([i])
            choices = [k for k in range(len(self.destinations)) if k != self.dest_k[i]]
            if not choices:
                continue
            self.dest_k[idx] = int(self.rng.choice(choices))
            self._new_offsets(idx)
            self.arrivals += 1
            done.update(idx.tolist())

    def step(self, dt_s: float) -> None:
        """Advance every person by ``dt_s`` in substeps of at most ``cfg.substep_s``."""
        if self.n == 0:
            return
        n_sub = max(1, math.ceil(dt_s / self.cfg.substep_s - 1e-9))
        h = dt_s / n_sub
        for _ in range(n_sub):
            self._substep(h)

    def _substep(self, h: float) -> None:
        cfg = self.cfg
        moving = np.nonzero(~self.standing)[0]
        if len(moving) == 0:
            return
        self._respawn(moving)
        tgt = self._targets(moving)
        to = tgt - self.pos[moving]
        dist = np.maximum(np.hypot(to[:, 0], to[:, 1]), 1e-9)
        v_des = np.zeros((self.n, 2))
        v_des[moving] = to / dist[:, None] * np.minimum(self.speed[moving], dist / h)[:, None]
        self._cohesion(v_des)
        new_vel = v_des.copy()
        sfm = np.nonzero((self.model == SFM) & ~self.standing)[0]
        if len(sfm):
            if self._wall is None:
                self._wall = self.grid.obstacle_distance(self.pos)
            wd, wu = self._wall
            # Semi-implicit in the relaxation term, so substeps as long as tau stay stable.
            acc = sfm_acceleration(self.pos, self.vel, v_des, wd, wu, self.radius_m, cfg)
            relax = (v_des[sfm] - self.vel[sfm]) / cfg.sfm_tau_s
            v = (self.vel[sfm] + (acc[sfm] - relax) * h + v_des[sfm] * h / cfg.sfm_tau_s) / (
                1.0 + h / cfg.sfm_tau_s
            )
            sp = np.hypot(v[:, 0], v[:, 1])
            cap = 1.3 * self.speed[sfm]
            v *= np.minimum(1.0, cap / np.maximum(sp, 1e-9))[:, None]
            new_vel[sfm] = v
        if self._orca is not None:
            new_vel[self._orca_idx] = self._orca.velocities(
                self.pos, self.vel, v_des, self._orca_idx
            )
        new_vel[self.standing] = 0.0
        self._move(new_vel, h)

    def _cohesion(self, v_des: NDArray[np.float64]) -> None:
        """Walking groups: the first member leads along the field; the others walk to a slot
        beside and behind the leader while they see it, else follow the field to catch up."""
        lead = self._walk_leader
        fol = self._walk_followers
        if len(fol) == 0:
            return
        lp = self.pos[lead]
        lv = v_des[lead]
        sp = np.hypot(lv[:, 0], lv[:, 1])
        heading = np.where(sp[:, None] > 1e-6, lv / np.maximum(sp, 1e-6)[:, None], 0.0)
        side = np.stack([-heading[:, 1], heading[:, 0]], 1)
        slot = lp + self._slot[:, 0:1] * heading + self._slot[:, 1:2] * side
        to = slot - self.pos[fol]
        d = np.hypot(to[:, 0], to[:, 1])
        # line of sight to the leader: 3 inner samples of the segment on free planning cells
        plan = self.plan
        ts = np.array([0.25, 0.5, 0.75])[None, :, None]
        seg = self.pos[fol][:, None, :] + ts * (lp - self.pos[fol])[:, None, :]
        sc = np.minimum(np.maximum((seg[..., 0] / plan.cell_m).astype(np.int64), 0), plan.cols - 1)
        sr = np.minimum(np.maximum((seg[..., 1] / plan.cell_m).astype(np.int64), 0), plan.rows - 1)
        los = plan.free[sr, sc].all(axis=1) & (d < 4.0)
        speed = np.minimum(1.4 * self.speed[fol], d / 0.5)
        v_slot = to / np.maximum(d, 1e-9)[:, None] * speed[:, None]
        v_des[fol] = np.where(los[:, None], v_slot, v_des[fol] * 1.2)

    def _move(self, vel: NDArray[np.float64], h: float) -> None:
        """Integrate, sliding along walls; a person never ends closer than its radius.

        The full move, its x-only and its y-only variants are checked in one batched lookup;
        the first that keeps the radius clear wins, else the person stays put.
        """
        p0 = self.pos
        n = self.n
        r = self.radius_m
        p1 = p0 + vel * h
        px = p0.copy()
        px[:, 0] = p1[:, 0]
        py = p0.copy()
        py[:, 1] = p1[:, 1]
        d, u = self.grid.obstacle_distance(np.concatenate([p1, px, py]))
        d1, dx, dy = d[:n], d[n : 2 * n], d[2 * n :]
        ok1 = d1 >= r
        okx = ~ok1 & (dx >= r)
        oky = ~ok1 & ~okx & (dy >= r)
        stay = ~(ok1 | okx | oky)
        new = np.where(
            ok1[:, None], p1, np.where(okx[:, None], px, np.where(oky[:, None], py, p0))
        )
        which = np.where(ok1, 0, np.where(okx, 1, 2)) * n + np.arange(n)
        dist = d[which]
        unit = u[which]
        if stay.any():
            if self._wall is None:
                self._wall = self.grid.obstacle_distance(p0)
            dist[stay] = self._wall[0][stay]
            unit[stay] = self._wall[1][stay]
        self.vel = (new - p0) / h
        self.pos = new
        self._wall = (dist, unit)

    # ----------------------------------------------------------------- queries
    def path_of(self, i: int) -> list[tuple[int, int]]:
        """The recorded planning-grid path person ``i`` is following to its destination."""
        fid = 2 * int(self.dest_k[i]) + int(self.model[i] == ASTAR)
        return self.fields[fid].path(self.plan.cell_of(self.pos[i]))
