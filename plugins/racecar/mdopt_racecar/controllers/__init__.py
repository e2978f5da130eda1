"""Path-following controllers: each turns the car's state into [steering angle, speed] commands.

Each module holds one controller's numba step kernel and its frozen configuration;
:mod:`.table` lists them; each configuration names the step kernel the rollout calls.
"""

from ._config import ControllerConfig, KernelInputs
from ._path import RacePath
from .lqr import LQR
from .paper import PaperLQR, PaperStanley
from .pure_pursuit import PurePursuit
from .stanley import Stanley

__all__ = ["LQR", "ControllerConfig", "KernelInputs", "PaperLQR", "PaperStanley", "PurePursuit", "RacePath", "Stanley"]
