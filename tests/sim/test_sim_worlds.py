"""Blueprint conversion, COG halls and their errors."""

from dataclasses import replace

import numpy as np
import pytest
from PIL import Image

from sango_sim.config import WorldConfig
from sango_sim.errors import BlueprintError, ConfigError, PlacementError
from sango_sim.worlds import BOUNDARY, FREE, STATIC, WALL, GridMap
from sango_sim.worlds.blueprint import blueprint_to_cells, load_blueprint
from sango_sim.worlds.cog import build_cog_cells

BASE = WorldConfig(
    kind="mosang",
    blueprint="x.png",
    resolution_m=0.1,
    dilation_cells=0,
    min_wall_area_cells=0,
    min_free_area_m2=0.0,
)


def img(rows: list[str]) -> np.ndarray:
    """'#' wall (0), '.' floor (255); first string is the top image row."""
    return np.array([[0 if ch == "#" else 255 for ch in r] for r in rows], dtype=np.uint8)


def test_threshold_and_boundary_ring() -> None:
    grey = img(["....", ".#..", "...."])
    grey[0, 0] = 100  # darker than 128 -> wall, lighter than 90 -> floor
    cells = blueprint_to_cells(grey, BASE)
    assert cells.shape == (5, 6)
    assert (cells[0, :] == BOUNDARY).all() and (cells[:, -1] == BOUNDARY).all()
    inner = cells[1:-1, 1:-1][::-1]  # back to image orientation
    assert inner[1, 1] == WALL and inner[0, 0] == WALL
    cells90 = blueprint_to_cells(grey, replace(BASE, pixel_threshold=90))
    assert cells90[1:-1, 1:-1][::-1][0, 0] == FREE


def test_dilation_grows_walls_by_cells() -> None:
    grey = img(["......."] * 3 + ["...#..."] + ["......."] * 3)
    cells = blueprint_to_cells(grey, replace(BASE, dilation_cells=1))
    inner = cells[1:-1, 1:-1]
    assert (inner == WALL).sum() == 9
    cells2 = blueprint_to_cells(grey, replace(BASE, dilation_cells=2))
    assert (cells2[1:-1, 1:-1] == WALL).sum() == 25


def test_area_filters_drop_specks_and_fill_pockets() -> None:
    grey = img(["..........", ".#........", "......####", "......#..#", "......####"])
    cells = blueprint_to_cells(grey, replace(BASE, min_wall_area_cells=2))
    inner = cells[1:-1, 1:-1][::-1]
    assert inner[1, 1] == FREE  # one-cell speck dropped
    assert inner[3, 7] == FREE  # pocket kept without the free-area filter
    cells = blueprint_to_cells(grey, replace(BASE, min_wall_area_cells=2, min_free_area_m2=0.05))
    assert cells[1:-1, 1:-1][::-1][3, 7] == WALL  # 2-cell pocket = 0.02 m^2 < 0.05


def test_grid_scale_rescales() -> None:
    grey = np.full((100, 200), 255, dtype=np.uint8)
    cells = blueprint_to_cells(grey, replace(BASE, grid_scale=0.4))
    assert cells.shape == (40 + 2, 80 + 2)


def test_all_wall_is_an_error() -> None:
    with pytest.raises(BlueprintError, match="all wall"):
        blueprint_to_cells(np.zeros((10, 10), dtype=np.uint8), BASE)


def test_no_free_region_large_enough() -> None:
    with pytest.raises(BlueprintError, match="min_free_area_m2"):
        blueprint_to_cells(img(["...", "..."]), replace(BASE, min_free_area_m2=5.0))


@pytest.mark.parametrize(
    "content,match",
    [
        (None, "not found"),
        (b"this is not an image", "not an image"),
        ("truncated", "corrupt"),
    ],
)
def test_bad_blueprint_files(tmp_path, content, match) -> None:
    p = tmp_path / "bp.png"
    if content == "truncated":
        Image.fromarray(np.full((64, 64), 255, dtype=np.uint8)).save(p)
        data = p.read_bytes()
        p.write_bytes(data[: len(data) // 2])
    elif content is not None:
        p.write_bytes(content)
    with pytest.raises(BlueprintError, match=match) as exc:
        load_blueprint(p)
    assert str(p) in str(exc.value)


def test_jpeg_colour_blueprint(tmp_path) -> None:
    rgb = np.full((20, 30, 3), 255, dtype=np.uint8)
    rgb[5:8, :, :] = (200, 0, 0)  # dark red line: grey ~ 60 -> wall
    p = tmp_path / "bp.jpg"
    Image.fromarray(rgb).save(p, quality=95)
    cells = blueprint_to_cells(load_blueprint(p), BASE)
    assert (cells == WALL).sum() >= 30


def test_cog_keeps_free_space_connected() -> None:
    from scipy import ndimage

    cfg = WorldConfig(kind="cog", width_m=15, height_m=15, n_static=60)
    cells = build_cog_cells(cfg, np.random.default_rng(3))
    assert (cells == STATIC).sum() == 60
    _, n = ndimage.label(cells == FREE, structure=np.ones((3, 3)))
    assert n == 1


def test_cog_too_many_obstacles() -> None:
    cfg = WorldConfig(kind="cog", width_m=4, height_m=4, n_static=20)
    with pytest.raises(PlacementError, match="n_static"):
        build_cog_cells(cfg, np.random.default_rng(0))


@pytest.mark.parametrize(
    "field,value",
    [("grid_scale", 0.0), ("resolution_m", -1.0), ("dilation_cells", -1), ("kind", "maze")],
)
def test_bad_world_parameters_name_the_field(field, value) -> None:
    with pytest.raises(ConfigError, match=f"world.{field}"):
        replace(WorldConfig(), **{field: value})


def test_obstacle_distance_exact_for_squares() -> None:
    cells = np.zeros((5, 5), dtype=np.int8)
    cells[2, 2] = STATIC  # square [2,3] x [2,3] at 1 m cells
    g = GridMap(cells, 1.0)
    d, u = g.obstacle_distance(np.array([[0.5, 2.5], [3.6, 3.8], [2.5, 2.5]]))
    np.testing.assert_allclose(d, [1.5, np.hypot(0.6, 0.8), 0.0])
    np.testing.assert_allclose(u[0], [-1.0, 0.0])
