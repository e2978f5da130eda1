"""Catalogue tracks fetched on first use: the tables, the URL of every name, the cache, and each failure.

Nothing here touches the network: the files are generated from a shipped track and served
by ``http.server`` on 127.0.0.1, reached through ``MDOPT_TRACKS_URL``; the cache is a
temporary ``MDOPT_DATA_DIR``.
"""

from __future__ import annotations

import hashlib
import http.server
import logging
import os
import pickle
import re
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from urllib.parse import quote, unquote

import pytest
import yaml

from mdopt import ConfigError, FetchError, compose_config
from mdopt_racecar.system import RacecarSettings
from mdopt_racecar.track import load_track
from mdopt_racecar.track_catalogue import CATALOGUES, GITHUB_RAW
from mdopt_racecar.track_fetch import cache_path, fetch
from mdopt_racecar.track_source import TrackSource

MDOPT = str(Path(sys.executable).with_name("mdopt"))
HEX64 = re.compile(r"[0-9a-f]{64}")


def centerline_csv(scale: float = 1.0, width: float = 1.1) -> bytes:
    """The shipped spielberg as a catalogue file would hold it: a point every 0.4 m, F1TENTH/TUM columns."""
    track = load_track("spielberg")
    rows = ["# x_m,y_m,w_tr_right_m,w_tr_left_m"]
    rows += [f"{x * scale:.6f},{y * scale:.6f},{width:.3f},{width:.3f}" for x, y in zip(track.cx[::4], track.cy[::4])]
    return ("\n".join(rows) + "\n").encode()


def raceline_csv() -> bytes:
    """A race line in the TUM format of the F1TENTH racelines (semicolon-separated, two header lines)."""
    track = load_track("spielberg")
    rows = ["# 0.0", "# s_m; x_m; y_m; psi_rad; kappa_radpm; vx_mps; ax_mps2"]
    rows += [f"{s:.4f}; {x:.4f}; {y:.4f}; {p:.4f}; {k:.4f}; 5.0; 0.0"
             for s, x, y, p, k in zip(track.cs, track.cx, track.cy, track.cpsi, track.ckappa)][::5]
    return ("\n".join(rows) + "\n").encode()


def sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


class Mirror:
    """A directory-less HTTP mirror on 127.0.0.1: ``files`` maps URL paths to bytes; it logs each request."""

    def __init__(self) -> None:
        self.files: dict[str, bytes] = {}
        self.requests: list[str] = []
        mirror = self

        class Handler(http.server.BaseHTTPRequestHandler):
            def do_GET(self) -> None:  # noqa: N802 (http.server's name)
                path = unquote(self.path)
                mirror.requests.append(path)
                body = mirror.files.get(path)
                if body is None:
                    self.send_error(404)
                    return
                self.send_response(200)
                self.send_header("Content-Length", str(len(body)))
                self.end_headers()
                self.wfile.write(body)

            def log_message(self, *args: object) -> None:
                pass

        self.server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.base = f"http://127.0.0.1:{self.server.server_address[1]}"
        self.thread = threading.Thread(target=self.server.serve_forever, daemon=True)
        self.thread.start()

    def serve(self, catalogue: str, path: str, body: bytes) -> None:
        self.files[f"/{catalogue}/{path}"] = body

    def close(self) -> None:
        self.server.shutdown()
        self.server.server_close()


@pytest.fixture
def mirror(tmp_path, monkeypatch):
    served = Mirror()
    monkeypatch.setenv("MDOPT_TRACKS_URL", served.base)
    monkeypatch.setenv("MDOPT_DATA_DIR", str(tmp_path / "cache"))
    yield served
    served.close()


def closed_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def leftovers(directory: Path) -> list[Path]:
    """Files in the cache other than finished downloads (pooch's temporary files)."""
    return [p for p in directory.rglob("*") if p.is_file() and not p.name.endswith(".csv")]


# -- the tables ---------------------------------------------------------------------------------


def test_the_catalogues_hold_the_issues_tables():
    f1tenth, tum = CATALOGUES["f1tenth"], CATALOGUES["tum"]
    assert (len(f1tenth.centerlines), len(tum.centerlines), len(f1tenth.racelines)) == (23, 25, 3)
    for table in (f1tenth.centerlines, tum.centerlines, f1tenth.racelines):
        assert all(HEX64.fullmatch(h) for h in table.values())
    every = [*f1tenth.centerlines.values(), *tum.centerlines.values(), *f1tenth.racelines.values()]
    assert len(set(every)) == 51  # no hash pasted twice
    assert set(tum.names) - set(f1tenth.names) == {"Norisring", "Suzuka"} and set(f1tenth.names) < set(tum.names)
    assert set(f1tenth.racelines) == {"Spielberg", "Silverstone", "Monza"}
    assert f1tenth.commit == "b95c4eff766f6367d66b310ea20cd2c9563712c0"
    assert tum.commit == "e59595d1f3573b30d1ded6a08984935b957688e0"


