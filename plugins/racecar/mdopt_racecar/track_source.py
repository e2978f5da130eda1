"""Where a run's track comes from: a shipped layout, a centerline CSV, or a catalogue track.

The config's ``track`` group is resolved here once, on the head, before any worker starts:
a catalogue track (``track=f1tenth`` or ``track=tum`` with ``track.name=NAME``) is
downloaded or found in the cache (:mod:`.track_fetch`), and the settings carry only its
local path, so workers, local or on Ray, read a file and never download.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mdopt import ConfigError

from .track import Track, load_track, load_track_csv
from .track_catalogue import CATALOGUES, Catalogue, RemoteFile, catalogue


@dataclass(frozen=True)
class TrackSource:
    """The track to race, as picklable settings: a shipped name, or a centerline CSV with a scale.

    ``name`` is what pictures call the track: the shipped name, the CSV's file name, or
    ``"Spielberg (f1tenth)"`` for a catalogue track. ``raceline`` is the local path of the
    catalogue's race line when ``track.raceline`` asks for one (the race-line
    initialisation reads it).
    """

    name: str
    path: str | None = None
    scale: float = 1.0
    raceline: str | None = None

    @classmethod
    def from_config(cls, track: Mapping[str, Any]) -> "TrackSource":
        """Resolve the ``track`` config group; a catalogue file is fetched now if it is not cached."""
        name, path, scale = str(track.get("name", "spielberg")), track.get("path"), _scale(track.get("scale", 1.0))
        if track.get("catalogue") is None:
            if track.get("raceline") is not None:
                raise ConfigError(f"track.raceline={track['raceline']} needs a catalogue track, e.g. "
                                  "track=f1tenth track.name=Spielberg")
            return cls(Path(path).stem, str(path), scale) if path else cls(name, None, scale)
        source = catalogue(str(track["catalogue"]))
        if path:
            raise ConfigError(f"track.path={path} and track={source.name} both name a track; give one of them")
        from .track_fetch import check_sha256, fetch

        centerline = source.centerline(name)  # an unknown name fails here, with a close match
        sha256 = check_sha256(track.get("sha256"), "track.sha256")
        raceline = _raceline_file(track.get("raceline"), source, centerline.track)
        local = fetch(centerline, sha256)
        return cls(f"{centerline.track} ({source.name})", str(local), scale,
                   str(fetch(raceline)) if raceline else None)

    def load(self) -> Track:
        if self.path:
            return load_track_csv(self.path, self.scale, name=self.name)
        return load_track(self.name, self.scale)


def _scale(value: Any) -> float:
    try:
        scale = float(value)
    except (TypeError, ValueError):
        scale = math.nan
    if not (math.isfinite(scale) and scale > 0):
        raise ConfigError(f"track.scale must be a positive number, got {value!r}")
    return scale


def _raceline_file(value: Any, source: Catalogue, track: str) -> RemoteFile | None:
    """The catalogue race line ``track.raceline`` asks for, or None; it must be the track's own catalogue's."""
    if value is None:
        return None
    with_lines = [name for name, c in CATALOGUES.items() if c.raceline_pattern]
    if value != source.name or value not in with_lines:
        raise ConfigError(f"track.raceline={value!r} is not a race line of this track; with track={source.name} "
                          f"choose null{''.join(f' or {n}' for n in with_lines if n == source.name)}")
    return source.raceline(track)
