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

from .. import kernels
from ..config import PeopleConfig
from ..errors import PlacementError
from ..planning.flow import FlowField, follow_path
from ..planning.plan_grid import PlanGrid
from ..worlds.grid import GridMap
from .crowd_step import crowd_step
from .orca import OrcaCrowd
from .rvo2 import Rvo2State

ASTAR, SFM, ORCA = 0, 1, 2
MODEL_NAMES = ("astar", "sfm", "orca")
N_DESTINATIONS = 8
ARRIVE_M = 0.6

_NO_ORCA = Rvo2State(0.1, 1.0, 1, 1.0, 0.3, 1.0)
"""An RVO2 state of no agents: what the compiled step is handed when nobody walks by ORCA."""
_NO_ORCA.freeze()
_NO_ROBOT = np.zeros(4)
_NO_INDEX = np.zeros(0, dtype=np.int64)


class Crowd:
    """People positions, velocities, models and groups; ``step`` advances them by dt."""

    def __init__(
        self,
        cfg: PeopleConfig,
        grid: GridMap,
        rng: np.random.Generator,
        keep_clear: list[NDArray[np.float64]] | None = None,
        keep_clear_m: float = 1.0,
        plan: PlanGrid | None = None,
        robot_radius_m: float = 0.3,
    ) -> None:
        """``plan``: the planning grid of ``grid`` for these people, if already built (see
        :meth:`plan_grid`); ``robot_radius_m``: the robot's size, for people who react to it
        (``cfg.react_to_robot``)."""
        self.cfg = cfg
        self.grid = grid
        self.rng = rng
        self.radius_m = cfg.radius_m
        self.plan = plan if plan is not None else self.plan_grid(grid, cfg)
        n = cfg.n_dynamic
        self.n = n
        self.pos = np.zeros((n, 2))
        self.vel = np.zeros((n, 2))
        self._ahead: tuple[float, NDArray[np.float64], NDArray[np.float64]] | Exception | None
        self._ahead = None  # the next step worked out ahead (step_ahead)
        self.speed = np.zeros(n)
        self.model = np.zeros(n, dtype=np.int64)
        self.group_of = np.full(n, -1, dtype=np.int64)
        self.standing = np.zeros(n, dtype=bool)
        self.dest_k = np.zeros(n, dtype=np.int64)
        self.offset = np.zeros((n, 2))
        self.groups: list[NDArray[np.int64]] = []
        self.arrivals = 0
        self._wall: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
        self._scratch = (np.empty((n, 2)), np.empty((n, 2)))
        """A substep's desired and new velocities, reused (no one keeps them)."""
        self.robot_radius_m = float(robot_radius_m)
        self._robot: tuple[tuple[float, float], tuple[float, float]] | None = None
        if n == 0:
            self._orca = None
            return
        if self.plan.n_main == 0:
            raise PlacementError("people: no free space wide enough for a person to stand")
        self._build_fields()
        self._place(keep_clear or [], keep_clear_m)
        self._nearest_free = self.plan.nearest_free_flat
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
        self._moving = np.nonzero(~self.standing)[0]
        self._arrived = np.empty(n, dtype=np.int64)  # who arrived, filled by crowd_step
        self._is_sfm = (self.model == SFM) & ~self.standing
        self._any_sfm = bool(self._is_sfm.any())
        orca_idx = np.nonzero((self.model == ORCA) & ~self.standing)[0]
        self._orca_idx = orca_idx
        self._orca = (
            OrcaCrowd(
                self.pos,
                self.speed * 1.3,
                orca_idx,
                self.radius_m,
                cfg,
                cfg.substep_s,
                self.robot_radius_m if cfg.react_to_robot else None,
            )
            if len(orca_idx)
            else None
        )
        self._sfm = np.array(
            [cfg.sfm_tau_s, cfg.sfm_a_people, cfg.sfm_b_people_m, cfg.sfm_a_wall, cfg.sfm_b_wall_m]
        )
        st = self._orca.state if self._orca is not None else _NO_ORCA
        self._orca_state = (
            st.pos, st.vel, st.pref, st.max_speed, st.radius, st.neighbor_dist, st.horizon,
            st.max_neighbors, st.order, st.tree, st.box, st.new_vel, st.dt,
        )  # fmt: skip

    # ----------------------------------------------------------------- set-up
    @staticmethod
    def plan_grid(grid: GridMap, cfg: PeopleConfig) -> PlanGrid:
        """The planning grid people of ``cfg`` walk on in ``grid`` (cells keep their radius)."""
        return PlanGrid(grid, cfg.plan_cell_m, cfg.radius_m + 0.02)

    def _build_fields(self) -> None:
        """The destinations and their fields, as rows of ``_next_all``: row 2k the unit-cost
        field of destination k (kept by the PlanGrid across episodes), row 2k + 1 its
        noisy-A* field. Every destination's noisy costs are drawn here, whether or not anyone
        uses them, so the random stream does not depend on which fields are needed; a noisy
        field's Dijkstra runs only when a noisy-A* person first heads there
        (:meth:`_need_noisy`)."""
        k = min(N_DESTINATIONS, self.plan.n_main)
        self.destinations = np.array([self.plan.random_free(self.rng) for _ in range(k)])
        self._dest_cells = [self.plan.cell_of(d) for d in self.destinations]
        shape = self.plan.free.shape
        # Rows of noisy fields nobody needs yet point every cell to itself, like unreachable
        # cells; desired_velocities never reads them (see _need_noisy).
        self._next_all = np.tile(np.arange(shape[0] * shape[1], dtype=np.int64), (2 * k, 1))
        self._noise: list[NDArray[np.float64]] = []
        for j, cell in enumerate(self._dest_cells):
            self._next_all[2 * j] = self.plan.flow_next(cell)
            self._noise.append(1.0 + self.cfg.astar_cost_noise * self.rng.random(shape))
        self._noisy_built = np.zeros(k, dtype=bool)
        self._dest_flat = np.array([r * self.plan.cols + c for r, c in self._dest_cells])

    def _need_noisy(self, k: int) -> None:
        """Build destination ``k``'s noisy-A* field (row 2k + 1 of ``_next_all``) if not yet.

        desired_velocities reads, for every person not standing, row 2 * dest_k + 1 if the
        person is noisy A*, else row 2 * dest_k. Models and standing never change and dest_k
        changes only in _place and _respawn, which call this for each noisy-A* person who
        walks, so every row the kernel reads is built before it runs."""
        if self._noisy_built[k]:
            return
        field = FlowField(self.plan.free, self._dest_cells[k], self._noise[k])
        self._next_all[2 * k + 1] = field.next_flat
        self._noisy_built[k] = True

    def _place(self, keep_clear: list[NDArray[np.float64]], keep_m: float) -> None:
        cfg, rng, n = self.cfg, self.rng, self.n
        n_stand = round(n * cfg.standing_group_fraction)
        # Each share rounds on its own: together they may round to more than n people.
        n_walk_g = min(round(n * cfg.walking_group_fraction), n - n_stand)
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
        # The attempts, and every draw the placed groups need, in one compiled loop
        # (kernels.place_people; tests/sim/test_sim_fastpath.py holds it to the Python loop
        # it replaced, _placed_in_python there).
        plan, g = self.plan, self.grid
        rows, cols = g.cells.shape
        size_of = np.array([s for s, _ in sizes], dtype=np.int64)
        stands = np.array([st for _, st in sizes], dtype=np.bool_)
        keep = np.array([(float(q[0]), float(q[1])) for q in keep_clear], dtype=float)
        # The models' cumulative distribution: the first value above a uniform double is what
        # rng.choice(3, p=weights / sum) draws.
        w = np.array([cfg.weight_astar, cfg.weight_sfm, cfg.weight_orca], float)
        cdf = (w / w.sum()).cumsum()
        cdf /= cdf[-1]
        placed = kernels.place_people(
            rng,
            size_of,
            stands,
            plan.main_cells,
            float(plan.cell_m),
            keep.reshape(-1, 2),
            float(keep_m),
            self.radius_m + 0.02,
            2 * self.radius_m + 0.1,
            g.nearest_squares,
            float(g.resolution_m),
            rows,
            cols,
            cdf,
            float(cfg.speed_min_mps),
            float(cfg.speed_max_mps),
            len(self.destinations),
            float(cfg.waypoint_noise_m),
            self.pos,
            self.model,
            self.speed,
            self.dest_k,
            self.offset,
        )
        if placed < n:
            raise PlacementError(
                f"people.n_dynamic: could place only {placed} of {n} people in this world; "
                "lower n_dynamic or use a larger world"
            )
        i = 0
        for size, standing in sizes:
            self.standing[i : i + size] = standing
            if self.model[i] == ASTAR and not standing:
                self._need_noisy(int(self.dest_k[i]))
            if size > 1:
                self.group_of[i : i + size] = len(self.groups)
                self.groups.append(np.arange(i, i + size))
            i += size

    # ----------------------------------------------------------------- motion
    def step(
        self,
        dt_s: float,
        robot_xy: NDArray[np.float64] | None = None,
        robot_vel: NDArray[np.float64] | None = None,
    ) -> None:
        """Advance every person by ``dt_s`` in substeps of at most ``cfg.substep_s``.

        With ``cfg.react_to_robot``, SFM and ORCA people avoid a robot at ``robot_xy`` moving
        at ``robot_vel`` (held for the whole step); noisy-A* people ignore it, as they ignore
        each other."""
        if self._ahead is not None:
            ahead = self._ahead
            self._ahead = None
            if isinstance(ahead, Exception):
                raise ahead  # what this step raised when it was worked out ahead
            ahead_dt, self.pos, self.vel = ahead
            if ahead_dt != dt_s:
                raise AssertionError(f"Crowd: stepped ahead by {ahead_dt} s, then asked {dt_s} s")
            return
        if self.n == 0:
            return
        self._robot = None
        if self.cfg.react_to_robot and robot_xy is not None:
            v = (0.0, 0.0) if robot_vel is None else (float(robot_vel[0]), float(robot_vel[1]))
            self._robot = ((float(robot_xy[0]), float(robot_xy[1])), v)
        n_sub = max(1, math.ceil(dt_s / self.cfg.substep_s - 1e-9))
        h = dt_s / n_sub
        self._advance(n_sub, h)

    def step_ahead(self, dt_s: float) -> bool:
        """Work out the next :meth:`step` of ``dt_s`` now, while ``pos`` and ``vel`` still show
        this one, when the people ignore the robot (without ``cfg.react_to_robot`` their step
        does not depend on it): the next ``step`` then only shows the result. The people move
        exactly as they would have, and draw the same numbers in the same order, provided
        nothing else draws from ``rng`` in between (the simulator draws from it at resets
        only, and a reset makes a new crowd). A helper process that steps envs does this while
        the learner runs the policy (:mod:`sango_policy.vec_env`). False when the people react
        to the robot or the next step is worked out already."""
        if self.cfg.react_to_robot or self._ahead is not None:
            return False
        pos, vel = self.pos, self.vel
        self._rng_before_ahead = self.rng.bit_generator.state
        try:
            self.step(dt_s)
            self._ahead = (dt_s, self.pos, self.vel)
        except Exception as exc:  # raised by the next step, where it belongs
            self._ahead = exc
        self.pos, self.vel = pos, vel
        return True

    def discard_ahead(self) -> None:
        """Forget a step worked out ahead and give back its draws to ``rng`` (the simulator
        calls it when it resets: a reset without a seed goes on with the same generator)."""
        if self._ahead is not None:
            self._ahead = None
            self.rng.bit_generator.state = self._rng_before_ahead

    def _advance(self, n_sub: int, h: float) -> None:
        """``n_sub`` substeps of ``h`` s: one compiled call (:mod:`.crowd_step`), and one more
        after each substep where someone arrives, whose new destinations are drawn here."""
        if not self._moving.size:
            return
        plan, grid = self.plan, self.grid
        rows, cols = grid.cells.shape
        if self._wall is None:
            self._wall = grid.obstacle_distance(self.pos)
        wd, wu = self._wall
        robot = self._robot
        (rx, ry), _ = robot if robot else ((0.0, 0.0), None)
        if self._orca is not None:
            rob, mode = self._orca.robot_args(robot)
        else:
            rob, mode = _NO_ROBOT, 0
        v_des, new_vel = self._scratch  # every row written before it is read
        # The shapes are the crowd's own (fixed at construction), so none of the ORCA step's
        # shape checks (OrcaCrowd.velocities) is needed before the compiled call.
        pos, vel = self.pos, self.vel
        first, arrived_first = 0, False
        while True:
            pos, vel, first, n_arrived = crowd_step(
                first, n_sub, h, arrived_first, pos, vel, self.speed, self.model,
                self.standing, self.dest_k, self.offset, self._moving, ARRIVE_M, self._arrived,
                self._nearest_free, self._next_all, self._dest_flat, self.destinations,
                plan.free, float(plan.cell_m), self._walk_leader, self._walk_followers,
                self._slot, v_des, new_vel, wd, wu, grid.nearest_squares,
                float(grid.resolution_m), rows, cols, self.radius_m, self._any_sfm,
                self._is_sfm, self._sfm, rx, ry, self.robot_radius_m if robot else -1.0,
                self._orca_idx if self._orca is not None else _NO_INDEX, rob, mode,
                *self._orca_state,
            )  # fmt: skip
            if first == n_sub:
                break
            self._respawn(self._arrived[:n_arrived])
            arrived_first = True
        self.pos, self.vel = pos, vel

    def _respawn(self, arrived: NDArray[np.int64]) -> None:
        """People (and whole walking groups) who arrived at their destination pick another
        one, uniform over the others, in ``arrived``'s order (a group moves on with its first
        member to arrive), and draw new waypoint offsets (kept by noisy A* only)."""
        n_dest = len(self.destinations)
        done: set[int] = set()
        group_of = self.group_of.tolist()
        for i in arrived.tolist():
            if i in done:
                continue
            g = group_of[i]
            k = int(self.rng.integers(n_dest - 1))  # uniform over the other destinations
            dk = k + (k >= int(self.dest_k[i]))
            if g >= 0:
                idx = self.groups[g]
                self.dest_k[idx] = dk
            else:  # one person (most arrivals): scalar indexing
                self.dest_k[i] = dk
            if self.model[i] == ASTAR:
                self._need_noisy(dk)
            if g >= 0:
                self._new_offsets(idx)
                done.update(idx.tolist())
            else:
                self._new_offset(i)
            self.arrivals += 1

    def _new_offsets(self, idx: NDArray[np.int64]) -> None:
        if len(idx) == 1:
            self._new_offset(int(idx[0]))
            return
        jit = self.rng.normal(0.0, self.cfg.waypoint_noise_m, (len(idx), 2))
        jit[self.model[idx] != ASTAR] = 0.0
        self.offset[idx] = jit

    def _new_offset(self, i: int) -> None:
        """:meth:`_new_offsets` of one person, in scalar indexing (the same draw)."""
        jit = self.rng.normal(0.0, self.cfg.waypoint_noise_m, (1, 2))
        self.offset[i] = jit[0] if self.model[i] == ASTAR else 0.0

    # ----------------------------------------------------------------- queries
    def path_of(self, i: int) -> list[tuple[int, int]]:
        """The recorded planning-grid path person ``i`` is following to its destination."""
        k = int(self.dest_k[i])
        noisy = self.model[i] == ASTAR
        if noisy:
            self._need_noisy(k)
        return follow_path(
            self._next_all[2 * k + int(noisy)],
            self.plan.cols,
            self.plan.cell_of(self.pos[i]),
            self._dest_cells[k],
        )
