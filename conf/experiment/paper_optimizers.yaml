# @package _global_
# The paper's comparison of six optimisers: the race car on Spielberg with pure pursuit.
# `mdopt -m +experiment=paper_optimizers`; any key stays overridable (budget=960 for a quick look).
# Set-up of the paper's code (hzheng40/tunercar, branch sdcps, es/configs/default_spielberg.yaml,
# 2pointsde.yaml, noisyde.yaml, pso.yaml, random.yaml): 9600 evaluations, each optimiser's own
# population, the default bounds; the paper ran batches of 24 in parallel.
defaults:
  - override /system: racecar    # track spielberg and controller pure_pursuit are the race car's defaults

budget: 9600
num_workers: 24

tracking:
  experiment: ${experiment.name}   # the MLflow experiment; every job is also tagged `experiment`

experiment:
  name: paper_optimizers
  objective: time for two laps on Spielberg [s]
  # The paper's figures of merit, matched to a group by its config values.
  paper:
    - {match: {optimizer.name: CMA}, value: 66.69}

hydra:
  sweep:
    dir: multirun/${experiment.name}/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      optimizer: cma,twopointsde,noisyde,pso,oneplusone,randomsearch
      seed: 0,1,2
