"""The fast DBSCAN against scikit-learn: properties, parameter checks, large inputs, memory."""

import importlib
import os
import subprocess
import sys
import time
import tracemalloc
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from sango_grouping.config import GroupingError
from sango_grouping.dbscan import dbscan, dbscan_sklearn
from sango_tools.bench_grouping import bench_grouping, crowd_points, same_partition

# `sango_grouping.dbscan` is the function once the package is imported; this is the module.
dbscan_module = importlib.import_module("sango_grouping.dbscan")

# Coordinates and radii are multiples of 1/16 of modest size, so every squared distance is
# exact in float64 and "distance <= eps" means the same to both implementations, however
# scikit-learn computes it. That lets the strategies put points exactly eps apart.
SIXTEENTHS = st.integers(-160, 160).map(lambda v: v / 16)
EPS_SIXTEENTHS = st.integers(4, 40).map(lambda v: v / 16)
MIN_SAMPLES = st.integers(1, 6)


@pytest.fixture(autouse=True, scope="module")
def _single_threaded_sklearn() -> Iterator[None]:
    # sklearn's brute-force neighbours (n <= 11) start OpenMP threads, which takes tens of ms
    # per call when the two cores are busy; one thread keeps these tests quick. sklearn is
    # imported first so that its OpenMP runtime is loaded and seen by threadpoolctl.
    importlib.import_module("sklearn.cluster")
    with threadpool_limits(limits=1):
        yield


@contextmanager
def dense_max_n(value: int) -> Iterator[None]:
    """Force the dense (huge value) or the k-d tree (0) branch of the fast path."""
    saved = dbscan_module.DENSE_MAX_N
    dbscan_module.DENSE_MAX_N = value
    try:
        yield
    finally:
        dbscan_module.DENSE_MAX_N = saved


def same_up_to_renaming(a: NDArray[np.int64], b: NDArray[np.int64]) -> bool:
    forward: dict[int, int] = {}
    backward: dict[int, int] = {}
    for x, y in zip(a.tolist(), b.tolist(), strict=True):
        if forward.setdefault(x, y) != y or backward.setdefault(y, x) != x:
            return False
    return True


def check_against_sklearn(points: NDArray[np.float64], eps: float, min_samples: int) -> None:
    """Both fast branches must agree with scikit-learn as far as DBSCAN defines the result."""
    ref_labels, ref_core = dbscan_sklearn(points, eps, min_samples)
    for branch in (10**9, 0):
        with dense_max_n(branch):
            labels, core = dbscan(points, eps, min_samples)
        assert labels.dtype == np.int64 and labels.shape == (len(points),)
        assert core.dtype == np.bool_ and core.shape == (len(points),)
        np.testing.assert_array_equal(core, ref_core)
        np.testing.assert_array_equal(labels == -1, ref_labels == -1)
        assert same_up_to_renaming(labels[core], ref_labels[core])
        # The one freedom DBSCAN leaves: a border point (not core, not noise) within eps of core
        # points of two clusters may join either. So only require that its cluster has a core
        # point within eps of it.
        sq_dist = ((points[:, None, :] - points[None, :, :]) ** 2).sum(axis=-1)
        for i in np.flatnonzero(~core & (labels >= 0)):
            own_cores = core & (labels == labels[i])
            assert (sq_dist[i, own_cores] <= eps * eps).any()
        # Every cluster has a core point.
        assert set(labels[labels >= 0].tolist()) == set(labels[core].tolist())


@st.composite
def grid_scenes(draw: st.DrawFn) -> tuple[NDArray[np.float64], float, int]:
    """Integer coordinates, so neighbours on the grid are exactly 1, sqrt(2), 2 apart."""
    coords = draw(st.lists(st.tuples(st.integers(-5, 5), st.integers(-5, 5)), max_size=50))
    eps = draw(st.sampled_from([1.0, 1.5, 2.0]))
    return np.array(coords, dtype=np.float64).reshape(-1, 2), eps, draw(MIN_SAMPLES)


@st.composite
def duplicate_scenes(draw: st.DrawFn) -> tuple[NDArray[np.float64], float, int]:
    """Few distinct positions, many people on each."""
    pool = draw(st.lists(st.tuples(SIXTEENTHS, SIXTEENTHS), min_size=1, max_size=6))
    picks = draw(st.lists(st.sampled_from(pool), max_size=40))
    return np.array(picks).reshape(-1, 2), draw(EPS_SIXTEENTHS), draw(MIN_SAMPLES)


