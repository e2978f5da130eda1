"""A worker's evaluator comes out of the factory with its simulator compiled, and gives the same outcomes."""

from __future__ import annotations

import json
import pickle
import subprocess
import sys

from mdopt import Candidate
from mdopt_racecar.system import RacecarEvaluator, RacecarSettings, setup
from racecar_support import compose_config

# A fresh interpreter: this test process has long loaded every kernel.
_PROBE = """
import json, pickle, sys
from mdopt import compose_config
from mdopt_racecar.rollout import kernel_for
from mdopt_racecar.system import RacecarEvaluator, RacecarSettings, controller_for, setup

config = compose_config(["system=racecar", "track=spielberg", "controller=stanley"])
made = setup(config)
settings = RacecarSettings.from_config(config)
kernel = kernel_for(type(controller_for(settings, made.space.initial())).step)
RacecarEvaluator(settings)
plain = len(kernel.signatures)
pickle.loads(pickle.dumps(made.make_evaluator))()  # as a worker builds it
print(json.dumps({"plain": plain, "factory": len(kernel.signatures)}))
"""


def test_the_factory_loads_the_rollout_kernel_before_the_first_candidate():
    done = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True, timeout=300, check=True)
    seen = json.loads(done.stdout.strip().splitlines()[-1])
    assert seen == {"plain": 0, "factory": 1}


def test_a_warmed_up_evaluator_gives_a_fresh_ones_outcomes():
    config = compose_config("track=spielberg")
    made = setup(config)
    space = made.space
    fresh = RacecarEvaluator(RacecarSettings.from_config(config))
    warmed = pickle.loads(pickle.dumps(made.make_evaluator))()
    for index, shift in enumerate((0.0, 0.2, -0.3)):
        params = space.initial()
        params.values["offsets"] = params.values["offsets"] + shift
        params.values["v_max"] = 6.0 + shift
        candidate = Candidate(index, 0, params, seed=index)
        assert warmed.evaluate(candidate) == fresh.evaluate(candidate)
