"""The failure policy on worker processes: a worker killed mid-run loses no evaluation, and
on Ray, evaluations that raise, return NaN or hang are recorded as failed and the run goes on.

(The serial and local executors' handling of raising, NaN and hanging evaluations is in
test_run.py.) The Ray tests share one Ray instance, started in this process for the module:
an executor that finds Ray initialised uses it and leaves it running.
"""

from __future__ import annotations

import logging
import os
import signal
import time
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from mdopt.run import RunResult, run
from support import MARK, Background, marked
from support import history_rows as _rows
from support import history_without_times as _without_times

# Workers killed mid-run, on local processes and Ray (with the other Ray tests, one at a time).
pytestmark = [pytest.mark.e2e, pytest.mark.xdist_group("ray")]

BUDGET = 64


def _kill_one_worker_mid_run(
    tmp_path: Path, make_config: Any, executor: dict[str, Any], find_workers: Any, is_busy: Any = None,
) -> tuple[RunResult, int, set[int]]:
    """Run the slow system on two workers, SIGKILL one once the first generation is in (one
    that ``is_busy`` says is evaluating, if given), and return the result, the victim and
    every worker pid seen in the run. ``find_workers()`` gives the live workers: pid -> command."""
    params = make_config()["system"]["params"]
    run_dir = tmp_path / "run"
    background = Background(make_config(system={"name": "slow", "params": params}, budget=BUDGET,
                                        executor=executor), run_dir)
    background.wait_for_rows(8)
    deadline = time.monotonic() + 10  # workers of an earlier run may take a moment to exit
    while True:
        workers = find_workers()
        busy = [pid for pid, command in workers.items() if is_busy is None or is_busy(command)]
        if (len(workers) == 2 and busy) or time.monotonic() > deadline:
            break
        time.sleep(0.005)
    assert len(workers) == 2 and busy and background.running, workers
    seen = set(workers)
    victim = busy[0]
    os.kill(victim, signal.SIGKILL)
    while background.running:  # a replacement should appear while the run goes on
        seen |= set(find_workers())
        time.sleep(0.02)
    return background.wait(), victim, seen


def _assert_undisturbed(run_dir: Path, reference_dir: Path) -> None:
    rows = _rows(run_dir)
    assert [int(r["index"]) for r in rows] == list(range(BUDGET))  # each evaluation once, none lost
    assert not any(r["failed"] == "true" for r in rows)
    assert _without_times(run_dir) == _without_times(reference_dir)


@pytest.fixture
def reference(tmp_path: Path, make_config: Any) -> Path:
    """The undisturbed history: the `slow` system's evaluator without its sleep, run serially."""
    run(make_config(budget=BUDGET), tmp_path / "reference")
    return tmp_path / "reference"


def _children(parents: set[int]) -> dict[int, str]:
    """Live processes whose parent is one of ``parents``: pid -> command line."""
    found: dict[int, str] = {}
    for entry in os.scandir("/proc"):
        if not entry.name.isdigit():
            continue
        try:
            with open(f"/proc/{entry.name}/stat") as handle:
                fields = handle.read().rpartition(")")[2].split()
            if fields[0] == "Z" or int(fields[1]) not in parents:
                continue
            with open(f"/proc/{entry.name}/cmdline", "rb") as handle:
                found[int(entry.name)] = handle.read().replace(b"\0", b" ").decode(errors="replace").strip()
        except OSError:
            continue
    return found


