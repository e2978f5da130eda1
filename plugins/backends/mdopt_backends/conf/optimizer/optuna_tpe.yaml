# Optuna's tree-structured Parzen estimator.
backend: optuna
name: TPESampler       # any sampler `mdopt --help` lists for the optuna backend
popsize: null          # TPE has no population
sigma0: null           # TPE has no step size
options: {}            # other keyword arguments of the sampler, e.g. options.n_startup_trials=20