@st.composite
def collinear_scenes(draw: st.DrawFn) -> tuple[NDArray[np.float64], float, int]:
    """Points on one line (duplicates included), spaced in whole steps along it."""
    base = np.array(draw(st.tuples(st.integers(-4, 4), st.integers(-4, 4))), dtype=np.float64)
    step = np.array(draw(st.sampled_from([(1, 0), (0, 1), (1, 1), (1, -1), (2, 1)])), float)
    steps = draw(st.lists(st.integers(-12, 12), max_size=30))
    points = base + np.array(steps, dtype=np.float64).reshape(-1, 1) * step
    eps = draw(
        st.sampled_from([1.0, 1.5, 2.0, float(np.hypot(*step)), 2 * float(np.hypot(*step))])
    )
    return points.reshape(-1, 2), eps, draw(MIN_SAMPLES)


@st.composite
def dyadic_scenes(
    draw: st.DrawFn, max_n: int, dim: int = 2
) -> tuple[NDArray[np.float64], float, int]:
    coords = draw(st.lists(st.tuples(*[SIXTEENTHS] * dim), max_size=max_n))
    return np.array(coords).reshape(-1, dim), draw(EPS_SIXTEENTHS), draw(MIN_SAMPLES)


@st.composite
def large_scenes(draw: st.DrawFn) -> tuple[NDArray[np.float64], float, int]:
    """A few hundred people at crowd density, snapped to 1/16 m."""
    n = draw(st.integers(100, 400))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    points = np.round(crowd_points(n, rng) * 16) / 16
    return points, draw(st.sampled_from([1.0, 1.5, 2.0])), draw(MIN_SAMPLES)


@settings(max_examples=600, deadline=None)
@given(grid_scenes())
def test_grid_points_exactly_eps_apart_match_sklearn(scene):
    check_against_sklearn(*scene)


@settings(max_examples=600, deadline=None)
@given(dyadic_scenes(max_n=60))
def test_scattered_points_match_sklearn(scene):
    check_against_sklearn(*scene)


@settings(max_examples=400, deadline=None)
@given(duplicate_scenes())
def test_duplicate_points_match_sklearn(scene):
    check_against_sklearn(*scene)


@settings(max_examples=400, deadline=None)
@given(collinear_scenes())
def test_collinear_points_match_sklearn(scene):
    check_against_sklearn(*scene)


@settings(max_examples=40, deadline=None)
@given(large_scenes())
def test_hundreds_of_points_match_sklearn(scene):
    check_against_sklearn(*scene)


@settings(max_examples=200, deadline=None)
@given(dyadic_scenes(max_n=40, dim=4))
def test_four_dimensional_points_match_sklearn(scene):
    # The tracker clusters on (x, y, w*vx, w*vy) when use_velocity is set.
    check_against_sklearn(*scene)


@settings(max_examples=300, deadline=None)
@given(st.one_of(grid_scenes(), duplicate_scenes(), dyadic_scenes(max_n=60)))
def test_labels_are_numbered_like_sklearn(scene):
    # Stronger than the contract: clusters are numbered by their lowest core index and a
    # border point joins the lowest-numbered cluster reaching it, which is what sklearn does.
    points, eps, min_samples = scene
    np.testing.assert_array_equal(
        dbscan(points, eps, min_samples)[0], dbscan_sklearn(points, eps, min_samples)[0]
    )


@pytest.mark.parametrize("points", [np.empty((0, 2)), [], np.empty((0, 4))])
@pytest.mark.parametrize("implementation", [dbscan, dbscan_sklearn])
def test_empty_input_gives_empty_output(implementation, points):
    labels, core = implementation(points, 1.5, 3)
    assert labels.shape == (0,) and labels.dtype == np.int64
    assert core.shape == (0,) and core.dtype == np.bool_


@pytest.mark.parametrize("implementation", [dbscan, dbscan_sklearn])
def test_one_and_two_points(implementation):
    assert implementation([[0.0, 0.0]], 1.0, 1)[0].tolist() == [0]
    assert implementation([[0.0, 0.0]], 1.0, 2)[0].tolist() == [-1]
    labels, core = implementation([[0.0, 0.0], [1.0, 0.0]], 1.0, 2)
    assert labels.tolist() == [0, 0] and core.tolist() == [True, True]
    labels, core = implementation([[0.0, 0.0], [1.0, 0.0]], 0.99, 2)
    assert labels.tolist() == [-1, -1] and core.tolist() == [False, False]


def test_three_collinear_points_middle_is_core():
    labels, core = dbscan([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]], 1.5, 3)
    assert core.tolist() == [False, True, False]
    assert labels.tolist() == [0, 0, 0]


