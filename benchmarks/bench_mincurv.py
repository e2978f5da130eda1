"""How fast the minimum-curvature QP is on a 1000-point track.

Run: ``python benchmarks/bench_mincurv.py [--repeats 7] [--tph]``. Silverstone (458 m) is
resampled to exactly 1000 points; one QP (``qp_step``: derivatives, the sparse problem and
Clarabel's solve) is timed against the baseline of preparing that reference line
(``reference``: the centerline's spline and resampling), both as medians of the repeats,
then the whole iterated optimisation once. With ``--tph``, TUM's ``opt_min_curv`` (dense,
quadprog) on the same 1000 points is timed once too (about a minute).

Target: one QP on a 1000-point track under 1 s.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import numpy as np

from mdopt_racecar.mincurv import MinCurvSettings, optimise, qp_step, reference
from mdopt_racecar.track import load_track

POINTS = 1000


def median_seconds(fn: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--tph", action="store_true", help="also time TUM's opt_min_curv once")
    args = parser.parse_args()
    track = load_track("silverstone")
    settings = MinCurvSettings(step=track.clength / POINTS)
    line = reference(track, settings.step)
    assert line.n_points == POINTS, line.n_points
    qp_step(line.cx, line.cy, line.w_right, line.w_left, settings)  # warm up imports and caches
    prepare = median_seconds(lambda: reference(track, settings.step), args.repeats)
    qp = median_seconds(lambda: qp_step(line.cx, line.cy, line.w_right, line.w_left, settings), args.repeats)
    print(f"silverstone, {POINTS} points, medians of {args.repeats}")
    print(f"  reference line (baseline)      {prepare * 1e3:8.1f} ms")
    print(f"  one QP (qp_step)               {qp * 1e3:8.1f} ms   {qp / prepare:.1f}x the baseline; target < 1 s")
    start = time.perf_counter()
    result = optimise(track, settings)
    print(f"  whole iteration, once          {time.perf_counter() - start:8.2f} s   "
          f"{result.iterations} QPs, solver {result.qp_seconds:.2f} s")
    if args.tph:
        import trajectory_planning_helpers as tph

        path = np.column_stack((line.cx, line.cy))
        _, _, a, normals = tph.calc_splines.calc_splines(path=np.vstack((path, path[:1])), use_dist_scaling=False)
        reftrack = np.column_stack((path, line.w_right, line.w_left))
        start = time.perf_counter()
        tph.opt_min_curv.opt_min_curv(reftrack, normals, a, settings.kappa_max, 2 * settings.keep)
        print(f"  TUM's opt_min_curv, once       {time.perf_counter() - start:8.2f} s")


if __name__ == "__main__":
    main()
