"""Settings of the sim node itself (the simulated world's are ``sango_sim.config.SimConfig``).

Every field becomes a ROS parameter of the same name, with this doc, default and range;
every SimConfig field becomes one too (``people.n_dynamic``, ``lidar.range_m``, ...) with
the chosen scenario's value as default. World changes apply at the next episode.
"""

from __future__ import annotations

from dataclasses import dataclass

from sango_msgs_py.runtime import executor_param
from sango_sim.params import param, validate_fields
from sango_sim.scenarios import SCENARIOS


@dataclass(frozen=True)
class SimNodeConfig:
    """How the sim node steps, seeds and reports episodes."""

    scenario: str = param(
        "env-1",
        "scenario preset (sango scenarios) the world starts from",
        choices=tuple(SCENARIOS),
        read_only=True,
    )
    seed: int = param(
        0, "seed of the next episode; each later episode uses the next integer", low=0
    )
    rate_hz: float = param(
        10.0,
        "steps per second (wall clock); a step without a fresh cmd_move applies STAY",
        low=0.0,
        low_open=True,
        high=1000.0,
    )
    step_on_command: bool = param(
        False,
        "lockstep: step as soon as a cmd_move arrives for the "
        "published step; rate_hz then only paces steps with no "
        "command (STAY)",
    )
    autostart: bool = param(
        True,
        "step from the start; false waits for the ~/pause service (data: false)",
        read_only=True,
    )
    episode_start_delay_s: float = param(
        0.5,
        "wall time between publishing a new episode's "
        "map and goal_pose and its first step, so consumers "
        "can prepare (the policy plans its path field)",
        low=0.0,
        high=60.0,
    )
    auto_reset: bool = param(True, "start the next episode as soon as one ends")
    max_episodes: int = param(0, "pause after this many finished episodes (0: never pause)", low=0)
    pause_after_steps: int = param(
        0, "pause after this many steps since the last resume (0: never; for benchmarks)", low=0
    )
    publish_clock: bool = param(True, "publish the simulated time on /clock", read_only=True)
    executor: str = executor_param()

    def __post_init__(self) -> None:
        validate_fields(self)
