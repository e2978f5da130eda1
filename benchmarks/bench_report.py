"""How long ``mdopt report`` takes on an 18-run sweep (target: under 10 s).

The sweep is made once, in this process, with ``--system`` (uav_stub by default: fast
evaluations; ``racecar --budget 9600`` is the paper's own sweep, about 15 minutes to make):
six optimisers (the paper's) times seeds 0, 1, 2, ``--budget`` evaluations each in
generations of 24, laid out as a Hydra sweep directory (job directories with
``config.yaml``, ``history.csv`` and ``best.yaml``). ``--sweep DIR`` times an existing sweep
instead (``multirun/paper_optimizers/...`` from ``mdopt -m +experiment=paper_optimizers``).
Then ``mdopt report`` runs on it ``--repeats`` times, each a fresh process as a user would
start it (imports included), and the median wall time is the figure; the child's CPU time
is printed beside it, as the wall time also counts other processes' load on a shared machine.

    python benchmarks/bench_report.py [--system uav_stub] [--budget 960] [--repeats 5] [--sweep DIR]
"""

from __future__ import annotations

import argparse
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

OPTIMIZERS = ("cma", "twopointsde", "noisyde", "pso", "oneplusone", "randomsearch")
SEEDS = (0, 1, 2)
TARGET_SECONDS = 10.0


def make_sweep(root: Path, system: str, budget: int) -> Path:
    """18 finished runs of ``system`` in ``root/sweep``, one job directory each."""
    from mdopt import compose_config
    from mdopt.run import run

    sweep = root / "sweep"
    executor = "serial" if system == "uav_stub" else "local"  # the race car's runs on every core
    overrides = [f"system={system}", f"budget={budget}", "num_workers=24", f"executor={executor}", "tracking=none",
                 "progress=none"]
    for number, (optimizer, seed) in enumerate((o, s) for o in OPTIMIZERS for s in SEEDS):
        config = compose_config([*overrides, f"optimizer={optimizer}", f"seed={seed}"])
        run(config, sweep / f"{number}_optimizer-{optimizer}_seed-{seed}")
    return sweep


def time_report(sweep: Path, out: Path) -> tuple[float, float]:
    """Wall and CPU seconds of one ``mdopt report`` process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    started = time.perf_counter()
    subprocess.run([str(Path(sys.executable).with_name("mdopt")), "report", str(sweep), "--out", str(out)],
                   check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - started
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--system", default="uav_stub", help="the system of the 18 runs made")
    parser.add_argument("--budget", type=int, default=960, help="evaluations per run")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--sweep", type=Path, help="time this existing sweep directory instead of making one")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="mdopt-bench-report-") as directory:
        root = Path(directory)
        started = time.perf_counter()
        if args.sweep is not None:
            sweep = args.sweep
        else:
            sweep = make_sweep(root, args.system, args.budget)
            print(f"made 18 {args.system} runs of {args.budget} evaluations in {time.perf_counter() - started:.1f} s")
        times = [time_report(sweep, root / f"report{i}") for i in range(args.repeats)]
    walls, cpus = [w for w, _ in times], [c for _, c in times]
    median = statistics.median(walls)
    print(f"mdopt report of {sweep.name}: median {median:.2f} s wall (min {min(walls):.2f}, max {max(walls):.2f}), "
          f"median {statistics.median(cpus):.2f} s CPU, over {args.repeats} runs")
    print(f"target < {TARGET_SECONDS:.0f} s: {'met' if median < TARGET_SECONDS else 'MISSED'}")


if __name__ == "__main__":
    main()
