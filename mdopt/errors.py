"""The errors mdopt shows to its users.

Every exception here carries a message meant for a person: it names the bad value and,
where there is a choice, the valid ones. The CLI prints it on one line and exits non-zero;
nothing below the CLI prints or exits. Each inherits from a built-in too, so callers can
catch either ``MdoptError`` or the familiar ``ValueError``/``LookupError``.
"""

from __future__ import annotations

from collections.abc import Iterable


class MdoptError(Exception):
    """Base of every error meant for the user."""


class ConfigError(MdoptError, ValueError):
    """A configuration value is invalid."""


class SpaceError(ConfigError):
    """A search-space specification or override is invalid; the message names the parameter."""


class UnknownNameError(MdoptError, LookupError):
    """A name (system, optimiser, executor, parameter...) is not among the valid choices."""

    def __init__(self, kind: str, name: object, choices: Iterable[str]) -> None:
        self.kind = kind
        self.name = name
        self.choices = sorted(choices)
        listed = ", ".join(self.choices) or "(none installed)"
        super().__init__(f"unknown {kind} {name!r}; choose one of: {listed}")


class PluginError(MdoptError):
    """A plugin is broken: a bad registration, a duplicate name, a failed import."""


class OptimizerError(MdoptError):
    """The optimiser library failed: the message names the optimiser and what it raised."""


class EvaluationError(MdoptError):
    """Evaluations failed beyond what the run tolerates."""


class ResumeError(MdoptError):
    """A run cannot be resumed from the given directory."""


class StorageError(MdoptError, OSError):
    """A file of the run cannot be written or created: a full disk, a read-only directory."""

    @classmethod
    def of(cls, error: OSError, doing: str) -> "StorageError":
        """The system's reason, then what failed: ``no space left on device writing PATH``."""
        if isinstance(error, StorageError):
            return error
        return cls(f"{(error.strerror or type(error).__name__).lower()} {doing}")


class FetchError(MdoptError, OSError):
    """A data file could not be downloaded, or what was downloaded failed its checksum."""


class NetworkError(MdoptError, ConnectionError):
    """A cluster or server the config names cannot be reached; the message names the address."""


class TrackingError(MdoptError):
    """The MLflow store refused a read or a write: the message names the run and what MLflow said."""
