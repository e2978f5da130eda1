# @package _global_
# Nominal against robust optimisation on Spielberg at the same number of simulations (docs/robust.md):
# the nominal run evaluates each candidate once; the robust ones in K=8 and K=16 scenarios of the
# race car's scenario space, told their mean loss, feasible only if at least 90 % of them finish.
# `mdopt -m +experiment=robust_spielberg`, then `mdopt evaluate RUN_DIR --scenarios 100` on each best.
# Not in the paper: its own verdict was that its optimum crashes under the slightest noise.
defaults:
  - override /system: racecar
  - override /track: spielberg

num_workers: 8
budget: ${mdopt_per_candidate:${experiment.simulations},${robust.scenarios}}

robust:
  aggregate: mean
  min_success: 0.9

tracking:
  experiment: ${experiment.name}

experiment:
  name: robust_spielberg
  objective: time for two laps [s]
  simulations: 7680        # each run's simulations: 7680 candidates nominal, 960 at K=8, 480 at K=16
  paper: []

hydra:
  sweep:
    dir: multirun/${experiment.name}/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      robust.scenarios: null,8,16
      seed: 0
