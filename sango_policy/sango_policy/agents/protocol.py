"""The one interface every agent follows, learned or planned.

The evaluator, the renderer, the demonstrations and the analysis scripts drive any agent
through :meth:`Agent.act`: a planner reads the world's simulator and groups, a learned policy
reads the observation the world built for it (with the ObservationConfig it declares).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from sango_sim.simulator import Simulator

    from ..observation import ObservationConfig
    from ..world import SangoWorld

Observation = dict[str, NDArray[np.float32]]


class Agent(Protocol):
    name: str

    @property
    def observation(self) -> ObservationConfig | None:
        """The ObservationConfig the agent's observations must be built with (None: it does
        not read observations)."""
        ...

    def reset(self, sim: Simulator) -> None:
        """A new episode starts in ``sim``."""
        ...

    def act(self, world: SangoWorld, obs: Observation) -> int:
        """The king move (0-8) for the current step."""
        ...
