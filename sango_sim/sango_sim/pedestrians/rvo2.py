"""RVO2's agent step (ORCA, Snape et al.'s RVO2 library 2.0.3) compiled, bit for bit.

What one ``RVOSimulator::doStep`` does (``_do_step``) for agents without obstacles, in
float32 as the library computes it: no fused multiply-adds, each operation rounded, the same
order of operations, and a division by zero giving inf or NaN as in C++ (numba's
``error_model="numpy"``). The agent k-d tree is rebuilt over the agent order the previous
build left (the build partitions that order in place, so it is part of the state); each agent
with neighbours collects up to its maximum of them in the tree's visiting order, builds its
ORCA half-planes and solves linear programs 2 and 3; then every agent takes its new velocity
and moves by it.

Why not the pyrvo bindings: they take one Python call per agent and quantity, and those calls
cost more than the step itself (docs/PERFORMANCE.md). tests/sim/test_sim_orca.py checks every
velocity and position against pyrvo's over whole episodes and random crowds.

State (``Rvo2State`` holds it): per agent position, velocity and preferred velocity
(float32, (m, 2)), maximum speed, radius, neighbour distance, time horizon (float32, (m,)),
maximum neighbours (int64), the tree's agent order (int64), and scratch for the tree, the
neighbour lists and the half-planes.
"""

from __future__ import annotations

import numpy as np
from numba import njit

F0 = np.float32(0.0)
HALF = np.float32(0.5)
ONE = np.float32(1.0)
EPSILON = np.float32(0.00001)  # RVO_EPSILON
MAX_LEAF = 10  # RVO_MAX_LEAF_SIZE


@njit(cache=True, nogil=True, error_model="numpy")
def _build_tree(pos: np.ndarray, order: np.ndarray, tree: np.ndarray, box: np.ndarray) -> None:
    """KdTree::buildAgentTreeRecursive from the root: node k has rows ``tree[k]`` = (begin,
    end, left, right) and ``box[k]`` = (max x, max y, min x, min y); ``order`` is partitioned
    in place. Subtrees cover disjoint ranges, so building them from a stack gives the same."""
    m = order.shape[0]
    stack = np.empty((2 * m + 2, 3), dtype=np.int64)
    stack[0, 0], stack[0, 1], stack[0, 2] = 0, m, 0
    sp = 1
    while sp > 0:
        sp -= 1
        begin, end, node = stack[sp, 0], stack[sp, 1], stack[sp, 2]
        tree[node, 0] = begin
        tree[node, 1] = end
        a = order[begin]
        max_x = min_x = pos[a, 0]
        max_y = min_y = pos[a, 1]
        for i in range(begin + 1, end):
            x = pos[order[i], 0]
            y = pos[order[i], 1]
            max_x = x if max_x < x else max_x  # std::max(max_x, x)
            min_x = x if x < min_x else min_x  # std::min(min_x, x)
            max_y = y if max_y < y else max_y
            min_y = y if y < min_y else min_y
        box[node, 0], box[node, 1], box[node, 2], box[node, 3] = max_x, max_y, min_x, min_y
        if end - begin <= MAX_LEAF:
            continue
        vertical = max_x - min_x > max_y - min_y
        axis = 0 if vertical else 1
        split = HALF * (max_x + min_x) if vertical else HALF * (max_y + min_y)
        left = begin
        right = end
        while left < right:
            while left < right and pos[order[left], axis] < split:
                left += 1
            while right > left and pos[order[right - 1], axis] >= split:
                right -= 1
            if left < right:
                t = order[left]
                order[left] = order[right - 1]
                order[right - 1] = t
                left += 1
                right -= 1
        if left == begin:
            left += 1
            right += 1
        tree[node, 2] = node + 1
        tree[node, 3] = node + 2 * (left - begin)
        stack[sp, 0], stack[sp, 1], stack[sp, 2] = left, end, tree[node, 3]
        stack[sp + 1, 0], stack[sp + 1, 1], stack[sp + 1, 2] = begin, left, tree[node, 2]
        sp += 2


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _box_dist_sq(box: np.ndarray, k: int, x: np.float32, y: np.float32) -> np.float32:
    """The squared distance from (x, y) to node k's box, summed as queryAgentTreeRecursive."""
    a = box[k, 2] - x
    a = a if a > F0 else F0  # std::max(0.0F, a)
    b = x - box[k, 0]
    b = b if b > F0 else F0
    c = box[k, 3] - y
    c = c if c > F0 else F0
    d = y - box[k, 1]
    d = d if d > F0 else F0
    return a * a + b * b + c * c + d * d


