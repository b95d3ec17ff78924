"""Compiled inner loops of the simulator (numba, cached on disk after the first compile).

On ~50-element arrays the numpy versions of these loops spent their time in call overhead,
not arithmetic; each kernel here is one pass over the people or the beams. Callers in the
crowd, the grid and the LiDAR keep the semantics documented there; these functions only
take and return plain arrays.

Handing a new array back from a kernel costs about a microsecond (numba builds its dtype
anew each time), so the kernels called every substep write into arrays their caller
allocates (the ``*_into`` ones, and those with an ``out`` argument); ``people_gaps``,
``arrived`` and ``move_people`` are their allocating forms, plain functions.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

ASTAR, SFM, ORCA = 0, 1, 2


@njit(cache=True, nogil=True)
def obstacle_distance(
    px: np.ndarray, py: np.ndarray, nearest: np.ndarray, res: float, rows: int, cols: int
) -> tuple[np.ndarray, np.ndarray]:
    """Distance to the nearest occupied square among 9 candidates, and the unit vector away."""
    n = px.shape[0]
    dist = np.empty(n)
    unit = np.zeros((n, 2))
    for i in range(n):
        d, ux, uy = _point_obstacle(px[i], py[i], nearest, res, rows, cols)
        dist[i] = d
        unit[i, 0] = ux
        unit[i, 1] = uy
    return dist, unit


@njit(cache=True, nogil=True)
def nearest_squares(idx_r: np.ndarray, idx_c: np.ndarray, res: float) -> np.ndarray:
    """(rows * cols, 9, 2): for every cell, the lower-left corners (m) of the nearest
    obstacle squares (``idx_r`` / ``idx_c``: the distance transform's indices) of it and of
    its 8 neighbours, rows then columns from -1 to 1, clipped at the grid's edge."""
    rows, cols = idx_r.shape
    out = np.empty((rows * cols, 9, 2))
    for r in range(rows):
        for c in range(cols):
            k = 0
            for dr in range(-1, 2):
                nr = min(max(r + dr, 0), rows - 1)
                for dc in range(-1, 2):
                    nc = min(max(c + dc, 0), cols - 1)
                    out[r * cols + c, k, 0] = idx_c[nr, nc] * res
                    out[r * cols + c, k, 1] = idx_r[nr, nc] * res
                    k += 1
    return out


@njit(cache=True, nogil=True, inline="always")
def _point_obstacle(
    x: float, y: float, nearest: np.ndarray, res: float, rows: int, cols: int
) -> tuple[float, float, float]:
    c = min(max(int(x / res), 0), cols - 1)
    r = min(max(int(y / res), 0), rows - 1)
    flat = r * cols + c
    best = np.inf
    bx = 0.0
    by = 0.0
    for k in range(9):
        lx = nearest[flat, k, 0]
        ly = nearest[flat, k, 1]
        qx = min(max(x, lx), lx + res)
        qy = min(max(y, ly), ly + res)
        vx = x - qx
        vy = y - qy
        d2 = vx * vx + vy * vy
        if d2 < best:
            best = d2
            bx = vx
            by = vy
    d = math.sqrt(best)
    if d > 0:
        return d, bx / d, by / d
    return d, 0.0, 0.0


@njit(cache=True, nogil=True)
def desired_velocities(
    pos: np.ndarray,
    speed: np.ndarray,
    model: np.ndarray,
    standing: np.ndarray,
    dest_k: np.ndarray,
    offset: np.ndarray,
    nearest_free: np.ndarray,
    next_all: np.ndarray,
    dest_flat: np.ndarray,
    destinations: np.ndarray,
    plan_free: np.ndarray,
    cell_m: float,
    walk_leader: np.ndarray,
    walk_followers: np.ndarray,
    slot: np.ndarray,
    h: float,
    v_des: np.ndarray,
) -> None:
    """Preferred velocity of every person, into ``v_des``: two flow-field cells ahead (or the
    destination itself on the last cell), then walking-group followers steer to their slot
    beside and behind their leader while they see it (3 samples on free planning cells,
    under 4 m), else follow the field 20 % faster to catch up. Standing people get zero."""
    n = pos.shape[0]
    prow, pcol = plan_free.shape
    for i in range(n):
        if standing[i]:
            v_des[i, 0] = 0.0
            v_des[i, 1] = 0.0
            continue
        c = min(max(int(pos[i, 0] / cell_m), 0), pcol - 1)
        r = min(max(int(pos[i, 1] / cell_m), 0), prow - 1)
        flat = nearest_free[r, c]
        fid = 2 * dest_k[i] + (1 if model[i] == ASTAR else 0)
        nxt = next_all[fid, next_all[fid, flat]]
        if nxt == dest_flat[dest_k[i]]:
            tx = destinations[dest_k[i], 0] + 0.0
            ty = destinations[dest_k[i], 1] + 0.0
        else:
            tx = (nxt % pcol + 0.5) * cell_m + offset[i, 0]
            ty = (nxt // pcol + 0.5) * cell_m + offset[i, 1]
        ox = tx - pos[i, 0]
        oy = ty - pos[i, 1]
        d = max(math.hypot(ox, oy), 1e-9)
        s = min(speed[i], d / h)
        v_des[i, 0] = ox / d * s
        v_des[i, 1] = oy / d * s
    for k in range(walk_followers.shape[0]):
        ld = walk_leader[k]
        f = walk_followers[k]
        lx = pos[ld, 0]
        ly = pos[ld, 1]
        vx = v_des[ld, 0]
        vy = v_des[ld, 1]
        sp = math.hypot(vx, vy)
        hx = 0.0
        hy = 0.0
        if sp > 1e-6:
            hx = vx / sp
            hy = vy / sp
        sx = lx + slot[k, 0] * hx - slot[k, 1] * hy
        sy = ly + slot[k, 0] * hy + slot[k, 1] * hx
        ox = sx - pos[f, 0]
        oy = sy - pos[f, 1]
        d = math.hypot(ox, oy)
        los = d < 4.0
        if los:
            for t in (0.25, 0.5, 0.75):
                qx = pos[f, 0] + t * (lx - pos[f, 0])
                qy = pos[f, 1] + t * (ly - pos[f, 1])
                qc = min(max(int(qx / cell_m), 0), pcol - 1)
                qr = min(max(int(qy / cell_m), 0), prow - 1)
                if not plan_free[qr, qc]:
                    los = False
                    break
        if los:
            s = min(1.4 * speed[f], d / 0.5) / max(d, 1e-9)
            v_des[f, 0] = ox * s
            v_des[f, 1] = oy * s
        else:
            v_des[f, 0] *= 1.2
            v_des[f, 1] *= 1.2


@njit(cache=True, nogil=True)
def _cell_list(
    pos: np.ndarray, cell: float
) -> tuple[np.ndarray, np.ndarray, int, int, float, float]:
    """People sorted into square bins of side ``cell`` (counting sort): (start, order, ...)."""
    n = pos.shape[0]
    x0 = np.min(pos[:, 0])
    y0 = np.min(pos[:, 1])
    nx = int((np.max(pos[:, 0]) - x0) / cell) + 1
    ny = int((np.max(pos[:, 1]) - y0) / cell) + 1
    counts = np.zeros(nx * ny + 1, dtype=np.int64)
    b = np.empty(n, dtype=np.int64)
    for i in range(n):
        b[i] = int((pos[i, 1] - y0) / cell) * nx + int((pos[i, 0] - x0) / cell)
        counts[b[i] + 1] += 1
    for k in range(nx * ny):
        counts[k + 1] += counts[k]
    fill = counts[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    for i in range(n):
        order[fill[b[i]]] = i
        fill[b[i]] += 1
    return counts, order, nx, ny, x0, y0


@njit(cache=True, nogil=True)
def sfm_velocities(
    pos: np.ndarray,
    vel: np.ndarray,
    v_des: np.ndarray,
    speed: np.ndarray,
    is_sfm: np.ndarray,
    wall_dist: np.ndarray,
    wall_unit: np.ndarray,
    radius: float,
    tau: float,
    a_people: float,
    b_people: float,
    a_wall: float,
    b_wall: float,
    h: float,
    out: np.ndarray,
    robot_x: float,
    robot_y: float,
    robot_radius: float,
) -> None:
    """Social-force velocities of the SFM people, written into ``out``.

    Goal relaxation is integrated semi-implicitly (stable for substeps as long as tau);
    person repulsion sums over every person within the cutoff, found through a cell list, so
    the cost grows with the people near each one rather than with everyone; wall repulsion
    uses the nearest-obstacle distance; a robot (``robot_radius`` >= 0) repels like a person
    of its radius. Speed is capped at 1.3x the person's own speed.
    """
    n = pos.shape[0]
    cutoff = 2 * radius + 4 * b_people + 0.5
    c2 = cutoff * cutoff
    start, order, nx, ny, x0, y0 = _cell_list(pos, cutoff)
    for i in range(n):
        if not is_sfm[i]:
            continue
        ax = 0.0
        ay = 0.0
        bx = int((pos[i, 0] - x0) / cutoff)
        by = int((pos[i, 1] - y0) / cutoff)
        for cy in range(max(by - 1, 0), min(by + 2, ny)):
            for cx in range(max(bx - 1, 0), min(bx + 2, nx)):
                cb = cy * nx + cx
                for s in range(start[cb], start[cb + 1]):
                    j = order[s]
                    if j == i:
                        continue
                    dx = pos[i, 0] - pos[j, 0]
                    dy = pos[i, 1] - pos[j, 1]
                    d2 = dx * dx + dy * dy
                    if d2 >= c2:
                        continue
                    d = max(math.sqrt(d2), 1e-6)
                    mag = a_people * math.exp((2 * radius - d) / b_people) / d
                    ax += mag * dx
                    ay += mag * dy
        if robot_radius >= 0:
            dx = pos[i, 0] - robot_x
            dy = pos[i, 1] - robot_y
            d = max(math.hypot(dx, dy), 1e-6)
            if d < radius + robot_radius + 4 * b_people + 0.5:
                mag = a_people * math.exp((radius + robot_radius - d) / b_people) / d
                ax += mag * dx
                ay += mag * dy
        if math.isfinite(wall_dist[i]):
            mw = a_wall * math.exp((radius - wall_dist[i]) / b_wall)
            ax += mw * wall_unit[i, 0]
            ay += mw * wall_unit[i, 1]
        g = h / tau
        vx = (vel[i, 0] + ax * h + v_des[i, 0] * g) / (1.0 + g)
        vy = (vel[i, 1] + ay * h + v_des[i, 1] * g) / (1.0 + g)
        sp = math.hypot(vx, vy)
        cap = min(1.0, 1.3 * speed[i] / max(sp, 1e-9))
        out[i, 0] = vx * cap
        out[i, 1] = vy * cap


@njit(cache=True, nogil=True)
def fits(
    pts: np.ndarray,
    placed: np.ndarray,
    count: int,
    wall_clear: float,
    person_clear: float,
    nearest: np.ndarray,
    res: float,
    rows: int,
    cols: int,
) -> bool:
    """Whether people at ``pts`` (a group, in order) each keep ``wall_clear`` from obstacles
    (as ``obstacle_distance``) and ``person_clear`` from the first ``count`` rows of
    ``placed`` and from the points before them."""
    for k in range(pts.shape[0]):
        x = pts[k, 0]
        y = pts[k, 1]
        d, _, _ = _point_obstacle(x, y, nearest, res, rows, cols)
        if d < wall_clear:
            return False
        for i in range(count):
            if math.hypot(placed[i, 0] - x, placed[i, 1] - y) < person_clear:
                return False
        for i in range(k):
            if math.hypot(pts[i, 0] - x, pts[i, 1] - y) < person_clear:
                return False
    return True


@njit(cache=True, nogil=True)
def place_people(
    rng: np.random.Generator,
    sizes: np.ndarray,
    standing: np.ndarray,
    main_cells: np.ndarray,
    cell_m: float,
    keep: np.ndarray,
    keep_m: float,
    wall_clear: float,
    person_clear: float,
    nearest: np.ndarray,
    res: float,
    rows: int,
    cols: int,
    model_cdf: np.ndarray,
    speed_min: float,
    speed_max: float,
    n_dest: int,
    noise_m: float,
    pos: np.ndarray,
    model: np.ndarray,
    speed: np.ndarray,
    dest_k: np.ndarray,
    offset: np.ndarray,
) -> int:
    """Crowd._place's loop over the groups (``sizes[g]`` people, ``standing[g]``), drawing
    from ``rng`` exactly what the Python loop drew, in the same order (numba's Generator
    methods are numpy's algorithms on the same bit generator): per attempt, up to 200, a main
    region cell (``main_cells``' index) and a jitter of a fifth of a cell, and for a group its
    ring's angle; once a group fits (``fits``, and ``keep_m`` from every row of ``keep``), its
    model (``model_cdf``, as bisect_right), speed, destination and waypoint offsets (noisy A*
    only; the others draw theirs too and keep 0). Fills the output rows of the people placed;
    returns how many were placed (all of them unless a group found no room).

    One difference from the Python loop, in principle only: the keep-clear distance is libm's
    hypot here and was CPython's math.dist there, which differ in the last bit for about one
    pair of points in 200, so a point within about 1e-16 m of ``keep_m`` could be judged the
    other way. None did in the tests or the trace hashes."""
    two_pi = 2 * np.pi
    pts = np.empty((int(sizes.max()) if sizes.shape[0] else 0, 2))
    i = 0
    for g in range(sizes.shape[0]):
        size = sizes[g]
        ring = 0.45 + 0.1 * size if standing[g] else 0.35 + 0.08 * size
        ok = False
        for _attempt in range(200):
            k = rng.integers(0, main_cells.shape[0])
            cx = (main_cells[k, 1] + 0.5) * cell_m
            cy = (main_cells[k, 0] + 0.5) * cell_m
            cx = cx + rng.uniform(-0.2, 0.2) * cell_m
            cy = cy + rng.uniform(-0.2, 0.2) * cell_m
            if size == 1:
                pts[0, 0] = cx
                pts[0, 1] = cy
            else:
                a0 = rng.uniform(0, two_pi)
                for j in range(size):
                    a = a0 + (j * 2) * np.pi / size
                    pts[j, 0] = cx + ring * math.cos(a)
                    pts[j, 1] = cy + ring * math.sin(a)
            clear = True
            for j in range(size):
                for q in range(keep.shape[0]):
                    if not math.hypot(pts[j, 0] - keep[q, 0], pts[j, 1] - keep[q, 1]) >= keep_m:
                        clear = False
            if clear and fits(
                pts[:size], pos, i, wall_clear, person_clear, nearest, res, rows, cols
            ):
                ok = True
                break
        if not ok:
            return i
        pos[i : i + size] = pts[:size]
        u = rng.random()
        m = 0
        while m < model_cdf.shape[0] and model_cdf[m] <= u:
            m += 1
        spd = rng.uniform(speed_min, speed_max)
        dk = rng.integers(0, n_dest)
        for j in range(i, i + size):
            model[j] = m
            speed[j] = spd
            dest_k[j] = dk
        for j in range(i, i + size):
            ox = rng.normal(0.0, noise_m)
            oy = rng.normal(0.0, noise_m)
            offset[j, 0] = ox if m == ASTAR else 0.0
            offset[j, 1] = oy if m == ASTAR else 0.0
        i += size
    return i


@njit(cache=True, nogil=True)
def first_blocked(
    cells: np.ndarray, res: float, x: float, y: float, dx: int, dy: int, n: int, boundary: int
) -> int:
    """Kind of the first non-free cell (kind != 0) under the points (x + dx k res,
    y + dy k res), k = 1..n, in that order; ``boundary`` for a point outside the grid, 0 when
    every point is free (the scalar arithmetic of GridMap.kind_at_point, point by point)."""
    rows, cols = cells.shape
    for k in range(1, n + 1):
        px = x + dx * (k * res)
        py = y + dy * (k * res)
        if not (px >= 0 and py >= 0 and px < cols * res and py < rows * res):
            return boundary
        kind = cells[min(int(py / res), rows - 1), min(int(px / res), cols - 1)]
        if kind != 0:
            return kind
    return 0


@njit(cache=True, nogil=True)
def one_free_region(cells: np.ndarray, r0: int, c0: int, size: int, free: int) -> bool:
    """Whether the ``size`` x ``size`` square at (r0, c0) is all of kind ``free`` and the other
    cells of that kind form exactly one 8-connected region (a flood fill from the first one,
    which must then reach them all)."""
    rows, cols = cells.shape
    seen = np.zeros((rows, cols), dtype=np.bool_)
    for r in range(r0, min(r0 + size, rows)):
        for c in range(c0, min(c0 + size, cols)):
            if cells[r, c] != free:
                return False
            seen[r, c] = True  # the square counts as taken
    total = 0
    first = -1
    for r in range(rows):
        for c in range(cols):
            if cells[r, c] == free and not seen[r, c]:
                total += 1
                if first < 0:
                    first = r * cols + c
    if total == 0:
        return False
    stack = np.empty(total, dtype=np.int64)
    stack[0] = first
    seen[first // cols, first % cols] = True
    top = 1
    reached = 1
    while top:
        top -= 1
        r, c = divmod(stack[top], cols)
        for dr in range(-1, 2):
            for dc in range(-1, 2):
                rr = r + dr
                cc = c + dc
                if (
                    0 <= rr < rows
                    and 0 <= cc < cols
                    and not seen[rr, cc]
                    and cells[rr, cc] == free
                ):
                    seen[rr, cc] = True
                    stack[top] = rr * cols + cc
                    top += 1
                    reached += 1
    return reached == total


def people_gaps(
    pos: np.ndarray, ax: float, ay: float, contact: float, view: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Surface gap of every person to the agent (centre distance - ``contact``), the people
    in contact (gap <= 0) and those within ``view`` (centre distance), both ascending (see
    :func:`people_gaps_into`)."""
    n = pos.shape[0]
    gap = np.empty(n)
    hit = np.empty(n, dtype=np.int64)
    seen = np.empty(n, dtype=np.int64)
    nh, ns = people_gaps_into(pos, ax, ay, contact, view, gap, hit, seen)
    return gap, hit[:nh], seen[:ns]


@njit(cache=True, nogil=True)
def people_gaps_into(
    pos: np.ndarray,
    ax: float,
    ay: float,
    contact: float,
    view: float,
    gap: np.ndarray,
    hit: np.ndarray,
    seen: np.ndarray,
) -> tuple[int, int]:
    """:func:`people_gaps` into arrays of one entry per person: returns how many of ``hit``
    and of ``seen`` it filled."""
    n = pos.shape[0]
    nh = 0
    ns = 0
    for i in range(n):
        centre = math.hypot(pos[i, 0] - ax, pos[i, 1] - ay)
        gap[i] = centre - contact
        if gap[i] <= 0:
            hit[nh] = i
            nh += 1
        if centre <= view:
            seen[ns] = i
            ns += 1
    return nh, ns


def arrived(
    pos: np.ndarray, destinations: np.ndarray, dest_k: np.ndarray, moving: np.ndarray, r: float
) -> np.ndarray:
    """The people of ``moving`` (in its order) strictly within ``r`` of their destination
    (see :func:`arrived_into`)."""
    out = np.empty(moving.shape[0], dtype=np.int64)
    return out[: arrived_into(pos, destinations, dest_k, moving, r, out)]


@njit(cache=True, nogil=True)
def arrived_into(
    pos: np.ndarray,
    destinations: np.ndarray,
    dest_k: np.ndarray,
    moving: np.ndarray,
    r: float,
    out: np.ndarray,
) -> int:
    """:func:`arrived` into ``out`` (room for all of ``moving``): returns how many."""
    k = 0
    r2 = r * r
    for i in moving:
        dx = pos[i, 0] - destinations[dest_k[i], 0]
        dy = pos[i, 1] - destinations[dest_k[i], 1]
        if dx * dx + dy * dy < r2:
            out[k] = i
            k += 1
    return k


def move_people(
    pos: np.ndarray,
    vel: np.ndarray,
    h: float,
    radius: float,
    nearest: np.ndarray,
    res: float,
    rows: int,
    cols: int,
    wall_dist: np.ndarray,
    wall_unit: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`move_people_into` with nobody standing, into new arrays: returns (new
    positions, velocities)."""
    new = np.empty_like(pos, dtype=np.float64)
    out_v = np.empty_like(pos, dtype=np.float64)
    standing = np.zeros(pos.shape[0], dtype=np.bool_)
    move_people_into(
        pos, vel, standing, h, radius, nearest, res, rows, cols, wall_dist, wall_unit, new, out_v
    )
    return new, out_v


@njit(cache=True, nogil=True)
def move_people_into(
    pos: np.ndarray,
    vel: np.ndarray,
    standing: np.ndarray,
    h: float,
    radius: float,
    nearest: np.ndarray,
    res: float,
    rows: int,
    cols: int,
    wall_dist: np.ndarray,
    wall_unit: np.ndarray,
    new: np.ndarray,
    out_v: np.ndarray,
) -> None:
    """Integrate with wall sliding: the full move, else its x-only part, else its y-only
    part, the first that keeps ``radius`` clear of obstacles; else stay. Standing people move
    with velocity zero. Updates ``wall_dist``/``wall_unit`` to the new positions; writes the
    new positions into ``new`` and the velocities they imply into ``out_v`` (the caller
    allocates them: arrays a kernel returns cost a microsecond each to hand back)."""
    n = pos.shape[0]
    for i in range(n):
        x0 = pos[i, 0]
        y0 = pos[i, 1]
        vx = 0.0 if standing[i] else vel[i, 0]
        vy = 0.0 if standing[i] else vel[i, 1]
        x1 = x0 + vx * h
        y1 = y0 + vy * h
        new[i, 0] = x0
        new[i, 1] = y0
        for cand in range(3):
            cx = x1 if cand != 2 else x0
            cy = y1 if cand != 1 else y0
            if not (math.isfinite(cx) and math.isfinite(cy)):
                break  # a non-finite move is refused: the person stays
            d, ux, uy = _point_obstacle(cx, cy, nearest, res, rows, cols)
            if d >= radius:
                new[i, 0] = cx
                new[i, 1] = cy
                wall_dist[i] = d
                wall_unit[i, 0] = ux
                wall_unit[i, 1] = uy
                break
        out_v[i, 0] = (new[i, 0] - x0) / h
        out_v[i, 1] = (new[i, 1] - y0) / h


@njit(cache=True, nogil=True)
def grid_ranges(
    ox: float,
    oy: float,
    dirs: np.ndarray,
    radii: np.ndarray,
    occupied: np.ndarray,
    clear: np.ndarray,
    res: float,
    range_m: float,
) -> np.ndarray:
    """Each ray sampled at ``radii`` (evenly spaced): range to the first sample in an occupied
    cell (or outside the grid), minus half a sample step; ``range_m`` if none.

    ``clear[r, c]`` (>= 1) is how many samples ahead of any point of free cell (r, c) the
    next one that may be occupied lies: the samples before it are closer than every occupied
    cell and are skipped, so open space costs a few lookups per ray, with the same result as
    testing every sample (see Lidar). The rays advance together, one lookup each per pass:
    a ray's lookups depend on each other (the next sample comes from this one's cell), those
    of different rays do not, so the processor overlaps them instead of waiting on each.
    """
    rows, cols = occupied.shape
    nb = dirs.shape[0]
    ns = radii.shape[0]
    step = radii[1] - radii[0] if ns > 1 else radii[0]
    out = np.full(nb, range_m)
    s = np.zeros(nb, dtype=np.int64)  # each ray's next sample
    active = np.arange(nb)  # the rays still going, first `live` entries
    live = nb if ns > 0 else 0
    while live:
        kept = 0
        for q in range(live):
            b = active[q]
            sb = s[b]
            x = ox + dirs[b, 0] * radii[sb]
            y = oy + dirs[b, 1] * radii[sb]
            c = math.floor(x / res)
            r = math.floor(y / res)
            if c < 0 or r < 0 or c >= cols or r >= rows or occupied[r, c]:
                out[b] = min(radii[sb] - 0.5 * step, range_m)
                continue
            sb += clear[r, c]
            if sb < ns:
                s[b] = sb
                active[kept] = b
                kept += 1
        live = kept
    return out


@njit(cache=True, nogil=True)
def people_ranges(
    ox: float,
    oy: float,
    people: np.ndarray,
    radius: float,
    dirs: np.ndarray,
    range_m: float,
    ranges: np.ndarray,
    out: np.ndarray,
) -> None:
    """``ranges`` shortened where a beam meets a person's circle first (analytic hit), into
    ``out``; every beam reads 0 when the origin is inside a person."""
    nb = dirs.shape[0]
    inc = 2 * math.pi / nb
    out[:] = ranges
    for p in range(people.shape[0]):
        rx = people[p, 0] - ox
        ry = people[p, 1] - oy
        dist = math.hypot(rx, ry)
        if dist >= range_m + radius:
            continue
        if dist <= radius:
            out[:] = 0.0
            return
        half = math.asin(min(1.0, radius / dist))
        k = math.ceil(half / inc) + 1
        centre = round(math.atan2(ry, rx) / inc)
        for m in range(-k, k + 1):
            b = (centre + m) % nb
            t = dirs[b, 0] * rx + dirs[b, 1] * ry
            if t <= 0:
                continue
            disc = radius * radius - (dist * dist - t * t)
            if disc >= 0:
                out[b] = min(out[b], t - math.sqrt(disc))
    for b in range(nb):
        out[b] = min(out[b], range_m)


@njit(cache=True, nogil=True)
def flow_field(
    free: np.ndarray,
    cost: np.ndarray,
    dest: int,
    offs: np.ndarray,
    steps: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Backward Dijkstra from ``dest`` on the 8-connected free grid without corner cutting
    (edge weight = step length x mean cell cost; costs must be > 0), and each cell's optimal
    next cell: the neighbour minimising dist + weight, first in ``offs`` order on ties.
    Unreachable cells keep dist inf and point to themselves.

    The search runs on the grid padded with a ring of blocked cells (:func:`pad_grid`), so
    testing whether a move exists is three lookups without bounds checks, and a cell's
    neighbours are fixed offsets from its own index. The answer is copied back to the
    grid's own flat indices at the end (:func:`unpad_field`).

    Cells are settled from a bucket queue (buckets a quarter of the lightest edge wide)
    instead of a binary heap when the weights allow one of bounded size: no edge leaves a
    bucket for itself, so every cell in the bucket being emptied is final, in whatever order
    they come. Both give the same result bit for bit: each distance is the least of
    dist + weight over the cell's moves (the fixpoint, which is unique with positive
    weights), and each next cell the first move reaching that least, all of which were
    settled in an earlier bucket (or, in the heap, popped earlier)."""
    rows, cols = free.shape
    if not free[dest // cols, dest % cols]:
        # A blocked destination is reachable from nowhere.
        dist = np.full(rows * cols, np.inf)
        dist[dest] = 0.0
        return dist, np.arange(rows * cols)
    ring, pcost, lo, hi = pad_grid(free, cost)
    rcols = cols + 2
    # Per move, offsets in the padded grid of the target cell and of the two cells a
    # diagonal must not cut: (r + dr, c) and (r, c + dc). For a straight move those two are
    # the cell itself and the target, free either way.
    to_ring = offs[:, 0] * rcols + offs[:, 1]
    side_r = offs[:, 0] * rcols
    side_c = offs[:, 1].copy()
    n_pad = ring.shape[0]
    dist = np.full(n_pad, np.inf)
    done = np.zeros(n_pad, dtype=np.bool_)
    nxt = np.arange(n_pad)
    pdest = (dest // cols + 1) * rcols + dest % cols + 1
    dist[pdest] = 0.0
    # With every cost 1 an edge weighs its step: steps * 0.5 * (1.0 + 1.0) is steps exactly.
    unit = lo == 1.0 and hi == 1.0
    # Every edge weighs within [w_lo, w_hi]; buckets of w_lo / 4 put the cells an edge
    # reaches at least two buckets on, and a ring of w_hi / width + 3 buckets holds every
    # key the queue can hold at once (from the current one to w_hi beyond it); the ring is
    # the next power of two, so a bucket's slot is a mask.
    w_lo = np.min(steps) * 0.5 * (lo + lo)
    w_hi = np.max(steps) * 0.5 * (hi + hi)
    width = 0.25 * w_lo
    if width > 0 and w_hi / width < MAX_BUCKETS:
        n_buckets = 1
        while n_buckets < int(w_hi / width) + 3:
            n_buckets *= 2
        entries = 8 * n_pad + 1  # one per improved edge at most
        node, link = np.empty(entries, dtype=np.int64), np.empty(entries, dtype=np.int64)
        _settle_buckets(
            dist, done, nxt, ring, pcost, to_ring, side_r, side_c, steps, pdest, unit, width,
            n_buckets, node, link,
        )  # fmt: skip
    else:
        _settle_heap(dist, done, nxt, ring, pcost, to_ring, side_r, side_c, steps, pdest, unit)
    return unpad_field(dist, nxt, rows, cols)


MAX_BUCKETS = 4096
"""flow_field's bucket ring holds at most this many buckets; weights spread wider than that
(costs more than ~500 times apart) go through the binary heap instead."""


@njit(cache=True, nogil=True)
def pad_grid(free: np.ndarray, cost: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, float]:
    """``free`` with a ring of blocked cells around it, flat ((rows + 2) * (cols + 2)), and
    ``cost`` in the same layout (1.0 outside the free cells, which no search reads); the
    least and greatest cost of a free cell (inf and 0.0 when none is free)."""
    rows, cols = free.shape
    rcols = cols + 2
    ring = np.zeros((rows + 2) * rcols, dtype=np.bool_)
    pcost = np.ones((rows + 2) * rcols)
    lo = np.inf
    hi = 0.0
    for r in range(rows):
        base = (r + 1) * rcols + 1
        for c in range(cols):
            if free[r, c]:
                x = cost[r, c]
                ring[base + c] = True
                pcost[base + c] = x
                lo = min(lo, x)
                hi = max(hi, x)
    return ring, pcost, lo, hi


@njit(cache=True, nogil=True)
def unpad_field(
    dist: np.ndarray, nxt: np.ndarray, rows: int, cols: int
) -> tuple[np.ndarray, np.ndarray]:
    """A search's distances and next cells on the padded grid (:func:`pad_grid`) as the
    grid's own: flat (rows * cols) arrays, next cells as the grid's flat indices (a cell
    pointing to itself still does)."""
    rcols = cols + 2
    out_d = np.empty(rows * cols)
    out_n = np.empty(rows * cols, dtype=np.int64)
    for r in range(rows):
        base = (r + 1) * rcols + 1
        for c in range(cols):
            i = base + c
            f = r * cols + c
            out_d[f] = dist[i]
            j = nxt[i]
            out_n[f] = f if j == i else (j // rcols - 1) * cols + (j % rcols - 1)
    return out_d, out_n


@njit(cache=True, nogil=True, inline="always")
def _relax(
    u: int,
    d: float,
    dist: np.ndarray,
    done: np.ndarray,
    nxt: np.ndarray,
    ring: np.ndarray,
    cost: np.ndarray,
    to_ring: np.ndarray,
    side_r: np.ndarray,
    side_c: np.ndarray,
    steps: np.ndarray,
    dest: int,
    unit: bool,
    improved: np.ndarray,
) -> int:
    """Settle padded cell ``u`` at distance ``d``: its next cell is the settled neighbour
    minimising dist + weight (every neighbour that can achieve dist[u] is settled by now,
    since weights are positive), first in offs order on ties; the unsettled neighbours it
    brings closer go into ``improved`` (their count is returned). ``unit``: every cost is
    1.0, so an edge weighs its step."""
    done[u] = True
    best = np.inf
    m = 0
    cu = cost[u]
    for k in range(to_ring.shape[0]):
        v = u + to_ring[k]
        if not (ring[v] and ring[u + side_r[k]] and ring[u + side_c[k]]):
            continue
        w = steps[k] if unit else steps[k] * 0.5 * (cu + cost[v])
        if done[v]:
            if u != dest and dist[v] + w < best:
                best = dist[v] + w
                nxt[u] = v
            continue
        nd = d + w
        if nd < dist[v]:
            dist[v] = nd
            improved[m] = v
            m += 1
    return m


@njit(cache=True, nogil=True)
def _settle_heap(
    dist: np.ndarray,
    done: np.ndarray,
    nxt: np.ndarray,
    ring: np.ndarray,
    cost: np.ndarray,
    to_ring: np.ndarray,
    side_r: np.ndarray,
    side_c: np.ndarray,
    steps: np.ndarray,
    dest: int,
    unit: bool,
) -> None:
    """flow_field's settling from a binary heap of (key, node), lazy deletion: at most one
    entry per improved edge, so 8 per cell bounds it. Every array is in the padded layout
    (:func:`pad_grid`)."""
    n = dist.shape[0]
    hkey = np.empty(8 * n + 1)
    hnode = np.empty(8 * n + 1, dtype=np.int64)
    hkey[0] = 0.0
    hnode[0] = dest
    size = 1
    improved = np.empty(to_ring.shape[0], dtype=np.int64)
    while size:
        d = hkey[0]
        u = hnode[0]
        size -= 1
        _sift_down(hkey, hnode, size)
        if done[u]:
            continue
        m = _relax(
            u, d, dist, done, nxt, ring, cost, to_ring, side_r, side_c, steps, dest, unit,
            improved,
        )  # fmt: skip
        for q in range(m):
            v = improved[q]
            _sift_up(hkey, hnode, size, dist[v], v)
            size += 1


@njit(cache=True, nogil=True)
def _settle_buckets(
    dist: np.ndarray,
    done: np.ndarray,
    nxt: np.ndarray,
    ring: np.ndarray,
    cost: np.ndarray,
    to_ring: np.ndarray,
    side_r: np.ndarray,
    side_c: np.ndarray,
    steps: np.ndarray,
    dest: int,
    unit: bool,
    width: float,
    n_buckets: int,
    node: np.ndarray,
    link: np.ndarray,
) -> None:
    """flow_field's settling from a ring of ``n_buckets`` (a power of two) buckets of
    ``width``, each a linked list of cells (a cell is in the bucket of every distance it
    was given that fell in a new bucket; entries of settled cells are skipped). A cell is
    settled at its current distance, which is final once its bucket comes up. Every array
    is in the padded layout (:func:`pad_grid`). The entries go in ``node`` (the cell) and
    ``link`` (the next entry of its bucket), each of at least 8 * padded cells + 1: one per
    improved edge."""
    if node.shape[0] <= 8 * dist.shape[0] or link.shape[0] <= 8 * dist.shape[0]:
        raise ValueError("flow_field: node and link need 8 * padded cells + 1 entries")
    if n_buckets < 1 or n_buckets & (n_buckets - 1):
        raise ValueError("flow_field: the bucket ring's size must be a power of two")
    mask = n_buckets - 1
    head = np.full(n_buckets, -1, dtype=np.int64)
    node[0] = dest
    link[0] = -1
    head[0] = 0
    used = 1
    pending = 1
    improved = np.empty(to_ring.shape[0], dtype=np.int64)
    b = 0  # the bucket being emptied: distances in [b * width, (b + 1) * width)
    while pending:
        slot = b & mask
        e = head[slot]
        if e < 0:
            b += 1
            continue
        head[slot] = link[e]
        pending -= 1
        u = node[e]
        if done[u]:
            continue
        m = _relax(
            u, dist[u], dist, done, nxt, ring, cost, to_ring, side_r, side_c, steps, dest,
            unit, improved,
        )  # fmt: skip
        for q in range(m):
            v = improved[q]
            s = int(dist[v] / width) & mask
            node[used] = v
            link[used] = head[s]
            head[s] = used
            used += 1
            pending += 1


@njit(cache=True, nogil=True, inline="always")
def _sift_up(hkey: np.ndarray, hnode: np.ndarray, size: int, key: float, node: int) -> None:
    """Insert (key, node) into the heap of ``size`` entries (ties: lower node first)."""
    i = size
    while i > 0:
        parent = (i - 1) >> 1
        pk = hkey[parent]
        if pk < key or (pk == key and hnode[parent] <= node):
            break
        hkey[i] = pk
        hnode[i] = hnode[parent]
        i = parent
    hkey[i] = key
    hnode[i] = node


@njit(cache=True, nogil=True, inline="always")
def _sift_down(hkey: np.ndarray, hnode: np.ndarray, size: int) -> None:
    """After popping the root: move the last entry (index ``size``) into place."""
    key = hkey[size]
    node = hnode[size]
    i = 0
    while True:
        c = 2 * i + 1
        if c >= size:
            break
        if c + 1 < size and (
            hkey[c + 1] < hkey[c] or (hkey[c + 1] == hkey[c] and hnode[c + 1] < hnode[c])
        ):
            c += 1
        if key < hkey[c] or (key == hkey[c] and node <= hnode[c]):
            break
        hkey[i] = hkey[c]
        hnode[i] = hnode[c]
        i = c
    hkey[i] = key
    hnode[i] = node
