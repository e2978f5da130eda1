"""How many workers one head feeds: a cluster emulated on this machine by evaluations that sleep.

Each evaluation sleeps for the race car's evaluation time (measured first, in this run: the
median CPU time of a few Spielberg pure-pursuit evaluations on one core; or ``--eval-ms``), so a
worker costs next to no CPU and 64 of them fit on 2 cores. The evaluator is
``mdopt.testing.QuadraticEvaluator`` with ``sleep_seconds``, registered as the system
``sleeping`` over the race car's 106 dimensions, and runs through the normal path: a real
``mdopt.run`` with the real optimiser (106 dimensions, ``num_workers`` = the worker count, so
every worker takes one candidate a generation), the real executor (``local`` processes or
``ray`` actors of a local instance with one CPU per actor), history.csv, best.yaml and
checkpoints.

Measured between the end of the first generation and the end of the last (so without
starting the workers): the throughput in evaluations per second against the ideal, workers /
evaluation time, and the head's CPU share (the head process's CPU time, all its threads, over
the same wall time; 1.0 is a whole core, where the head saturates) and its CPU time per
evaluation. Beside it, as the
baseline measured in the same repeat, the machine's own ceiling: the same number of bare
processes (``multiprocessing``, or Ray actors) that each sleep for the evaluation time when
sent a message and answer, fed one message each per round by a head that does nothing else;
on a loaded machine the time a sleeper waits to be scheduled again shows there, and the
ratio to it is what mdopt itself costs. Medians of ``--repeats``; the configurations are
measured in turn within each repeat.

    python benchmarks/bench_scaling.py [--workers 8 16 32 64] [--executors local ray]
        [--backends pycma:CMA nevergrad:CMA] [--generations 100] [--repeats 3] [--eval-ms MS]
"""

from __future__ import annotations

import argparse
import multiprocessing
import statistics
import tempfile
import time
from pathlib import Path

from bench_loop import RACECAR_PARAMS, clocked

from mdopt import compose_config, hookimpl, register_plugin
from mdopt.loop import candidate_seed
from mdopt.run import prepare
from mdopt.system import Candidate
from mdopt.testing import QuadraticEvaluator, quadratic_system
from mdopt.threads import one_native_thread

TARGET = 0.8  # of the ideal throughput, at 32 workers, with pycma, on both executors


def racecar_seconds(count: int = 15) -> float:
    """The median CPU time of one race-car evaluation (Spielberg, pure pursuit), after a warm-up.

    The thread's CPU time, not the wall clock: on a shared machine the wall clock adds the
    time the evaluation waited for a core, which a worker with a core of its own does not.
    """
    config = compose_config(["system=racecar", "track=spielberg", "controller=pure_pursuit", "seed=0"])
    prepared = prepare(config)
    evaluator = prepared.setup.make_evaluator()
    params = prepared.space.initial()
    times = []
    with one_native_thread():  # as a worker evaluates
        for index in range(count + 2):
            start = time.thread_time()
            evaluator.evaluate(Candidate(index, 0, params, candidate_seed(0, index)))
            times.append(time.thread_time() - start)
    return statistics.median(times[2:])  # the first ones fill numba's and the caches


def measure(
    backend: str, name: str, executor: str, workers: int, generations: int, workdir: Path,
) -> tuple[float, float, float]:
    """Evaluations per second, the head's CPU share and its CPU time per evaluation, over every generation but the first."""
    executors = {"local": {"name": "local", "processes": workers}, "ray": {"name": "ray", "num_cpus": workers}}
    config = {
        "system": {"name": "sleeping", "params": RACECAR_PARAMS},
        "optimizer": {"backend": backend, "name": name, "popsize": None, "options": {}},
        "executor": executors[executor],
        "tracking": {"name": "none", "uri": None, "experiment": "bench"},
        "budget": workers * generations, "num_workers": workers, "seed": 0, "penalty": 99999.0,
        "max_failure_rate": 0.5, "progress": "none", "space": {"freeze": []},
    }
    first, last = clocked(config, workdir)
    wall, cpu, done = last.wall - first.wall, last.process - first.process, last.evaluations - first.evaluations
    return done / wall, cpu / wall, cpu / done


def _sleeper(connection, seconds: float) -> None:
    while connection.recv() is not None:
        time.sleep(seconds)
        connection.send(True)


class _RaySleeper:
    def sleep(self, seconds: float) -> bool:
        time.sleep(seconds)
        return True