@njit(cache=True, nogil=True, error_model="numpy")
def _neighbours(
    me: int,
    pos: np.ndarray,
    order: np.ndarray,
    tree: np.ndarray,
    box: np.ndarray,
    range_sq: np.float32,
    max_n: int,
    nb: np.ndarray,
    nd: np.ndarray,
    stack: np.ndarray,
    stack_d: np.ndarray,
) -> int:
    """KdTree::computeAgentNeighbors with Agent::insertAgentNeighbor: up to ``max_n`` agents
    nearer than the range into ``nb`` (distances ``nd``), nearest first, ties in visiting
    order. A child is entered if its box is nearer than the range when its turn comes, as
    the recursion checks the second child after the first one's subtree. Returns the count."""
    x = pos[me, 0]
    y = pos[me, 1]
    count = 0
    stack[0] = 0
    stack_d[0] = -ONE  # the root is always entered
    sp = 1
    while sp > 0:
        sp -= 1
        node = stack[sp]
        if not stack_d[sp] < range_sq:
            continue
        begin, end = tree[node, 0], tree[node, 1]
        if end - begin <= MAX_LEAF:
            for i in range(begin, end):
                j = order[i]
                if j == me:
                    continue
                dx = x - pos[j, 0]
                dy = y - pos[j, 1]
                d = dx * dx + dy * dy
                if d < range_sq:
                    if count < max_n:
                        count += 1
                    s = count - 1
                    while s != 0 and d < nd[s - 1]:
                        nd[s] = nd[s - 1]
                        nb[s] = nb[s - 1]
                        s -= 1
                    nd[s] = d
                    nb[s] = j
                    if count == max_n:
                        range_sq = nd[count - 1]
            continue
        left, right = tree[node, 2], tree[node, 3]
        d_left = _box_dist_sq(box, left, x, y)
        d_right = _box_dist_sq(box, right, x, y)
        first, d_first, second, d_second = left, d_left, right, d_right
        if not d_left < d_right:
            first, d_first, second, d_second = right, d_right, left, d_left
        stack[sp], stack_d[sp] = second, d_second
        stack[sp + 1], stack_d[sp + 1] = first, d_first
        sp += 2
    return count


@njit(cache=True, nogil=True, error_model="numpy")
def _lp1(
    lines: np.ndarray,
    no: int,
    radius: np.float32,
    ox: np.float32,
    oy: np.float32,
    direction_opt: bool,
    res: np.ndarray,
) -> bool:
    """linearProgram1: the optimum on line ``no`` within the speed circle and lines before it,
    into ``res``; False (``res`` untouched) if there is none."""
    px, py, dx, dy = lines[no, 0], lines[no, 1], lines[no, 2], lines[no, 3]
    dot = px * dx + py * dy
    disc = dot * dot + radius * radius - (px * px + py * py)
    if disc < F0:
        return False
    sq = np.sqrt(disc)
    t_left = -dot - sq
    t_right = -dot + sq
    for i in range(no):
        qx, qy, ex, ey = lines[i, 0], lines[i, 1], lines[i, 2], lines[i, 3]
        denominator = dx * ey - dy * ex
        numerator = ex * (py - qy) - ey * (px - qx)
        if abs(denominator) <= EPSILON:
            if numerator < F0:
                return False
            continue
        t = numerator / denominator
        if denominator >= F0:
            t_right = t if t < t_right else t_right  # std::min(t_right, t)
        else:
            t_left = t if t_left < t else t_left  # std::max(t_left, t)
        if t_left > t_right:
            return False
    if direction_opt:
        t = t_right if ox * dx + oy * dy > F0 else t_left
    else:
        t = dx * (ox - px) + dy * (oy - py)
        if t < t_left:
            t = t_left
        elif t > t_right:
            t = t_right
    res[0] = px + t * dx
    res[1] = py + t * dy
    return True


