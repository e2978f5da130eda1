"""How fast the core's loop runs around a trivial evaluator, so it never dominates a fast simulator.

Measures evaluations per second of a whole mdopt run (ask, evaluate, tell, history.csv,
best.yaml, checkpoints, MLflow metrics) with the serial executor, excluding the start-up
of the tracker, and the same Nevergrad ask/tell loop with no mdopt around it, as the
baseline measured in the same process. The three are measured in turn within each repeat
(this VM's speed drifts by 10 to 20 % over minutes), and each figure is the median over
the repeats; the ratio is the median of the per-repeat ratios.

    python benchmarks/bench_loop.py [--budget 16000] [--repeats 5] [--num-workers 8] [--optimizers CMA ...]

With ``--head``, it measures instead the head's time per evaluation (ask, tell, decoding,
statistics, history row, checkpoints) per backend in the race car's 106 dimensions, with
batches of 24 (``--num-workers``), around an evaluator that costs next to nothing.

    python benchmarks/bench_loop.py --head [--budget 2400] [--repeats 3] [--num-workers 24] [--backends pycma:CMA ...]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import nevergrad as ng
import numpy as np

from mdopt import hookimpl, register_plugin
from mdopt.optimizers.nevergrad_backend import PAPER_SIX
from mdopt.run import run
from mdopt.testing import quadratic_system

PARAMS = {f"x{i}": {"subspace": ("physical", "decision", "control")[i % 3], "lower": -1.0, "upper": 1.0}
          for i in range(6)}
# The race car's shape: 100 race-line offsets and 6 scalars.
RACECAR_PARAMS = {**PARAMS, "line": {"subspace": "decision", "size": 100, "lower": -1.0, "upper": 1.0}}
HEAD_BACKENDS = ["nevergrad:CMA", "pycma:CMA", "optuna:CmaEsSampler", "optuna:TPESampler"]


class _Plugin:
    @hookimpl
    def register_systems(self, register):
        register(quadratic_system("quadratic"))


def mdopt_rate(budget: int, optimizer: str, tracking: str, workdir: Path, num_workers: int,
               backend: str = "nevergrad", params: dict = PARAMS) -> float:
    config = {
        "system": {"name": "quadratic", "params": params},
        "optimizer": {"backend": backend, "name": optimizer, "popsize": None, "options": {}},
        "executor": {"name": "serial"},
        "tracking": {"name": tracking, "uri": None, "experiment": "bench"},
        "budget": budget, "num_workers": num_workers, "seed": 0, "penalty": 99999.0, "max_failure_rate": 0.5,
        "progress": "none", "space": {"freeze": []},
    }
    result = run(config, Path(tempfile.mkdtemp(dir=workdir)), launch_dir=workdir)
    return budget / result.loop_seconds


def nevergrad_rate(budget: int, optimizer: str, num_workers: int) -> float:
    # The same parametrization mdopt builds: one Array over the unit box.
    parametrization = ng.p.Array(init=np.full(len(PARAMS), 0.5), lower=0.0, upper=1.0)
    parametrization.random_state = np.random.RandomState(0)
    opt = ng.optimizers.registry[optimizer](parametrization=parametrization, budget=budget, num_workers=num_workers)
    start = time.perf_counter()
    for _ in range(budget // num_workers):
        asked = [opt.ask() for _ in range(num_workers)]
        for candidate in asked:
            opt.tell(candidate, float(np.sum((2.0 * candidate.value - 1.0 - 0.25) ** 2)))
    return budget / (time.perf_counter() - start)


def head_costs(budget: int, repeats: int, num_workers: int, backends: list[str], workdir: Path) -> None:
    """Milliseconds of head time per evaluation, per ``backend:name``, in the race car's 106 dimensions."""
    print(f"head time per evaluation: 106 dimensions, budget {budget}, batch {num_workers}, median of {repeats}")
    rates: dict[str, list[float]] = {backend: [] for backend in backends}
    for _ in range(repeats):  # the backends in turn within each repeat, as the VM's speed drifts
        for both in backends:
            backend, name = both.split(":")
            rates[both].append(mdopt_rate(budget, name, "none", workdir, num_workers, backend, RACECAR_PARAMS))
    for both, measured in rates.items():
        print(f"{both:<24}{1000.0 / statistics.median(measured):>8.3f} ms", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=int, default=None, help="16000; 2400 with --head")
    parser.add_argument("--repeats", type=int, default=None, help="5; 3 with --head")
    parser.add_argument("--num-workers", type=int, default=None, help="8; 24 with --head")
    parser.add_argument("--optimizers", nargs="+", default=list(PAPER_SIX), help="Nevergrad names")
    parser.add_argument("--head", action="store_true", help="the head's time per evaluation, per backend")
    parser.add_argument("--backends", nargs="+", default=HEAD_BACKENDS, help="with --head: backend:name pairs")
    args = parser.parse_args()
    register_plugin(_Plugin(), "bench")
    if args.head:
        with tempfile.TemporaryDirectory() as tmp:
            head_costs(args.budget or 2400, args.repeats or 3, args.num_workers or 24, args.backends, Path(tmp))
        return
    args.budget, args.repeats, args.num_workers = args.budget or 16000, args.repeats or 5, args.num_workers or 8
    with tempfile.TemporaryDirectory() as tmp:
        workdir = Path(tmp)
        n = args.num_workers
        print(f"budget {args.budget}, num_workers {n}, serial executor, median of {args.repeats}")
        print(f"{'optimizer':<14}{'nevergrad alone':>18}{'mdopt, no tracking':>22}{'mdopt + MLflow':>18}{'ratio':>8}")
        for optimizer in args.optimizers:
            mdopt_rate(args.budget // 4, optimizer, "mlflow", workdir, n)  # warm-up: creates the store
            raw, bare, full = [], [], []
            for _ in range(args.repeats):
                raw.append(nevergrad_rate(args.budget, optimizer, n))
                bare.append(mdopt_rate(args.budget, optimizer, "none", workdir, n))
                full.append(mdopt_rate(args.budget, optimizer, "mlflow", workdir, n))
            ratio = statistics.median(f / r for f, r in zip(full, raw))
            print(f"{optimizer:<14}{statistics.median(raw):>14,.0f}/s {statistics.median(bare):>18,.0f}/s "
                  f"{statistics.median(full):>14,.0f}/s {ratio:>7.2f}", flush=True)


if __name__ == "__main__":
    main()
