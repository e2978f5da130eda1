# @package _global_
# The paper's population-size study (and its appendix): CMA, TwoPointsDE, NoisyDE and PSO
# with populations of 6, 12, 24, 48 and 96 on Spielberg with pure pursuit.
# `mdopt -m +experiment=paper_popsize`; narrow it with e.g. optimizer=cma.
# The paper's code (hzheng40/tunercar, branch sdcps) set CMA's population with optim_params.popsize
# (es/configs/default_spielberg_lowestpop.yaml: 6, default_spielberg_higherpop.yaml: 48,
# default_spielberg_highestpop.yaml: 96); its PSO files used 10, 20, 80 and 160 (pso_lowest.yaml ...
# pso_highest.yaml) and its DE files the words standard and large (2pointsde_large.yaml); here every
# optimiser gets the same five integers, so the populations compare directly.
# The paper's code built CMA for all its cores and then overwrote its population
# (hzheng40/tunercar, es/head.py at 4e7ad7b): 6 and 12 stay 6 and 12 at 24 candidates a batch,
# and the strategy learns from the first popsize results of each batch (the cma package takes one
# tell per ask). mdopt does the same (mdopt/optimizers/nevergrad_cma.py, set_population).
defaults:
  - override /system: racecar

budget: 9600
num_workers: 24

tracking:
  experiment: ${experiment.name}

experiment:
  name: paper_popsize
  objective: time for two laps on Spielberg [s]
  paper:
    - {match: {optimizer.name: CMA, optimizer.popsize: 6}, value: 69.65}
    - {match: {optimizer.name: CMA, optimizer.popsize: 12}, value: 73.71}
    - {match: {optimizer.name: CMA, optimizer.popsize: 24}, value: 66.69}
    - {match: {optimizer.name: CMA, optimizer.popsize: 48}, value: 67.9}
    - {match: {optimizer.name: CMA, optimizer.popsize: 96}, value: 73.78}

hydra:
  sweep:
    dir: multirun/${experiment.name}/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      optimizer: cma,twopointsde,noisyde,pso
      optimizer.popsize: 6,12,24,48,96
      seed: 0,1,2