@njit(cache=True, nogil=True, error_model="numpy")
def _lp2(
    lines: np.ndarray,
    n: int,
    radius: np.float32,
    ox: np.float32,
    oy: np.float32,
    direction_opt: bool,
    res: np.ndarray,
) -> int:
    """linearProgram2 over the first ``n`` lines; returns the line it failed on, or ``n``."""
    if direction_opt:
        res[0] = ox * radius
        res[1] = oy * radius
    elif ox * ox + oy * oy > radius * radius:
        inv = ONE / np.sqrt(ox * ox + oy * oy)
        res[0] = ox * inv * radius
        res[1] = oy * inv * radius
    else:
        res[0] = ox
        res[1] = oy
    for i in range(n):
        violated = lines[i, 2] * (lines[i, 1] - res[1]) - lines[i, 3] * (lines[i, 0] - res[0])
        if violated > F0 and not _lp1(lines, i, radius, ox, oy, direction_opt, res):
            return i
    return n


@njit(cache=True, nogil=True, error_model="numpy")
def _lp3(
    lines: np.ndarray, n: int, begin: int, radius: np.float32, res: np.ndarray, proj: np.ndarray
) -> None:
    """linearProgram3 (no obstacle lines): the velocity that least violates lines ``begin``
    and after, into ``res``."""
    distance = F0
    keep = np.empty(2, dtype=np.float32)
    for i in range(begin, n):
        px, py, dx, dy = lines[i, 0], lines[i, 1], lines[i, 2], lines[i, 3]
        if not dx * (py - res[1]) - dy * (px - res[0]) > distance:
            continue
        k = 0
        for j in range(i):
            qx, qy, ex, ey = lines[j, 0], lines[j, 1], lines[j, 2], lines[j, 3]
            determinant = dx * ey - dy * ex
            if abs(determinant) <= EPSILON:
                if dx * ex + dy * ey > F0:
                    continue
                proj[k, 0] = HALF * (px + qx)
                proj[k, 1] = HALF * (py + qy)
            else:
                s = (ex * (py - qy) - ey * (px - qx)) / determinant
                proj[k, 0] = px + s * dx
                proj[k, 1] = py + s * dy
            wx = ex - dx
            wy = ey - dy
            inv = ONE / np.sqrt(wx * wx + wy * wy)
            proj[k, 2] = wx * inv
            proj[k, 3] = wy * inv
            k += 1
        keep[0], keep[1] = res[0], res[1]
        if _lp2(proj, k, radius, -dy, dx, True, res) < k:
            res[0], res[1] = keep[0], keep[1]
        distance = dx * (py - res[1]) - dy * (px - res[0])


