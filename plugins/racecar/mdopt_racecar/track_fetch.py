"""Downloading catalogue files once, into a user cache, checked against their SHA-256.

:func:`fetch` returns the local path of a :class:`~.track_catalogue.RemoteFile`. The first
call downloads it with pooch, which writes to a temporary file beside the target and
renames it only once the hash matches, so the cache never holds a half-written or wrong
file; later calls find it there and touch no network. Every failure is one line: a wrong
hash (the bad file is removed), or a download that did not happen (the message names the
URL, the cache path, and how to put the file there by hand).

Two environment variables steer it:

* ``MDOPT_DATA_DIR``: the cache directory (default ``pooch.os_cache("mdopt")``, e.g.
  ``~/.cache/mdopt``). A file lives at ``DIR/CATALOGUE/PATH``, e.g.
  ``DIR/f1tenth/Spielberg/Spielberg_centerline.csv``.
* ``MDOPT_TRACKS_URL``: a mirror's base URL; files are fetched from ``BASE/CATALOGUE/PATH``
  instead of the pinned GitHub commit, the same layout as the cache.
"""

from __future__ import annotations

import logging
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mdopt import ConfigError, FetchError

from .track_catalogue import RemoteFile

DATA_DIR_ENV = "MDOPT_DATA_DIR"
TRACKS_URL_ENV = "MDOPT_TRACKS_URL"
#: Seconds to wait for a connection, and for each read: an unreachable mirror fails fast.
TIMEOUT = (3.0, 5.0)

log = logging.getLogger(__name__)


def data_dir() -> Path:
    """The cache directory: ``MDOPT_DATA_DIR``, or the user cache directory pooch picks for mdopt."""
    configured = os.environ.get(DATA_DIR_ENV)
    if configured:
        return Path(configured).expanduser()
    import pooch

    return Path(pooch.os_cache("mdopt"))


def cache_path(remote: RemoteFile) -> Path:
    """Where ``remote`` is kept once downloaded (whether or not it is there yet)."""
    return data_dir() / remote.catalogue / remote.path


def check_sha256(value: Any, where: str) -> str | None:
    """``value`` as a lower-case SHA-256 hex digest, or None; a one-line error if it is not one."""
    if value is None:
        return None
    text = str(value).strip().lower()
    if not re.fullmatch(r"[0-9a-f]{64}", text):
        raise ConfigError(f"{where} must be a SHA-256 of 64 hex digits, got {value!r}")
    return text


def file_sha256(path: Path) -> str:
    import pooch

    return pooch.file_hash(str(path), alg="sha256")


def fetch(remote: RemoteFile, sha256: str | None = None) -> Path:
    """The local path of ``remote``, downloaded first if the cache lacks it.

    ``sha256`` replaces the catalogue's hash (for a mirror whose file differs); a file with
    neither is downloaded with a warning that it is unverified.
    """
    import pooch

    expected = sha256 or remote.sha256
    target = cache_path(remote)
    url = remote.url(os.environ.get(TRACKS_URL_ENV))
    downloader = _Downloader()
    logger, level = pooch.get_logger(), pooch.get_logger().level
    if expected is None:  # pooch would advise on its own API; the warning below says it for us
        logger.setLevel(logging.WARNING)
    try:
        pooch.retrieve(url, known_hash=f"sha256:{expected}" if expected else None, fname=target.name,
                       path=target.parent, downloader=downloader)
    except Exception as error:  # noqa: BLE001  # pooch and requests raise plain types: one line each
        raise _explain(error, remote, url, target, expected, downloader.sha256) from None
    finally:
        logger.setLevel(level)
    if expected is None and downloader.sha256 is not None:
        log.warning("%s from %s has no pinned SHA-256: using it unverified (its SHA-256 is %s)",
                    remote.label, url, downloader.sha256)
    return target


@dataclass
class _Downloader:
    """pooch's HTTP downloader with short timeouts; remembers the hash of what it fetched for the messages."""

    sha256: str | None = None

    def __call__(self, url: str, output_file: Any, pooch_obj: Any) -> None:
        import pooch

        pooch.HTTPDownloader(timeout=TIMEOUT, progressbar=False)(url, output_file, pooch_obj)
        self.sha256 = file_sha256(Path(output_file))


def _explain(error: Exception, remote: RemoteFile, url: str, target: Path, expected: str | None,
             got: str | None) -> Exception:
    """The one-line error for a failed :func:`fetch`, after removing a cached file that is wrong."""
    import requests

    if not isinstance(error, requests.RequestException) and isinstance(error, ValueError) and got:
        # pooch's hash check failed: its temporary file is gone; a stale cached file may not be
        return FetchError(f"{remote.label} from {url} has SHA-256 {got}, expected {expected}; not kept"
                          f"{_remove(target)}. If the file is right, give its hash (for a centerline: "
                          "track.sha256=HEX)")
    if isinstance(error, requests.RequestException):
        # a cached file pooch tried to replace did not match its hash: do not leave it to be used
        return FetchError(f"cannot download {remote.label} from {url}: {_reason(error)}{_remove(target)}; "
                          f"offline, save {remote.upstream} as {target} by hand (or set {TRACKS_URL_ENV} "
                          "to a mirror)")
    if isinstance(error, OSError):
        return FetchError(f"cannot write {remote.label} to the track cache {target.parent}: "
                          f"{error.strerror or error}; set {DATA_DIR_ENV} to a writable directory")
    return error


def _reason(error: Exception) -> str:
    """A short cause: the HTTP status, a timeout, or the socket's own words ("Connection refused")."""
    import requests

    if isinstance(error, requests.HTTPError) and error.response is not None:
        return f"HTTP {error.response.status_code} {error.response.reason}"
    if isinstance(error, requests.Timeout):
        return f"no answer within {TIMEOUT[0]:g} s to connect / {TIMEOUT[1]:g} s to read"
    found = re.search(r"\[Errno -?\d+\] ([^'\")\]]+)", str(error))
    if found:
        return found.group(1).strip()
    return type(error).__name__


def _remove(target: Path) -> str:
    if target.exists():
        target.unlink()
        return f" (removed the cached {target})"
    return ""
