"""A SQLite MLflow store made once and whole, however many runs start at the same moment.

MLflow creates a SQLite store's schema when a client first uses it, in many steps (the
tables, then every Alembic migration): first runs started together collide in them, and
one interrupted half-way leaves a store every later run fails on. So a missing store is
built under a file lock, in a temporary file beside it, and renamed into place once
complete: a run finds no store or a whole one, never half of one.
"""

from __future__ import annotations

import os
from pathlib import Path

from ..errors import StorageError

_SQLITE = "sqlite:///"
_LOCK_TIMEOUT = 300.0  # seconds to wait for another process building the same store


def sqlite_path(uri: str) -> Path | None:
    """The file of a ``sqlite:///PATH`` tracking URI; None for any other kind of store."""
    return Path(uri[len(_SQLITE):]) if uri.startswith(_SQLITE) and uri != _SQLITE + ":memory:" else None


def ensure_sqlite_store(path: Path, artifact_root: Path) -> None:
    """Make sure ``path`` holds a complete MLflow store, building it if there is none yet."""
    from filelock import FileLock, Timeout

    if path.exists():
        return
    try:
        with FileLock(str(path.with_name(f".{path.name}.lock")), timeout=_LOCK_TIMEOUT):
            if not path.exists():  # another process may have built it while this one waited
                _build(path, artifact_root)
    except Timeout:
        raise StorageError(f"waited {_LOCK_TIMEOUT:.0f} s for another process creating the MLflow store {path}")
    except OSError as error:
        raise StorageError.of(error, f"creating the MLflow store {path} (choose another place with "
                                     "tracking.uri=sqlite:///PATH, or tracking=none)") from None


def _build(path: Path, artifact_root: Path) -> None:
    from mlflow.store.tracking.sqlalchemy_store import SqlAlchemyStore

    temporary = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        SqlAlchemyStore(f"{_SQLITE}{temporary}", artifact_root.resolve().as_uri()).engine.dispose()
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)
