"""Configuration of one simulated world: every parameter, its default and its range."""

from __future__ import annotations

from dataclasses import dataclass, field

from .errors import ConfigError
from .params import param, validate_fields

MAX_PEOPLE = 5000
"""The most people a world may hold (``people.n_dynamic``)."""
MAX_BEAMS = 4096
"""The most beams the LiDAR may have (``lidar.n_beams``)."""
MAX_WORLD_CELLS = 25_000_000
"""The most cells a world's grid may have: a blueprint's pixels (after ``grid_scale``), a COG
hall's width x height in cells."""


@dataclass(frozen=True)
class WorldConfig:
    """The static world: a MOSANG blueprint grid or a COG open hall."""

    kind: str = param(
        "cog",
        "world family: mosang (blueprint grid) or cog (open hall)",
        choices=("mosang", "cog"),
        read_only=True,
    )
    blueprint: str = param(
        "", "MOSANG blueprint: a shipped name (world-1..3) or an image path", read_only=True
    )
    pixel_threshold: int = param(
        128, "grey level (0-255) below which a pixel is wall", low=1, high=255, read_only=True
    )
    dilation_cells: int = param(
        1, "cells of wall thickening after thresholding", low=0, high=50, read_only=True
    )
    min_wall_area_cells: int = param(
        4, "wall specks smaller than this many cells are dropped", low=0, read_only=True
    )
    min_free_area_m2: float = param(
        1.0, "free pockets smaller than this become wall", low=0.0, read_only=True
    )
    grid_scale: float = param(
        1.0,
        "rescale factor of the blueprint image before conversion",
        low=0.0,
        low_open=True,
        high=10.0,
        read_only=True,
    )
    resolution_m: float = param(
        1.0, "cell size in metres (MOSANG 0.1, COG 1.0)", low=0.0, low_open=True, read_only=True
    )
    width_m: float = param(30.0, "COG hall width", low=0.0, low_open=True, read_only=True)
    height_m: float = param(30.0, "COG hall height", low=0.0, low_open=True, read_only=True)
    n_static: int = param(0, "COG square static obstacles placed at random", low=0, read_only=True)
    static_size_cells: int = param(
        1, "side of a COG static square, in cells", low=1, read_only=True
    )

    def __post_init__(self) -> None:
        validate_fields(self, "world.")
        if self.kind == "mosang" and not self.blueprint:
            raise ConfigError("world.blueprint must be set for a mosang world")
        if self.kind == "cog":
            cols, rows = self.width_m / self.resolution_m, self.height_m / self.resolution_m
            # The hall's grid as worlds/cog.py sizes it (a wall ring round it).
            fits = cols < MAX_WORLD_CELLS and rows < MAX_WORLD_CELLS  # finite: round() works
            if not (fits and (round(cols) + 2) * (round(rows) + 2) <= MAX_WORLD_CELLS):
                raise ConfigError(
                    f"world.width_m x world.height_m: {self.width_m:g} x {self.height_m:g} m at "
                    f"{self.resolution_m:g} m cells is over the {MAX_WORLD_CELLS:,} cells a world "
                    "may have"
                )


@dataclass(frozen=True)
class AgentConfig:
    """The robot: its size, its king-move step and its start/goal sampling."""

    radius_m: float = param(0.3, "robot radius for contact with people", low=0.0, low_open=True)
    step_cells: int = param(
        1, "cells moved per king move (diagonals move this in x and y)", low=1, high=20
    )
    min_start_goal_m: float = param(10.0, "minimum straight-line start-goal distance", low=0.0)
    goal_tolerance_m: float = param(
        0.5, "goal reached within this distance", low=0.0, low_open=True
    )
    clearance_m: float = param(
        0.5, "start, goal and the static path to the goal keep this from walls", low=0.0
    )


