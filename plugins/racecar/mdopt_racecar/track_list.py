"""``mdopt racecar-tracks``: the tracks a run can use, with their lengths and what is in the cache.

Lists the shipped layouts (``track=NAME``) and every catalogue track (``track=f1tenth`` or
``track=tum`` with ``track.name=NAME``). A catalogue track's length is shown once it is
cached, at the file's own scale (TUM files are full scale); nothing is downloaded.
"""

from __future__ import annotations

import argparse

from mdopt import MdoptError

from .track import load_track, load_track_csv, track_names
from .track_catalogue import CATALOGUES, Catalogue
from .track_fetch import cache_path, data_dir, file_sha256


def catalogue_rows(source: Catalogue) -> list[tuple[str, str, str]]:
    """(name, length, cache state) of each track of a catalogue, without touching the network."""
    rows = []
    for name in source.names:
        remote = source.centerline(name)
        path = cache_path(remote)
        if not path.is_file():
            rows.append((name, "", "not cached"))
            continue
        state = "cached" if file_sha256(path) == remote.sha256 else "cached, SHA-256 differs from the catalogue's"
        try:
            length = f"{load_track_csv(path, name=name).clength:.1f} m"
        except MdoptError:
            length, state = "", f"{state}; unreadable"
        rows.append((name, length, state))
    return rows


def lines() -> list[str]:
    out = ["built-in layouts, car scale (track=NAME):"]
    out += [f"  {name:<15} {load_track(name).clength:>9.1f} m   shipped" for name in track_names()]
    for source in CATALOGUES.values():
        out += ["", f"{source.name}: {source.title}, {source.licence}, github.com/{source.repository} at "
                    f"{source.commit[:7]} (track={source.name} track.name=NAME):"]
        out += [f"  {name:<15} {length:>11}   {state}" for name, length, state in catalogue_rows(source)]
    out += ["", f"cache: {data_dir()} (MDOPT_DATA_DIR); a run downloads a catalogue track it needs, once"]
    return out


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="mdopt racecar-tracks", description=__doc__.splitlines()[0])
    parser.parse_args(argv)
    print("\n".join(lines()))
    return 0
