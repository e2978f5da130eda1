"""The `mdopt` command under faults: concurrent first runs, a full disk, read-only directories.

Real CLI subprocesses, a real SQLite MLflow store, real tmpfs mounts (the tests run as root;
where mounting is refused they are skipped, saying so).
"""

from __future__ import annotations

import contextlib
import csv
import os
import pickle
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from mlflow.tracking import MlflowClient

pytestmark = pytest.mark.e2e  # the mdopt command in subprocesses, under faults
MDOPT = str(Path(sys.executable).with_name("mdopt"))
QUICK = ["system=uav_stub", "progress=none", "executor=serial"]


def start(cwd: Path, *args: str) -> subprocess.Popen[str]:
    env = {**os.environ, "HYDRA_FULL_ERROR": "0"}
    return subprocess.Popen([MDOPT, *args], cwd=cwd, env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def mdopt(cwd: Path, *args: str) -> subprocess.CompletedProcess[str]:
    process = start(cwd, *args)
    stdout, stderr = process.communicate(timeout=300)
    return subprocess.CompletedProcess(process.args, process.returncode, stdout, stderr)


@contextlib.contextmanager
def tmpfs(where: Path, size: str) -> Iterator[Path]:
    """A small tmpfs mounted at ``where`` for the test, unmounted after it whatever happens."""
    where.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)],
                             capture_output=True, text=True)
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {mounted.stderr.strip()}")
    try:
        yield where
    finally:
        subprocess.run(["umount", "-l", str(where)], check=False)


def remount(where: Path, options: str) -> None:
    subprocess.run(["mount", "-o", f"remount,{options}", str(where)], check=True)


@pytest.mark.slow
def test_four_concurrent_first_runs_in_a_fresh_directory_all_finish_and_are_all_recorded(tmp_path):
    processes = [start(tmp_path, *QUICK, "budget=16", f"seed={seed}") for seed in range(4)]
    results = [(p.wait(timeout=300), p.stderr.read()) for p in processes]  # type: ignore[union-attr]
    for code, stderr in results:
        assert code == 0 and "Traceback" not in stderr, stderr
    run_dirs = sorted(p.parent for p in (tmp_path / "outputs").glob("*/*/history.csv"))
    assert len(run_dirs) == 4  # one directory each, though started in the same second
    client = MlflowClient(tracking_uri=f"sqlite:///{tmp_path / 'mlflow.db'}")
    runs = client.search_runs([client.get_experiment_by_name("uav_stub").experiment_id])
    assert sorted(r.data.tags["seed"] for r in runs) == ["0", "1", "2", "3"]
    assert all(r.info.status == "FINISHED" for r in runs)
    assert sorted(r.data.tags["run_dir"] for r in runs) == [str(d.resolve()) for d in run_dirs]
    assert not list(tmp_path.glob("*.tmp")) and not list(tmp_path.glob("outputs/*/*/.*.tmp"))


@pytest.mark.slow
def test_a_full_disk_stops_the_run_cleanly_with_its_last_good_checkpoint(tmp_path):
    with tmpfs(tmp_path / "disk", "160k") as disk:
        run_dir = disk / "run"
        args = [*QUICK, "budget=800", "tracking=none", "checkpoint_interval=0"]
        done = mdopt(tmp_path, *args, f"hydra.run.dir={run_dir}")
        assert done.returncode == 1, done.stderr
        (line,) = done.stderr.strip().splitlines()
        assert line.startswith(f"mdopt: error: no space left on device writing {run_dir}/"), line
        assert not [p.name for p in run_dir.iterdir() if p.name.endswith(".tmp")]
        with open(run_dir / "history.csv", newline="") as handle:
            text = handle.read()
        rows = list(csv.reader(text.splitlines()))
        assert text.endswith("\r\n") and all(len(row) == len(rows[0]) for row in rows)  # whole rows only
        kept = pickle.loads((run_dir / "checkpoint.pkl").read_bytes()).state.evaluations
        assert 0 < kept <= len(rows) - 1 < 800

        remount(disk, "size=16m")  # space again: the run continues from its last good checkpoint
        resumed = mdopt(tmp_path, f"resume={run_dir}")
        assert resumed.returncode == 0, resumed.stderr
        with open(run_dir / "history.csv", newline="") as handle:
            assert [int(r["index"]) for r in csv.DictReader(handle)] == list(range(800))


@pytest.mark.slow
def test_read_only_run_and_launch_directories_give_one_line(tmp_path):
    with tmpfs(tmp_path / "disk", "16m") as disk:
        done = mdopt(disk, *QUICK, "budget=8", "tracking=none", "hydra.run.dir=run")
        assert done.returncode == 0, done.stderr
        remount(disk, "ro")
        for args in ([f"resume={disk / 'run'}", "budget=16"], [*QUICK, "budget=8"]):
            refused = mdopt(disk, *args)
            assert refused.returncode != 0 and "Traceback" not in refused.stderr, refused.stderr
            (line,) = refused.stderr.strip().splitlines()
            assert line.startswith("mdopt: error: read-only file system"), line
