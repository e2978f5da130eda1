"""mdopt: gradient-free multi-domain optimisation of autonomous systems.

Tune a system's physical, decision-making and control parameters jointly with Nevergrad's
optimisers, evaluating candidates in parallel workers that each hold their own simulator.

The names below are the whole public API: a plugin imports nothing else from mdopt (its
tests may use :mod:`mdopt.testing` too). Every other module is internal.
"""

from .errors import (
    ConfigError,
    EvaluationError,
    FetchError,
    MdoptError,
    NetworkError,
    OptimizerError,
    PluginError,
    ResumeError,
    SpaceError,
    StorageError,
    UnknownNameError,
)
from .cli import EXIT_FAILED, EXIT_INTERRUPTED, EXIT_USAGE, compose_config
from .conditional import Conditional
from .executors.base import Executor
from .executors.inflight import PooledExecutor
from .hookspecs import hookimpl
from .interrupts import interruptible
from .loop import GenerationReport
from .objectives import Constraint, Goals, Objective
from .optimizers.base import Optimizer, OptimizerSpec
from .parameters import Choice, Float, FloatVector, Integer, Parameter, Subspace
from .records import Command, ExecutorKind, OptimizerBackend, TrackerKind
from .report.records import GroupBest
from .registry import register_plugin
from .scenarios import Integers, Normal, OneOf, Quantity, Scenario, ScenarioSpace, Uniform
from .space import Params, SearchSpace
from .system import BestResult, Candidate, Evaluator, EvaluatorFactory, Outcome, System, SystemSetup
from .tracking.base import RunInfo, Tracker
from .version import __version__

__all__ = [
    "EXIT_FAILED",
    "EXIT_INTERRUPTED",
    "EXIT_USAGE",
    "BestResult",
    "Candidate",
    "Choice",
    "Command",
    "Conditional",
    "ConfigError",
    "Constraint",
    "EvaluationError",
    "Evaluator",
    "EvaluatorFactory",
    "Executor",
    "ExecutorKind",
    "FetchError",
    "Float",
    "FloatVector",
    "GenerationReport",
    "Goals",
    "GroupBest",
    "Integer",
    "Integers",
    "MdoptError",
    "NetworkError",
    "Normal",
    "Objective",
    "OneOf",
    "Optimizer",
    "OptimizerBackend",
    "OptimizerError",
    "OptimizerSpec",
    "Outcome",
    "Parameter",
    "Params",
    "PluginError",
    "PooledExecutor",
    "Quantity",
    "ResumeError",
    "RunInfo",
    "Scenario",
    "ScenarioSpace",
    "SearchSpace",
    "SpaceError",
    "StorageError",
    "Subspace",
    "System",
    "SystemSetup",
    "Tracker",
    "TrackerKind",
    "Uniform",
    "UnknownNameError",
    "__version__",
    "compose_config",
    "hookimpl",
    "interruptible",
    "register_plugin",
]