@pytest.mark.parametrize("name", CATALOGUES["f1tenth"].names)
def test_every_f1tenth_name_maps_to_its_file_at_the_pinned_commit(name):
    folder = "Mexico City" if name == "MexicoCity" else name
    remote = CATALOGUES["f1tenth"].centerline(name)
    assert remote.path == f"{folder}/{name}_centerline.csv"
    assert remote.url() == (f"{GITHUB_RAW}/f1tenth/f1tenth_racetracks/b95c4eff766f6367d66b310ea20cd2c9563712c0/"
                            f"{quote(folder)}/{name}_centerline.csv")
    assert remote.url("http://mirror/base/") == f"http://mirror/base/f1tenth/{quote(folder)}/{name}_centerline.csv"
    assert remote.sha256 == CATALOGUES["f1tenth"].centerlines[name]
    raceline = CATALOGUES["f1tenth"].raceline(name)
    stem = "Melbourne_map" if name == "Melbourne" else name  # the repository names Melbourne's so
    assert raceline.path == f"{folder}/{stem}_raceline.csv"
    assert raceline.url("http://m") == f"http://m/f1tenth/{quote(raceline.path)}"
    assert raceline.sha256 == CATALOGUES["f1tenth"].racelines.get(name)


@pytest.mark.parametrize("name", CATALOGUES["tum"].names)
def test_every_tum_name_maps_to_its_file_at_the_pinned_commit(name):
    remote = CATALOGUES["tum"].centerline(name)
    commit = "e59595d1f3573b30d1ded6a08984935b957688e0"
    assert remote.url() == f"{GITHUB_RAW}/TUMFTM/racetrack-database/{commit}/tracks/{name}.csv"
    assert remote.url("http://mirror") == f"http://mirror/tum/tracks/{name}.csv"


def test_mexico_city_lives_in_a_folder_with_a_space():
    assert CATALOGUES["f1tenth"].centerline("Mexico City").url().endswith("/Mexico%20City/MexicoCity_centerline.csv")
    assert CATALOGUES["f1tenth"].raceline("mexicocity").path == "Mexico City/MexicoCity_raceline.csv"


def test_an_unknown_name_names_the_close_match_and_the_list():
    with pytest.raises(ConfigError) as error:
        CATALOGUES["f1tenth"].centerline("Spielburg")
    message = str(error.value)
    assert "'Spielburg'" in message and "did you mean 'Spielberg'?" in message and "Zandvoort" in message
    assert "\n" not in message
    with pytest.raises(ConfigError, match="no race lines"):
        CATALOGUES["tum"].raceline("Spielberg")


# -- fetching -------------------------------------------------------------------------------------


@pytest.mark.parametrize("catalogue", sorted(CATALOGUES))
def test_every_catalogue_name_downloads_from_its_mirror_path(mirror, tmp_path, catalogue):
    body = centerline_csv()
    source = CATALOGUES[catalogue]
    for name in source.names:
        mirror.serve(catalogue, source.centerline(name).path, body)
    for name in source.names:
        remote = source.centerline(name)
        local = fetch(remote, sha256(body))
        assert local == tmp_path / "cache" / catalogue / remote.path and local.read_bytes() == body
    assert sorted(mirror.requests) == sorted(mirror.files)  # each file asked for once, at its own path


def test_a_download_is_cached_and_the_second_call_does_not_ask_the_server(mirror):
    body = centerline_csv()
    remote = CATALOGUES["f1tenth"].centerline("Spielberg")
    mirror.serve("f1tenth", remote.path, body)
    first = fetch(remote, sha256(body))
    second = fetch(remote, sha256(body))
    assert first == second == cache_path(remote) and first.read_bytes() == body
    assert mirror.requests == ["/f1tenth/Spielberg/Spielberg_centerline.csv"]
    assert leftovers(first.parents[2]) == []