@pytest.mark.parametrize("start_method", ["forkserver", "spawn"])
def test_a_killed_local_worker_is_replaced_and_its_evaluation_retried(
    tmp_path, make_config, monkeypatch, reference, start_method,
):
    if start_method == "spawn":  # fresh interpreters, children of this process and marked as it is
        mark = uuid.uuid4().hex
        monkeypatch.setenv(MARK, mark)  # inherited by the pool's worker processes

        def find_workers() -> dict[int, str]:
            return {pid: c for pid, c in marked(mark).items() if "spawn_main" in c and "resource_tracker" not in c}
    else:  # forks of this process's fork server (which may be older than this test)

        def find_workers() -> dict[int, str]:
            servers = {pid for pid, c in _children({os.getpid()}).items() if "multiprocessing.forkserver" in c}
            return _children(servers)

    executor = {"name": "local", "processes": 2, "start_method": start_method}
    result, victim, seen = _kill_one_worker_mid_run(tmp_path, make_config, executor, find_workers)
    assert result.status == "FINISHED" and result.evaluations == BUDGET
    _assert_undisturbed(tmp_path / "run", reference)
    assert victim in seen and len(seen) == 3  # two workers, and one started in the victim's place
    assert not find_workers()  # the pool is gone after the run


# -- on Ray -----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def ray_mark() -> Iterator[str]:
    """A Ray instance of two CPUs for this module's tests; yields the mark its processes carry."""
    import ray

    mark = uuid.uuid4().hex
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv(MARK, mark)
        ray.init(address="local", num_cpus=2, include_dashboard=False, logging_level=logging.WARNING)
    try:
        yield mark
    finally:
        ray.shutdown()


def _is_actor(command: str) -> bool:
    return command.startswith("ray::_Worker")


def test_a_killed_ray_worker_is_replaced_and_its_evaluation_retried(tmp_path, make_config, ray_mark, reference):
    def find_actors() -> dict[int, str]:
        return {pid: command for pid, command in marked(ray_mark).items() if _is_actor(command)}

    result, victim, seen = _kill_one_worker_mid_run(
        tmp_path, make_config, {"name": "ray"}, find_actors, lambda command: command.endswith(".evaluate")
    )
    assert result.status == "FINISHED" and result.evaluations == BUDGET
    _assert_undisturbed(tmp_path / "run", reference)
    assert victim in seen and len(seen) == 3  # two actors, and one started in the victim's place


def test_ray_records_raising_and_nan_evaluations_as_failed(tmp_path, make_config, ray_mark):
    params = make_config()["system"]["params"]
    config = make_config(system={"name": "flaky", "params": params}, budget=16)
    run(config, tmp_path / "serial")
    result = run({**config, "executor": {"name": "ray"}}, tmp_path / "ray")
    rows = _rows(tmp_path / "ray")
    assert result.status == "FINISHED" and len(rows) == 16
    assert rows[3]["failed"] == "true" and rows[3]["reason"] == "RuntimeError: deliberate failure on evaluation 3"
    assert rows[5]["failed"] == "true" and rows[5]["reason"] == "objective is nan"
    assert float(rows[3]["loss"]) == float(rows[5]["loss"]) == 99999.0
    assert [i for i, r in enumerate(rows) if r["failed"] == "true"] == [3, 5]
    assert _without_times(tmp_path / "ray") == _without_times(tmp_path / "serial")


def test_ray_kills_an_evaluation_past_eval_timeout_and_only_that_one(tmp_path, make_config, ray_mark):
    # A replacement actor takes longer than 0.5 s to start: its start-up must not count as evaluation time.
    params = make_config()["system"]["params"]
    config = make_config(system={"name": "hanging", "params": params}, budget=32)
    started = time.monotonic()
    result = run({**config, "executor": {"name": "ray", "eval_timeout": 0.5}}, tmp_path / "ray")
    assert time.monotonic() - started < 20  # not the 30 s the evaluation hangs for
    rows = _rows(tmp_path / "ray")
    assert result.status == "FINISHED" and len(rows) == 32
    assert rows[2]["reason"] == "timeout: evaluation ran past eval_timeout=0.5 s"
    assert [i for i, r in enumerate(rows) if r["failed"] == "true"] == [2]
    run({**config, "executor": {"name": "local", "processes": 2, "eval_timeout": 0.5}}, tmp_path / "local")
    assert _without_times(tmp_path / "ray") == _without_times(tmp_path / "local")