@njit(cache=True, nogil=True, error_model="numpy")
def _new_velocity(
    me: int,
    count: int,
    nb: np.ndarray,
    pos: np.ndarray,
    vel: np.ndarray,
    pref: np.ndarray,
    max_speed: np.ndarray,
    radius: np.ndarray,
    horizon: np.ndarray,
    dt: np.float32,
    lines: np.ndarray,
    proj: np.ndarray,
    res: np.ndarray,
) -> None:
    """Agent::computeNewVelocity (no obstacles) into ``res``."""
    inv_h = ONE / horizon[me]
    x, y, vx, vy = pos[me, 0], pos[me, 1], vel[me, 0], vel[me, 1]
    for g in range(count):
        j = nb[g]
        rpx = pos[j, 0] - x
        rpy = pos[j, 1] - y
        rvx = vx - vel[j, 0]
        rvy = vy - vel[j, 1]
        dist_sq = rpx * rpx + rpy * rpy
        cr = radius[me] + radius[j]
        cr_sq = cr * cr
        if dist_sq > cr_sq:
            wx = rvx - inv_h * rpx
            wy = rvy - inv_h * rpy
            w_len_sq = wx * wx + wy * wy
            dot = wx * rpx + wy * rpy
            if dot < F0 and dot * dot > cr_sq * w_len_sq:
                w_len = np.sqrt(w_len_sq)
                inv = ONE / w_len
                unx = wx * inv
                uny = wy * inv
                dirx = uny
                diry = -unx
                s = cr * inv_h - w_len
                ux = s * unx
                uy = s * uny
            else:
                leg = np.sqrt(dist_sq - cr_sq)
                inv = ONE / dist_sq
                if rpx * wy - rpy * wx > F0:
                    dirx = (rpx * leg - rpy * cr) * inv
                    diry = (rpx * cr + rpy * leg) * inv
                else:
                    dirx = -(rpx * leg + rpy * cr) * inv
                    diry = -(-rpx * cr + rpy * leg) * inv
                d = rvx * dirx + rvy * diry
                ux = d * dirx - rvx
                uy = d * diry - rvy
        else:
            inv_t = ONE / dt
            wx = rvx - inv_t * rpx
            wy = rvy - inv_t * rpy
            w_len = np.sqrt(wx * wx + wy * wy)
            inv = ONE / w_len
            unx = wx * inv
            uny = wy * inv
            dirx = uny
            diry = -unx
            s = cr * inv_t - w_len
            ux = s * unx
            uy = s * uny
        lines[g, 0] = vx + HALF * ux
        lines[g, 1] = vy + HALF * uy
        lines[g, 2] = dirx
        lines[g, 3] = diry
    fail = _lp2(lines, count, max_speed[me], pref[me, 0], pref[me, 1], False, res)
    if fail < count:
        _lp3(lines, count, fail, max_speed[me], res, proj)


@njit(cache=True, nogil=True, error_model="numpy")
def _do_step(
    pos: np.ndarray,
    vel: np.ndarray,
    pref: np.ndarray,
    max_speed: np.ndarray,
    radius: np.ndarray,
    neighbor_dist: np.ndarray,
    horizon: np.ndarray,
    max_neighbors: np.ndarray,
    order: np.ndarray,
    tree: np.ndarray,
    box: np.ndarray,
    new_vel: np.ndarray,
    dt: np.float32,
) -> None:
    """RVOSimulator::doStep: new velocities for every agent, then every agent moves."""
    m = pos.shape[0]
    if m == 0:
        return
    _build_tree(pos, order, tree, box)
    most = 0
    for a in range(m):
        most = max(most, max_neighbors[a])
    nb = np.empty(max(most, 1), dtype=np.int64)
    nd = np.empty(max(most, 1), dtype=np.float32)
    lines = np.empty((max(most, 1), 4), dtype=np.float32)
    proj = np.empty((max(most, 1), 4), dtype=np.float32)
    stack = np.empty(4 * m + 4, dtype=np.int64)
    stack_d = np.empty(4 * m + 4, dtype=np.float32)
    res = np.empty(2, dtype=np.float32)
    for a in range(m):
        count = 0
        if max_neighbors[a] > 0:
            r = neighbor_dist[a]
            count = _neighbours(
                a, pos, order, tree, box, r * r, max_neighbors[a], nb, nd, stack, stack_d
            )
        _new_velocity(
            a, count, nb, pos, vel, pref, max_speed, radius, horizon, dt, lines, proj, res
        )
        new_vel[a, 0] = res[0]
        new_vel[a, 1] = res[1]
    for a in range(m):
        vel[a, 0] = new_vel[a, 0]
        vel[a, 1] = new_vel[a, 1]
        pos[a, 0] = pos[a, 0] + vel[a, 0] * dt
        pos[a, 1] = pos[a, 1] + vel[a, 1] * dt