def test_a_hash_mismatch_is_one_line_and_keeps_nothing(mirror):
    body = centerline_csv()
    remote = CATALOGUES["f1tenth"].centerline("Monza")
    mirror.serve("f1tenth", remote.path, body)
    with pytest.raises(FetchError) as error:
        fetch(remote)  # the catalogue's hash: the generated file cannot match it
    message = str(error.value)
    assert f"has SHA-256 {sha256(body)}, expected {remote.sha256}" in message and "\n" not in message
    assert "track.sha256=" in message
    assert not cache_path(remote).exists() and leftovers(cache_path(remote).parents[1]) == []


def test_a_wrong_file_placed_in_the_cache_is_replaced_or_removed(mirror):
    body = centerline_csv()
    remote = CATALOGUES["f1tenth"].centerline("Monza")
    target = cache_path(remote)
    target.parent.mkdir(parents=True)
    target.write_bytes(b"# x_m,y_m,w_tr_right_m,w_tr_left_m\nnot the file\n")
    mirror.serve("f1tenth", remote.path, body)
    assert fetch(remote, sha256(body)).read_bytes() == body  # replaced by the download whose hash matches
    target.write_bytes(b"stale")
    del mirror.files[f"/f1tenth/{remote.path}"]
    with pytest.raises(FetchError, match=r"HTTP 404.*removed the cached"):
        fetch(remote, sha256(body))
    assert not target.exists()


def test_a_404_names_the_url_the_cache_path_and_the_way_to_place_it_by_hand(mirror):
    remote = CATALOGUES["tum"].centerline("Suzuka")
    with pytest.raises(FetchError) as error:
        fetch(remote)
    message = str(error.value)
    assert "HTTP 404" in message and f"{mirror.base}/tum/tracks/Suzuka.csv" in message
    assert f"save {remote.url()} as {cache_path(remote)} by hand" in message and "\n" not in message
    assert not cache_path(remote).exists()


def test_an_unreachable_mirror_fails_within_ten_seconds(tmp_path, monkeypatch):
    monkeypatch.setenv("MDOPT_TRACKS_URL", f"http://127.0.0.1:{closed_port()}")
    monkeypatch.setenv("MDOPT_DATA_DIR", str(tmp_path))
    start = time.monotonic()
    with pytest.raises(FetchError, match="Connection refused") as error:
        fetch(CATALOGUES["f1tenth"].centerline("Spa"))
    assert time.monotonic() - start < 10 and "by hand" in str(error.value)


def test_a_cache_that_cannot_be_written_is_named(tmp_path, monkeypatch):
    blocked = tmp_path / "file"
    blocked.write_text("a file where the cache directory should be")
    monkeypatch.setenv("MDOPT_DATA_DIR", str(blocked))
    with pytest.raises(FetchError, match=f"cannot write f1tenth centerline Spa to the track cache {blocked}/"):
        fetch(CATALOGUES["f1tenth"].centerline("Spa"))


@pytest.mark.slow
def test_a_mirror_that_never_answers_times_out_within_ten_seconds(tmp_path, monkeypatch):
    with socket.socket() as silent:
        silent.bind(("127.0.0.1", 0))
        silent.listen()  # accepts connections (the kernel does) but never sends a byte
        monkeypatch.setenv("MDOPT_TRACKS_URL", f"http://127.0.0.1:{silent.getsockname()[1]}")
        monkeypatch.setenv("MDOPT_DATA_DIR", str(tmp_path))
        start = time.monotonic()
        with pytest.raises(FetchError, match="no answer within"):
            fetch(CATALOGUES["f1tenth"].centerline("Spa"))
        assert time.monotonic() - start < 10
    assert leftovers(tmp_path) == []


def test_a_file_without_a_listed_hash_is_fetched_with_a_warning(mirror, caplog):
    body = raceline_csv()
    remote = CATALOGUES["f1tenth"].raceline("Austin")
    assert remote.sha256 is None
    mirror.serve("f1tenth", remote.path, body)
    with caplog.at_level(logging.WARNING, logger="mdopt_racecar.track_fetch"):
        assert fetch(remote).read_bytes() == body
    (record,) = caplog.records
    assert "unverified" in record.getMessage() and sha256(body) in record.getMessage()


# -- the settings -----------------------------------------------------------------------------


