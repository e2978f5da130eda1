# mdopt's primary config. Pick options on the command line: `mdopt system=uav_stub optimizer=pso`.
defaults:
  - system: ???          # set on the command line: an installed system (mdopt --help lists them)
  - optimizer: cma       # cma, twopointsde, noisyde, pso, oneplusone, randomsearch, or optimizer.name=<Nevergrad name>; plugins add more (mdopt --help)
  - executor: local      # local (worker processes), ray (Ray actors), serial (debugging)
  - tracking: mlflow     # mlflow (sqlite:///mlflow.db in the launch directory), none
  - _self_

budget: 200              # evaluations in total
num_workers: 8           # candidates per generation, evaluated in parallel (Nevergrad's num_workers)
seed: 0                  # one seed for the optimiser and every evaluation
penalty: 99999.0         # told to the optimiser for infeasible or failed candidates (TunerCar's flat penalty)
max_failure_rate: 0.5    # stop if more than this fraction of a generation's evaluations fail
progress: auto           # auto (a progress bar on a terminal, log lines otherwise), live, plain, none
checkpoint_interval: 1.0 # seconds between checkpoints (0: after every generation); one is always written at the end
resume: null             # a run directory to continue from its checkpoint (a pickle: only runs you trust)
experiment: null         # set by +experiment=NAME (conf/experiment/): its name and the paper's figures
objectives: null         # null: the system's objective; or e.g. objectives=[objective,max_abs_beta] (docs/objectives.md)
constraints: null        # bounds on metrics, e.g. constraints.max_abs_beta.upper=0.3
hypervolume_reference: null  # one value per objective; null: the worst of the first feasible generation

robust:                  # evaluate every candidate in K scenarios of the system's scenario space (docs/robust.md)
  scenarios: null        # K; null: one nominal evaluation per candidate
  distributions: {}      # replace a quantity's distribution, e.g. 'robust.distributions.mass_offset={kind:normal,std:0.2}'
  aggregate: mean        # mean, cvar or worst of the K losses
  cvar_alpha: 0.25       # cvar: the share of worst scenarios averaged, in (0, 1]
  min_success: null      # least share of scenarios finished to be feasible; null: at least one
  resample: generation   # generation (fresh scenarios each generation) or run (one set for the run)

space:
  freeze: []             # subspaces held at their initial values, e.g. space.freeze=[physical,decision]

hydra:
  run:
    dir: outputs/${system.name}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/${system.name}/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${mdopt_slug:${hydra.job.override_dirname}}  # one shell word: no =, comma or [
  job:
    chdir: false         # stay in the launch directory, where mlflow.db lives
    config:
      override_dirname:
        kv_sep: "-"
        item_sep: _
        exclude_keys: [experiment, resume, system, executor, progress, tracking, checkpoint_interval]
  callbacks:
    sweep_parent_run:    # an MLflow parent run for a tracked sweep (mdopt/sweep.py)
      _target_: mdopt.sweep.SweepParentRun
