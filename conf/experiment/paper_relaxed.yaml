# @package _global_
# The paper's relaxed bounds: CMA with pure pursuit on Spielberg, the search box widened
# (mass 1 to 10 kg, lf 0.001 to 0.3 m, v_min up to 10, v_max 10 to 20 m/s, lookahead up to 10 m).
# `mdopt -m +experiment=paper_relaxed`. The paper's code: es/configs/default_spielberg_unbounded.yaml
# (hzheng40/tunercar, branch sdcps), whose lf_min is 0.01.
defaults:
  - override /system: racecar
  - override /bounds: relaxed

budget: 9600
num_workers: 24

tracking:
  experiment: ${experiment.name}

experiment:
  name: paper_relaxed
  objective: time for two laps on Spielberg [s]
  paper:
    - {match: {}, value: null, note: no feasible solution within 9600 evaluations}

hydra:
  sweep:
    dir: multirun/${experiment.name}/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      seed: 0,1,2