def bare_rate(executor: str, workers: int, seconds: float, rounds: int) -> float:
    """Messages per second that ``workers`` bare sleepers answer, one each per round, after a first round."""
    if executor == "ray":
        import ray

        ray.init(num_cpus=workers, include_dashboard=False, logging_level="WARNING")
        try:
            actors = [ray.remote(num_cpus=1)(_RaySleeper).remote() for _ in range(workers)]
            ray.get([a.sleep.remote(0.0) for a in actors])
            start = time.perf_counter()
            for _ in range(rounds - 1):
                ray.get([a.sleep.remote(seconds) for a in actors])
            return (rounds - 1) * workers / (time.perf_counter() - start)
        finally:
            ray.shutdown()
    context = multiprocessing.get_context("spawn")
    pipes = [context.Pipe() for _ in range(workers)]
    processes = [context.Process(target=_sleeper, args=(tail, seconds), daemon=True) for _, tail in pipes]
    for process in processes:
        process.start()
    heads = [head for head, _ in pipes]
    try:
        for round_ in range(rounds):
            if round_ == 1:
                start = time.perf_counter()
            for head in heads:
                head.send(True)
            for head in heads:
                head.recv()
        return (rounds - 1) * workers / (time.perf_counter() - start)
    finally:
        for head in heads:
            head.send(None)
        for process in processes:
            process.join()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, nargs="+", default=[8, 16, 32, 64])
    parser.add_argument("--executors", nargs="+", default=["local", "ray"], choices=["local", "ray"])
    parser.add_argument("--backends", nargs="+", default=["pycma:CMA", "nevergrad:CMA"], help="backend:name pairs")
    parser.add_argument("--generations", type=int, default=100)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--eval-ms", type=float, default=None, help="the sleep; default: the race car's, measured")
    args = parser.parse_args()
    seconds = args.eval_ms / 1000.0 if args.eval_ms else racecar_seconds()
    source = "given" if args.eval_ms else "the race car's, measured now"

    class Sleeping:
        @hookimpl
        def register_systems(self, register):
            register(quadratic_system("sleeping", QuadraticEvaluator(sleep_seconds=seconds)))

    register_plugin(Sleeping(), "bench-scaling")
    print(f"evaluation time {1000 * seconds:.2f} ms ({source}); {args.generations} generations of one candidate per "
          f"worker; median of {args.repeats}")
    cases = [(b, e, w) for e in args.executors for b in args.backends for w in args.workers]
    bases = [(e, w) for e in args.executors for w in args.workers]
    rates: dict[tuple[str, str, int], list[float]] = {case: [] for case in cases}
    shares: dict[tuple[str, str, int], list[float]] = {case: [] for case in cases}
    costs: dict[tuple[str, str, int], list[float]] = {case: [] for case in cases}
    bare: dict[tuple[str, int], list[float]] = {base: [] for base in bases}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.repeats):
            for base in bases:
                bare[base].append(bare_rate(*base, seconds, args.generations))
                print(f"  bare {base[0]} {base[1]}: {bare[base][-1]:,.0f}/s", flush=True)
            for case in cases:
                both, executor, workers = case
                backend, name = both.split(":")
                rate, share, cost = measure(backend, name, executor, workers, args.generations, Path(tmp))
                rates[case].append(rate)
                shares[case].append(share)
                costs[case].append(cost)
                print(f"  {executor} {both} {workers}: {rate:,.0f}/s, head CPU {share:.2f}, "
                      f"{1000 * cost:.3f} ms per evaluation", flush=True)
    print(f"{'executor':<9}{'backend:optimiser':<18}{'workers':>8}{'evals/s':>10}{'ideal':>9}{'/ ideal':>9}"
          f"{'head CPU':>10}{'ms/eval':>9}{'bare':>9}{'bare / ideal':>14}{'/ bare':>8}")
    for case in cases:
        both, executor, workers = case
        ideal, ceiling = workers / seconds, bare[(executor, workers)]
        # Within a repeat, the baseline of the same executor and worker count was measured just before.
        over_bare = statistics.median(r / b for r, b in zip(rates[case], ceiling))
        print(f"{executor:<9}{both:<18}{workers:>8}{statistics.median(rates[case]):>10,.0f}{ideal:>9,.0f}"
              f"{statistics.median(rates[case]) / ideal:>9.2f}{statistics.median(shares[case]):>10.2f}"
              f"{1000 * statistics.median(costs[case]):>9.3f}"
              f"{statistics.median(ceiling):>9,.0f}{statistics.median(ceiling) / ideal:>14.2f}{over_bare:>8.2f}",
              flush=True)
    print(f"target: >= {TARGET} of ideal at 32 workers with pycma on both executors")


if __name__ == "__main__":
    main()