@njit(cache=True, nogil=True, error_model="numpy")
def people_step(
    people_pos: np.ndarray,
    people_vel: np.ndarray,
    v_pref: np.ndarray,
    orca_idx: np.ndarray,
    robot: np.ndarray,
    robot_mode: int,
    pos: np.ndarray,
    vel: np.ndarray,
    pref: np.ndarray,
    max_speed: np.ndarray,
    radius: np.ndarray,
    neighbor_dist: np.ndarray,
    horizon: np.ndarray,
    max_neighbors: np.ndarray,
    order: np.ndarray,
    tree: np.ndarray,
    box: np.ndarray,
    new_vel: np.ndarray,
    dt: np.float32,
    out: np.ndarray,
) -> None:
    """One ORCA substep of the crowd: every person's position and velocity set (float64 to
    float32, as pyrvo converts), the robot (row n) set to ``robot`` (x, y, vx, vy) when
    ``robot_mode`` is 2 and left as held when 1, each ORCA person's preferred velocity set;
    a step; each ORCA person's new velocity into its row of ``out``."""
    n = people_pos.shape[0]
    for r in range(orca_idx.shape[0]):
        if not 0 <= orca_idx[r] < n:
            raise ValueError("ORCA: orca_idx outside the people")
    for j in range(n):
        pos[j, 0] = np.float32(people_pos[j, 0])
        pos[j, 1] = np.float32(people_pos[j, 1])
        vel[j, 0] = np.float32(people_vel[j, 0])
        vel[j, 1] = np.float32(people_vel[j, 1])
    if robot_mode == 2:
        pos[n, 0] = np.float32(robot[0])
        pos[n, 1] = np.float32(robot[1])
        vel[n, 0] = np.float32(robot[2])
        vel[n, 1] = np.float32(robot[3])
    for r in range(orca_idx.shape[0]):
        i = orca_idx[r]
        pref[i, 0] = np.float32(v_pref[i, 0])
        pref[i, 1] = np.float32(v_pref[i, 1])
    _do_step(
        pos, vel, pref, max_speed, radius, neighbor_dist, horizon, max_neighbors, order, tree,
        box, new_vel, dt,
    )  # fmt: skip
    for r in range(orca_idx.shape[0]):
        i = orca_idx[r]
        out[i, 0] = vel[i, 0]
        out[i, 1] = vel[i, 1]


class Rvo2State:
    """What an RVO2 simulator holds for its agents (no obstacles), as ``_do_step`` reads it.

    ``add_agent`` and the setters mirror RVOSimulator's: values arrive as float64 and are
    held as float32 (pybind11 converts the same way). Agents must all be added before the
    first step (the tree's order starts as the order of addition, as RVO2's does)."""

    def __init__(
        self,
        dt_s: float,
        neighbor_dist: float,
        max_neighbors: int,
        time_horizon: float,
        radius: float,
        max_speed: float,
    ) -> None:
        self.dt = np.float32(dt_s)
        self._defaults = (neighbor_dist, max_neighbors, time_horizon, radius, max_speed)
        self._rows: list[tuple[float, float]] = []
        self.frozen = False

    def add_agent(self, position: tuple[float, float]) -> int:
        if self.frozen:
            raise RuntimeError("Rvo2State: agents are added before the first step")
        self._rows.append((float(position[0]), float(position[1])))
        return len(self._rows) - 1

    def freeze(self) -> None:
        """Allocate the arrays for the agents added so far (RVO2's defaults for each)."""
        m = len(self._rows)
        nd, mn, th, r, ms = self._defaults
        self.pos = np.array(self._rows, dtype=np.float32).reshape(m, 2)
        self.vel = np.zeros((m, 2), dtype=np.float32)
        self.pref = np.zeros((m, 2), dtype=np.float32)
        self.max_speed = np.full(m, ms, dtype=np.float32)
        self.radius = np.full(m, r, dtype=np.float32)
        self.neighbor_dist = np.full(m, nd, dtype=np.float32)
        self.horizon = np.full(m, th, dtype=np.float32)
        self.max_neighbors = np.full(m, mn, dtype=np.int64)
        self.order = np.arange(m, dtype=np.int64)
        self.tree = np.zeros((max(2 * m - 1, 1), 4), dtype=np.int64)
        self.box = np.zeros((max(2 * m - 1, 1), 4), dtype=np.float32)
        self.new_vel = np.zeros((m, 2), dtype=np.float32)
        self.frozen = True

    def step(self) -> None:
        """One RVOSimulator::doStep."""
        _do_step(
            self.pos, self.vel, self.pref, self.max_speed, self.radius, self.neighbor_dist,
            self.horizon, self.max_neighbors, self.order, self.tree, self.box, self.new_vel,
            self.dt,
        )  # fmt: skip
