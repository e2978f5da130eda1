"""A directory of its own for every run, even for runs started in the same second.

Hydra names a run's directory after the time to the second; two runs started together
would share it, each overwriting the other's files. So the command makes the directory
before Hydra does: the one named, or, if another run has made that one already, the
first free of ``NAME-2``, ``NAME-3``... A directory the user named is used as it is.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from .errors import StorageError


def claim(path: Path) -> Path:
    """Create and return ``path``, or the first ``path-N`` no other run has created."""
    candidate, number = path, 1
    while True:
        try:
            candidate.mkdir(parents=True)  # exactly one process creates a given directory
            return candidate
        except FileExistsError:
            number += 1
            candidate = path.with_name(f"{path.name}-{number}")
        except OSError as error:
            raise StorageError.of(error, f"creating the run directory {candidate}") from None


def ensure(path: Path) -> Path:
    """Create ``path`` if needed (a directory the user named, or a run's to resume), and make
    sure files can be written in it, before Hydra writes its log there."""
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise StorageError.of(error, f"creating the run directory {path}") from None
    try:
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as error:
        raise StorageError.of(error, f"writing in the run directory {path}") from None
    return path