def test_the_head_resolves_a_catalogue_track_to_a_cached_file_the_workers_read(mirror, monkeypatch):
    body, line = centerline_csv(), raceline_csv()
    f1tenth = CATALOGUES["f1tenth"]
    mirror.serve("f1tenth", f1tenth.centerline("Spielberg").path, body)
    mirror.serve("f1tenth", f1tenth.raceline("Spielberg").path, line)
    config = {"catalogue": "f1tenth", "name": "spielberg", "path": None, "scale": 1.0, "sha256": sha256(body),
              "raceline": "f1tenth"}
    with pytest.raises(FetchError, match="SHA-256"):  # the generated race line is not the catalogue's
        TrackSource.from_config(config)
    f1tenth_raceline = f1tenth.raceline("Spielberg")
    monkeypatch.setitem(f1tenth.racelines, "Spielberg", sha256(line))
    source = TrackSource.from_config(config)
    assert source.name == "Spielberg (f1tenth)" and source.path == str(cache_path(f1tenth.centerline("Spielberg")))
    assert source.raceline == str(cache_path(f1tenth_raceline)) and Path(source.raceline).read_bytes() == line
    monkeypatch.setenv("MDOPT_TRACKS_URL", f"http://127.0.0.1:{closed_port()}")  # a worker has no network
    track = pickle.loads(pickle.dumps(source)).load()
    assert track.name == "Spielberg (f1tenth)" and track.clength == pytest.approx(343.0, abs=0.5)


def test_a_csv_track_is_named_after_its_file_and_the_default_track_is_unchanged():
    assert TrackSource.from_config({"name": "spielberg", "path": "/maps/oval.csv", "scale": 2}).name == "oval"
    assert TrackSource.from_config({"name": "monza", "path": None, "scale": 1.0}) == TrackSource("monza")


@pytest.mark.parametrize(
    ("track", "message"),
    [
        ({"catalogue": "f1tenth", "name": "Spielberg", "scale": 0}, "track.scale must be a positive number"),
        ({"catalogue": "f1tenth", "name": "Spielberg", "sha256": "abc"}, "64 hex digits, got 'abc'"),
        ({"catalogue": "f1tenth", "name": "Spielberg", "path": "x.csv"}, "both name a track"),
        ({"catalogue": "tum", "name": "Spielberg", "raceline": "f1tenth"}, "with track=tum choose null"),
        ({"catalogue": "osm", "name": "Spielberg"}, "choose one of: f1tenth, tum"),
        ({"name": "spielberg", "raceline": "f1tenth"}, "needs a catalogue track"),
    ],
)
def test_bad_track_settings_are_refused_before_any_download(tmp_path, monkeypatch, track, message):
    monkeypatch.setenv("MDOPT_TRACKS_URL", f"http://127.0.0.1:{closed_port()}")
    monkeypatch.setenv("MDOPT_DATA_DIR", str(tmp_path))
    with pytest.raises(ConfigError, match=re.escape(message)):
        TrackSource.from_config(track)
    assert list(tmp_path.iterdir()) == []


def test_both_catalogue_groups_compose_and_a_file_placed_by_hand_is_used_offline(tmp_path, monkeypatch):
    monkeypatch.setenv("MDOPT_TRACKS_URL", f"http://127.0.0.1:{closed_port()}")  # no network at all
    monkeypatch.setenv("MDOPT_DATA_DIR", str(tmp_path))
    body = centerline_csv(scale=8.0, width=5.5)  # full scale, as a TUM file is
    placed = tmp_path / "tum" / "tracks" / "Spielberg.csv"
    placed.parent.mkdir(parents=True)
    placed.write_bytes(body)
    config = compose_config(["system=racecar", "track=tum", f"track.sha256={sha256(body)}"])
    assert config["track"]["catalogue"] == "tum" and config["track"]["scale"] == 0.125
    settings = RacecarSettings.from_config(config)
    assert settings.track == TrackSource("Spielberg (tum)", str(placed), 0.125)
    assert settings.track.load().clength == pytest.approx(343.0, abs=0.5)  # 8 x 0.125: the shipped length
    f1tenth = compose_config(["system=racecar", "track=f1tenth", "track.name=Zandvoort"])["track"]
    assert (f1tenth["catalogue"], f1tenth["name"], f1tenth["scale"], f1tenth["raceline"]) == (
        "f1tenth", "Zandvoort", 1.0, None)


# -- the command line ---------------------------------------------------------------------------


