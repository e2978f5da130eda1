# Optuna's Gaussian-process sampler (Bayesian optimisation; needs torch; for small budgets).
backend: optuna
name: GPSampler        # any sampler `mdopt --help` lists for the optuna backend
popsize: null          # GP has no population
sigma0: null           # GP has no step size
options: {}            # other keyword arguments of the sampler, e.g. options.n_startup_trials=10