@pytest.mark.parametrize("implementation", [dbscan, dbscan_sklearn])
@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"eps": 0.0}, "eps"),
        ({"eps": -1.0}, "eps"),
        ({"eps": float("nan")}, "eps"),
        ({"eps": float("inf")}, "eps"),
        ({"eps": "1"}, "eps"),
        ({"min_samples": 0}, "min_samples"),
        ({"min_samples": -2}, "min_samples"),
        ({"min_samples": 2.5}, "min_samples"),
        ({"min_samples": True}, "min_samples"),
        ({"points": np.zeros(3)}, "points"),
        ({"points": np.zeros((2, 2, 2))}, "points"),
        ({"points": np.zeros((3, 0))}, "points"),
        ({"points": [[0.0, np.nan]]}, "points"),
        ({"points": [[0.0, np.inf]]}, "points"),
        ({"points": [[0.0, 1.0], [2.0]]}, "points"),
    ],
)
def test_bad_parameters_raise_value_error_naming_them(implementation, kwargs, name):
    args = {"points": np.zeros((3, 2)), "eps": 1.5, "min_samples": 3} | kwargs
    with pytest.raises(ValueError, match=name) as info:
        implementation(**args)
    assert isinstance(info.value, GroupingError)


def test_numpy_scalars_are_accepted():
    labels, _ = dbscan(np.zeros((3, 2)), np.float32(1.5), np.int64(3))
    assert labels.tolist() == [0, 0, 0]


def test_five_thousand_people_match_sklearn():
    points = crowd_points(5000, np.random.default_rng(7))
    fast = dbscan(points, 1.5, 3)
    reference = dbscan_sklearn(points, 1.5, 3)
    np.testing.assert_array_equal(fast[1], reference[1])
    np.testing.assert_array_equal(fast[0] == -1, reference[0] == -1)
    assert same_up_to_renaming(fast[0][fast[1]], reference[0][reference[1]])
    assert same_partition(points, 1.5, fast, reference)
    assert fast[1].sum() > 100, "the scene should have many groups"


def test_ten_thousand_people_without_a_square_matrix():
    n = 10_000
    points = crowd_points(n, np.random.default_rng(3))
    dbscan(points, 1.5, 3)  # warm-up outside the measurement
    tracemalloc.start()
    try:
        dbscan(points, 1.5, 3)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 0.02 * n * n * 8, f"peak {peak / 1e6:.1f} MB looks like an n x n array"


def test_ten_thousand_people_are_fast():
    points = crowd_points(10_000, np.random.default_rng(4))
    best = float("inf")
    for _ in range(3):
        start = time.perf_counter()
        dbscan(points, 1.5, 3)
        best = min(best, time.perf_counter() - start)
    # The target is 50 ms (see the bench); the bound is loose so a busy machine does not fail.
    assert best < 0.25


def test_same_partition_tolerates_only_ambiguous_border_points():
    # Cores (0, 0) and (2, 0) each have four neighbours; (1, 0) is a border point of both.
    points = np.array(
        [[0, 0], [-1, 0], [0, 1], [0, -1], [1, 0], [2, 0], [3, 0], [2, 1], [2, -1]], float
    )
    labels, core = dbscan(points, 1.0, 4)
    assert np.flatnonzero(core).tolist() == [0, 5]
    assert labels.tolist() == [0, 0, 0, 0, 0, 1, 1, 1, 1]
    check_against_sklearn(points, 1.0, 4)
    other_side = labels.copy()
    other_side[4] = 1
    assert same_partition(points, 1.0, (labels, core), (other_side + 3, core))
    moved = labels.copy()
    moved[2] = 1  # (0, 1) only touches the first core
    assert not same_partition(points, 1.0, (labels, core), (moved, core))


def test_bench_reports_every_size():
    result = bench_grouping(sizes=(10, 200), seed=1, repeats=2)
    assert [row["n"] for row in result["rows"]] == [10, 200]
    for row in result["rows"]:
        assert set(row) == {"n", "sango_us", "sklearn_us", "speedup", "same_partition"}
        assert row["same_partition"] is True
        assert row["sango_us"] > 0 and row["speedup"] == row["sklearn_us"] / row["sango_us"]


def test_core_modules_import_without_rclpy_or_sklearn():
    code = (
        "import sys\n"
        "sys.modules['rclpy'] = None\n"
        "import sango_grouping, sango_tools.bench_grouping\n"
        "assert 'sklearn' not in sys.modules, 'sklearn is imported lazily'\n"
    )
    env = os.environ | {"PYTHONPATH": os.pathsep.join(p for p in sys.path if p)}
    subprocess.run([sys.executable, "-c", code], check=True, env=env, timeout=60)


def test_package_exports():
    package = importlib.import_module("sango_grouping")
    assert set(package.__all__) == {
        "dbscan",
        "dbscan_sklearn",
        "GroupingConfig",
        "Group",
        "GroupTracker",
        "GroupingError",
        "point_in_group_space",
    }
    assert package.dbscan is dbscan and package.dbscan_sklearn is dbscan_sklearn
    assert package.GroupingError is GroupingError and issubclass(GroupingError, ValueError)
