# @package _global_
# The paper's three controllers: CMA on Spielberg with pure pursuit, Stanley and LQR, each
# controller's gains searched with the car and its plan.
# `mdopt -m +experiment=paper_controllers`. The paper's code: es/configs/default_spielberg.yaml,
# default_spielberg_stanley.yaml and default_spielberg_lqr.yaml (hzheng40/tunercar, branch sdcps).
# Stanley's gain range here is mdopt's default [0.5, 5] (conf/controller/stanley.yaml of the race
# car says why); the paper's [5, 10] is controller.params.k.lower=5 controller.params.k.upper=10.
defaults:
  - override /system: racecar

budget: 9600
num_workers: 24

tracking:
  experiment: ${experiment.name}

experiment:
  name: paper_controllers
  objective: time for two laps on Spielberg [s]
  paper:
    - {match: {controller.name: pure_pursuit}, value: 66.69}
    - {match: {controller.name: stanley}, value: 92.13}
    - {match: {controller.name: lqr}, value: 62.18}

hydra:
  sweep:
    dir: multirun/${experiment.name}/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      controller: pure_pursuit,stanley,lqr
      seed: 0,1,2