@dataclass(frozen=True)
class PeopleConfig:
    """Dynamic obstacles: how many, how they move, how they group."""

    n_dynamic: int = param(10, "number of people", low=0, high=MAX_PEOPLE)
    radius_m: float = param(0.3, "person radius", low=0.0, low_open=True, high=2.0)
    speed_min_mps: float = param(0.5, "slowest preferred walking speed", low=0.0, low_open=True)
    speed_max_mps: float = param(1.4, "fastest preferred walking speed", low=0.0, low_open=True)
    weight_astar: float = param(1.0, "share of people moved by noisy A*", low=0.0)
    weight_sfm: float = param(1.0, "share of people moved by the Social Force Model", low=0.0)
    weight_orca: float = param(1.0, "share of people moved by ORCA (RVO2)", low=0.0)
    walking_group_fraction: float = param(
        0.4, "share of people walking in groups", low=0.0, high=1.0
    )
    standing_group_fraction: float = param(
        0.2, "share of people in standing (chatting) groups", low=0.0, high=1.0
    )
    group_size_min: int = param(2, "smallest group", low=2, high=10)
    group_size_max: int = param(5, "largest group", low=2, high=10)
    astar_cost_noise: float = param(
        0.5, "noisy A*: uniform noise amplitude on cell costs", low=0.0
    )
    waypoint_noise_m: float = param(0.15, "noisy A*: jitter added to each waypoint", low=0.0)
    plan_cell_m: float = param(
        0.5, "people plan paths on a grid of this cell size", low=0.0, low_open=True
    )
    sfm_tau_s: float = param(
        0.5, "SFM relaxation time towards the desired velocity", low=0.0, low_open=True
    )
    sfm_a_people: float = param(2.0, "SFM person repulsion strength (m/s^2)", low=0.0)
    sfm_b_people_m: float = param(0.3, "SFM person repulsion range", low=0.0, low_open=True)
    sfm_a_wall: float = param(3.0, "SFM wall repulsion strength (m/s^2)", low=0.0)
    sfm_b_wall_m: float = param(0.2, "SFM wall repulsion range", low=0.0, low_open=True)
    orca_neighbor_dist_m: float = param(
        3.0, "ORCA neighbour search distance", low=0.0, low_open=True
    )
    orca_time_horizon_s: float = param(2.0, "ORCA time horizon", low=0.0, low_open=True)
    orca_max_neighbors: int = param(10, "ORCA neighbours considered", low=1)
    substep_s: float = param(
        0.25, "people integrate with steps no longer than this", low=0.0, low_open=True, high=1.0
    )
    react_to_robot: bool = param(
        False,
        "SFM and ORCA people avoid the robot as they avoid each other (off: the robot is "
        "invisible to people, CrowdNav's default)",
    )

    def __post_init__(self) -> None:
        validate_fields(self, "people.")
        if self.speed_min_mps > self.speed_max_mps:
            raise ConfigError("people.speed_min_mps must be <= people.speed_max_mps")
        if self.group_size_min > self.group_size_max:
            raise ConfigError("people.group_size_min must be <= people.group_size_max")
        if self.walking_group_fraction + self.standing_group_fraction > 1.0:
            raise ConfigError(
                "people.walking_group_fraction + people.standing_group_fraction must be <= 1"
            )
        if self.n_dynamic > 0 and self.weight_astar + self.weight_sfm + self.weight_orca <= 0:
            raise ConfigError("people.weight_astar/sfm/orca must not all be 0")


MAX_RANGE_M = 100.0
"""The longest LiDAR range a config may ask for: the scan samples every ray each half cell,
so the range sets the memory it takes (and real 2D LiDARs reach tens of metres)."""


@dataclass(frozen=True)
class LidarConfig:
    """The pseudo-LiDAR and the local view."""

    n_beams: int = param(360, "beams over 2*pi", low=1, high=MAX_BEAMS)
    range_m: float = param(8.0, "maximum range", low=0.0, low_open=True, high=MAX_RANGE_M)
    view_range_m: float = param(
        7.0,
        "people within this distance are in the local view",
        low=0.0,
        low_open=True,
        high=MAX_RANGE_M,
    )


@dataclass(frozen=True)
class SimConfig:
    """One simulated scenario: world, robot, people, sensor, time."""

    world: WorldConfig = field(default_factory=WorldConfig)
    agent: AgentConfig = field(default_factory=AgentConfig)
    people: PeopleConfig = field(default_factory=PeopleConfig)
    lidar: LidarConfig = field(default_factory=LidarConfig)
    dt_s: float = param(
        1.0,
        "simulated seconds per step (1 us to 60 s: a step is a whole number of nanoseconds on "
        "the graph's clock, and its stamps stay within a ROS time's range)",
        low=1e-6,
        high=60.0,
    )
    tau: int = param(200, "episode horizon in steps (timeout at t >= tau)", low=1)

    def __post_init__(self) -> None:
        validate_fields(self)
        # The robot's and the sensor's fields are checked as parts of a simulation (the
        # policy node models a real scan with a LidarConfig of any size, as it always did).
        validate_fields(self.agent, "agent.")
        validate_fields(self.lidar, "lidar.")
