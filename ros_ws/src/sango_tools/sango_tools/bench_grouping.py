"""Timing of the fast `dbscan` against scikit-learn on crowd-like random points."""

import json
import time
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from sango_grouping.dbscan import CoreMask, Labels, dbscan, dbscan_sklearn

CROWD_DENSITY_PER_M2 = 0.5
"""People per square metre of the benchmark crowds; the square grows with sqrt(n) to keep it."""

EPS_M = 1.5
"""DBSCAN radius of the benchmark, the `GroupingConfig` default."""

MIN_SAMPLES = 3
"""DBSCAN min_samples of the benchmark, the `GroupingConfig` default."""

BATCH_S = 0.08
"""Target duration of one timed batch of calls; the best of `BATCHES` batches is reported."""

BATCHES = 3
"""Timed batches per implementation and size, alternating between the two."""


def crowd_points(n: int, rng: np.random.Generator) -> NDArray[np.float64]:
    """`n` points uniform in a square of side sqrt(n / CROWD_DENSITY_PER_M2) metres."""
    side = float(np.sqrt(n / CROWD_DENSITY_PER_M2))
    return rng.uniform(0.0, side, size=(n, 2))


def bench_grouping(
    sizes: Sequence[int] = (10, 30, 75, 300, 3000, 10000),
    seed: int = 0,
    repeats: int | None = None,
) -> dict[str, list[dict[str, float | int | bool]]]:
    """Per-call time of `dbscan` and of scikit-learn on the same crowd points for each size.

    `repeats` fixes the calls per timed batch; None picks them so a batch takes ~`BATCH_S`.
    Both run on one thread: scikit-learn's brute-force neighbours (n <= 11) otherwise start
    OpenMP threads, which on a busy machine costs tens of milliseconds and would flatter the
    speedup.
    Returns {"rows": [{"n", "sango_us", "sklearn_us", "speedup", "same_partition"}, ...]}
    with speedup = sklearn_us / sango_us.
    """
    # Imported here as only the benchmark and the reference need them; sklearn first, so that
    # threadpoolctl sees the OpenMP runtime it loads.
    import sklearn.cluster  # noqa: F401
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):
        rows = [_bench_row(int(n), seed, repeats) for n in sizes]
    return {"rows": rows}


def _bench_row(n: int, seed: int, repeats: int | None) -> dict[str, float | int | bool]:
    # Points depend on (seed, n) only, so a row does not change with the other sizes asked for.
    pts = crowd_points(n, np.random.default_rng([seed, n]))

    def fast() -> tuple[Labels, CoreMask]:
        return dbscan(pts, EPS_M, MIN_SAMPLES)

    def reference() -> tuple[Labels, CoreMask]:
        return dbscan_sklearn(pts, EPS_M, MIN_SAMPLES)

    same = same_partition(pts, EPS_M, fast(), reference())
    sango_us, sklearn_us = _best_per_call_us((fast, reference), repeats)
    return {
        "n": n,
        "sango_us": sango_us,
        "sklearn_us": sklearn_us,
        "speedup": sklearn_us / sango_us,
        "same_partition": same,
    }


def same_partition(
    points: NDArray[np.float64],
    eps: float,
    result_a: tuple[Labels, CoreMask],
    result_b: tuple[Labels, CoreMask],
) -> bool:
    """Whether two DBSCAN results agree up to renaming clusters.

    Core sets and noise sets must be equal, and the partition must be the same on core points
    and on border points whose core neighbours all lie in one cluster. A border point within
    eps of cores of two clusters may go to either: DBSCAN does not define which.
    """
    labels_a, core_a = result_a
    labels_b, core_b = result_b
    if not (np.array_equal(core_a, core_b) and np.array_equal(labels_a < 0, labels_b < 0)):
        return False
    n = labels_a.shape[0]
    if n == 0:
        return True
    pairs = cKDTree(points).query_pairs(eps, output_type="ndarray")
    src = pairs.ravel()
    dst = pairs[:, ::-1].ravel()
    to_core = ~core_a[src] & core_a[dst]
    border = src[to_core]
    cluster = labels_a[dst[to_core]]
    lowest = np.full(n, n, np.int64)
    highest = np.full(n, -1, np.int64)
    np.minimum.at(lowest, border, cluster)
    np.maximum.at(highest, border, cluster)
    ambiguous = (highest >= 0) & (lowest != highest)
    compared = core_a | ((labels_a >= 0) & ~ambiguous)
    return _same_up_to_renaming(labels_a[compared], labels_b[compared])


def _same_up_to_renaming(a: Labels, b: Labels) -> bool:
    n_pairs = np.unique(np.stack((a, b)), axis=1).shape[1]
    return n_pairs == np.unique(a).size == np.unique(b).size


def _best_per_call_us(
    calls: Sequence[Callable[[], object]], repeats: int | None
) -> tuple[float, ...]:
    """Best per-call microseconds of each callable over `BATCHES` alternating batches."""
    counts = []
    for call in calls:
        start = time.perf_counter()
        call()  # warm-up, and the estimate for the batch size
        once_s = max(time.perf_counter() - start, 1e-7)
        counts.append(
            repeats if repeats is not None else max(1, min(20_000, int(BATCH_S / once_s)))
        )
    best = [float("inf")] * len(calls)
    for _ in range(BATCHES):
        for k, (call, count) in enumerate(zip(calls, counts, strict=True)):
            start = time.perf_counter()
            for _ in range(count):
                call()
            best[k] = min(best[k], (time.perf_counter() - start) / count * 1e6)
    return tuple(best)


def main() -> None:
    """Print `bench_grouping()` as JSON (the sango CLI wires its own command)."""
    print(json.dumps(bench_grouping(), indent=2))


if __name__ == "__main__":
    main()