def mdopt(cwd: Path, env: dict[str, str], *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([MDOPT, *args], cwd=cwd, capture_output=True, text=True, timeout=600,
                          env={**os.environ, **env})


@pytest.mark.slow
@pytest.mark.e2e
def test_a_run_on_a_catalogue_track_downloads_once_in_the_head_and_replays_from_the_cache(mirror, tmp_path):
    body = centerline_csv()
    mirror.serve("f1tenth", CATALOGUES["f1tenth"].centerline("Spielberg").path, body)
    env = {"MDOPT_TRACKS_URL": mirror.base, "MDOPT_DATA_DIR": str(tmp_path / "cache")}
    done = mdopt(tmp_path, env, "system=racecar", "track=f1tenth", "track.name=Spielberg",
                 f"track.sha256={sha256(body)}", "budget=16", "num_workers=4", "tracking=none")
    assert done.returncode == 0, done.stderr
    assert mirror.requests == ["/f1tenth/Spielberg/Spielberg_centerline.csv"]  # once: not again in the workers
    (run_dir,) = [p.parent for p in (tmp_path / "outputs").glob("**/history.csv")]
    config = yaml.safe_load((run_dir / "config.yaml").read_text())
    assert config["track"]["catalogue"] == "f1tenth" and config["track"]["name"] == "Spielberg"
    assert 0 < yaml.safe_load((run_dir / "best.yaml").read_text())["objective"] < 240
    assert (run_dir / "race.png").stat().st_size > 10_000
    replay = mdopt(tmp_path, env, "racecar-replay", str(run_dir), "--out", str(tmp_path / "again"))
    assert replay.returncode == 0, replay.stderr
    assert (tmp_path / "again" / "race.png").exists() and len(mirror.requests) == 1  # from the cache


@pytest.mark.e2e
def test_an_unknown_catalogue_name_exits_2_with_one_line_before_any_run_directory(tmp_path):
    env = {"MDOPT_TRACKS_URL": f"http://127.0.0.1:{closed_port()}", "MDOPT_DATA_DIR": str(tmp_path / "cache")}
    done = mdopt(tmp_path, env, "system=racecar", "track=tum", "track.name=Suzuki", "tracking=none")
    assert done.returncode == 2 and "Traceback" not in done.stderr
    (line,) = done.stderr.strip().splitlines()
    assert "unknown tum track 'Suzuki' (did you mean 'Suzuka'?)" in line and "Norisring" in line
    assert not (tmp_path / "outputs").exists() and not (tmp_path / "cache").exists()


@pytest.mark.e2e
def test_an_offline_run_exits_non_zero_naming_the_url_and_the_cache(tmp_path):
    env = {"MDOPT_TRACKS_URL": f"http://127.0.0.1:{closed_port()}", "MDOPT_DATA_DIR": str(tmp_path / "cache")}
    done = mdopt(tmp_path, env, "system=racecar", "track=f1tenth", "track.name=Sochi", "tracking=none")
    assert done.returncode != 0 and "Traceback" not in done.stderr
    error = done.stderr.strip().splitlines()[-1]
    assert error.startswith("mdopt: error: cannot download f1tenth centerline Sochi") and "Connection refused" in error
    assert str(tmp_path / "cache" / "f1tenth" / "Sochi" / "Sochi_centerline.csv") in error
    assert not (tmp_path / "outputs").exists()


@pytest.mark.e2e
def test_racecar_tracks_lists_the_built_in_tracks_and_both_catalogues_with_the_cache(tmp_path):
    cache = tmp_path / "cache"
    placed = cache / "tum" / "tracks" / "Spielberg.csv"  # a file placed by hand, full scale as TUM's are
    placed.parent.mkdir(parents=True)
    placed.write_bytes(centerline_csv(scale=12.6, width=5.5))
    done = mdopt(tmp_path, {"MDOPT_DATA_DIR": str(cache)}, "racecar-tracks")
    assert done.returncode == 0, done.stderr
    rows = [tuple(line.split(None, 1)) for line in done.stdout.splitlines() if line.startswith("  ")]
    assert len(rows) == 3 + 23 + 25
    assert ("spielberg", "343.0 m   shipped") in rows and ("monza", "446.0 m   shipped") in rows
    assert ("Zandvoort", "not cached") in rows and ("Suzuka", "not cached") in rows
    f1tenth, tum = [row for name, row in rows if name == "Spielberg"]
    assert f1tenth == "not cached"
    assert re.fullmatch(r"4321\.\d m   cached, SHA-256 differs from the catalogue's", tum)
    assert "github.com/f1tenth/f1tenth_racetracks at b95c4ef" in done.stdout and "LGPL-3.0" in done.stdout
    assert f"cache: {cache}" in done.stdout
