# @package _global_
# The paper's three tracks: CMA with pure pursuit on Spielberg, Silverstone and Monza.
# `mdopt -m +experiment=paper_tracks`. The paper's code: es/configs/default_spielberg.yaml and
# config_silverstone_map.yaml (hzheng40/tunercar, branch sdcps), 9600 evaluations each.
defaults:
  - override /system: racecar

budget: 9600
num_workers: 24

tracking:
  experiment: ${experiment.name}

experiment:
  name: paper_tracks
  objective: time for two laps [s]
  paper:
    - {match: {track.name: spielberg}, value: 66.69}
    - {match: {track.name: silverstone}, value: 89.56}
    - {match: {track.name: monza}, value: 113.04}

hydra:
  sweep:
    dir: multirun/${experiment.name}/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      track: spielberg,silverstone,monza
      seed: 0,1,2
