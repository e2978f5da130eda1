"""How well the executors use a second core, and what each costs per evaluation.

1. Parallel efficiency on the race car (spielberg, pure pursuit, CMA, num_workers=24,
   tracking off): the loop time of a run (``RunResult.loop_seconds``: the generations
   only, without starting workers, Ray or the tracker) with one worker, T1, and with two,
   T2, both measured here, in turn within each repeat; efficiency = (T1 / T2) / 2, the median
   over the repeats. executor=local uses
   ``processes=1`` and ``2``, executor=ray a local instance of ``num_cpus=1`` and ``2``.
   Targets (issue 14): >= 0.88 for local, >= 0.8 for ray.
2. Per-evaluation overhead with a trivial evaluator (``mdopt.testing.quadratic_system``,
   microseconds per evaluation, registered in this process): the loop time per evaluation
   of serial, local and ray (two workers each), and the difference to serial, which is
   what the executor adds to each evaluation (pickling, pipes or Ray tasks, scheduling).

Medians of ``--repeats`` runs, after one warm-up run of each kind that is not counted (it
fills numba's and the OS's caches). The machine should be otherwise idle: check
``uptime`` first; each part ends saying how much CPU other processes took meanwhile.

    python benchmarks/bench_executors.py [--budget 960] [--repeats 3] [--overhead-budget 2400]
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import tempfile
import threading
import time
import uuid
from pathlib import Path
from typing import Any

RACECAR = ["system=racecar", "track=spielberg", "controller=pure_pursuit", "optimizer=cma", "num_workers=24",
           "tracking=none", "progress=none", "seed=0"]
QUADRATIC_PARAMS = {f"x{i}": {"subspace": ("physical", "decision", "control")[i % 3], "lower": -1.0, "upper": 1.0}
                    for i in range(6)}
ONE_AND_TWO = {
    "local": ({"name": "local", "processes": 1}, {"name": "local", "processes": 2}),
    "ray": ({"name": "ray", "num_cpus": 1}, {"name": "ray", "num_cpus": 2}),
}
TARGETS = {"local": 0.88, "ray": 0.8}


MARK = "MDOPT_BENCH_MARK"  # set for this process, so inherited by every worker and Ray process
TICK = os.sysconf("SC_CLK_TCK")


class Foreign:
    """How much CPU processes outside the benchmark took meanwhile: the machine's busy time
    (/proc/stat) less this process's and its workers' (which carry ``MARK``; sampled from
    /proc/PID/stat every 0.2 s, as Ray's are not all reaped by this process). Near 0 %, the
    machine was quiet and the numbers are sound."""

    def __enter__(self) -> "Foreign":
        self._cpu: dict[int, float] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._sample, daemon=True)
        usage = resource.getrusage(resource.RUSAGE_SELF)
        self._start = (_busy_seconds(), time.perf_counter(), usage.ru_utime + usage.ru_stime)
        self._thread.start()
        return self

    def _sample(self) -> None:
        needle = f"{MARK}={os.environ[MARK]}".encode()
        while not self._stop.wait(0.2):
            for entry in os.scandir("/proc"):
                try:
                    if entry.name.isdigit() and needle in open(f"/proc/{entry.name}/environ", "rb").read().split(b"\0"):
                        times = open(f"/proc/{entry.name}/stat").read().rpartition(")")[2].split()[11:13]
                        self._cpu[int(entry.name)] = (int(times[0]) + int(times[1])) / TICK
                except OSError:
                    continue

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()
        self._cpu.pop(os.getpid(), None)  # counted exactly below, for the whole of the part
        usage = resource.getrusage(resource.RUSAGE_SELF)
        own = usage.ru_utime + usage.ru_stime - self._start[2] + sum(self._cpu.values())
        self.cpu_seconds = max(0.0, _busy_seconds() - self._start[0] - own)
        self.share = self.cpu_seconds / (time.perf_counter() - self._start[1])

    def __str__(self) -> str:
        return f"other processes took {self.cpu_seconds:.1f} CPU-s meanwhile ({self.share:.0%} of one CPU)"


def _busy_seconds() -> float:
    user, nice, system, _idle, _iowait, irq, softirq, steal = map(int, open("/proc/stat").readline().split()[1:9])
    return (user + nice + system + irq + softirq + steal) / TICK


def compose(overrides: list[str]) -> dict[str, Any]:
    """The config the command line ``mdopt OVERRIDES`` would run, as plain containers."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_module
    from omegaconf import OmegaConf

    from mdopt.cli import CONFIG_MODULE, CONFIG_NAME, register_search_path

    register_search_path()
    with initialize_config_module(config_module=CONFIG_MODULE, version_base="1.3"):
        config = OmegaConf.to_container(hydra_compose(config_name=CONFIG_NAME, overrides=overrides), resolve=True)
    return config  # type: ignore[return-value]


def loop_seconds(config: dict[str, Any], executor: dict[str, Any], workdir: Path) -> float:
    from mdopt.run import run

    result = run({**config, "executor": executor}, Path(tempfile.mkdtemp(dir=workdir)), launch_dir=workdir)
    assert result.evaluations == config["budget"], result
    return result.loop_seconds


def median_seconds(config: dict[str, Any], executor: dict[str, Any], repeats: int, workdir: Path) -> float:
    loop_seconds(config, executor, workdir)  # warm-up
    return statistics.median(loop_seconds(config, executor, workdir) for _ in range(repeats))


def efficiency(budget: int, repeats: int, workdir: Path) -> None:
    config = compose([*RACECAR, f"budget={budget}"])
    print(f"1. parallel efficiency: racecar spielberg pure_pursuit CMA, budget {budget}, num_workers 24, "
          f"tracking off; loop time, median of {repeats}, T1 and T2 in turn; efficiency: the median of the "
          f"repeats' (T1 / T2) / 2")
    print(f"   {'executor':<10}{'T1 [s]':>9}{'T2 [s]':>9}{'speed-up':>10}{'efficiency':>12}{'target':>8}")
    for name, (one, two) in ONE_AND_TWO.items():
        loop_seconds(config, one, workdir), loop_seconds(config, two, workdir)  # warm-ups
        # In turn within each repeat, so a change of the machine's load meanwhile falls on both.
        pairs = [(loop_seconds(config, one, workdir), loop_seconds(config, two, workdir)) for _ in range(repeats)]
        t1, t2 = statistics.median(p[0] for p in pairs), statistics.median(p[1] for p in pairs)
        value = statistics.median(a / b / 2 for a, b in pairs)
        verdict = "ok" if value >= TARGETS[name] else "MISSED"
        print(f"   {name:<10}{t1:>9.2f}{t2:>9.2f}{t1 / t2:>10.2f}{value:>12.3f}{TARGETS[name]:>6.2f} {verdict}")
        print(f"   {'':<10}{budget / t1:>7.0f}/s{budget / t2:>7.0f}/s  evaluations per second", flush=True)


def overhead(budget: int, repeats: int, workdir: Path) -> None:
    from mdopt import hookimpl, register_plugin
    from mdopt.testing import quadratic_system

    class Plugin:
        @hookimpl
        def register_systems(self, register: Any) -> None:
            register(quadratic_system("quadratic"))

    register_plugin(Plugin(), "bench_executors")
    config = {
        "system": {"name": "quadratic", "params": QUADRATIC_PARAMS},
        "optimizer": {"backend": "nevergrad", "name": "RandomSearch", "popsize": None, "options": {}},
        "tracking": {"name": "none"}, "budget": budget, "num_workers": 24, "seed": 0, "penalty": 99999.0,
        "max_failure_rate": 0.5, "progress": "none", "space": {"freeze": []}, "checkpoint_interval": 1.0,
    }
    executors = {"serial": {"name": "serial"}, "local": {"name": "local", "processes": 2},
                 "ray": {"name": "ray", "num_cpus": 2}}
    print(f"\n2. per-evaluation overhead: trivial evaluator, RandomSearch, budget {budget}, num_workers 24, "
          f"2 workers, median of {repeats}")
    print(f"   {'executor':<10}{'loop [s]':>10}{'per eval [us]':>15}{'added to serial [us]':>22}{'x serial':>10}")
    serial = None
    for name, executor in executors.items():
        seconds = median_seconds(config, executor, repeats, workdir)
        serial = seconds if serial is None else serial
        added = (seconds - serial) / budget * 1e6
        print(f"   {name:<10}{seconds:>10.3f}{seconds / budget * 1e6:>15.0f}{added:>22.0f}{seconds / serial:>10.1f}",
              flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=int, default=960, help="race-car evaluations per run")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--overhead-budget", type=int, default=2400, help="trivial evaluations per run")
    parser.add_argument("--skip", choices=("efficiency", "overhead"), help="leave one part out")
    args = parser.parse_args()
    os.environ[MARK] = uuid.uuid4().hex
    print(f"{os.cpu_count()} CPUs; load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    with tempfile.TemporaryDirectory() as tmp:
        if args.skip != "efficiency":
            with Foreign() as foreign:
                efficiency(args.budget, args.repeats, Path(tmp))
            print(f"   ({foreign})")
        if args.skip != "overhead":
            with Foreign() as foreign:
                overhead(args.overhead_budget, args.repeats, Path(tmp))
            print(f"   ({foreign})")
    print(f"load average at the end {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
