"""One CLI job sets its system up once and builds its optimiser once, counted by a test-only plugin.

The plugin is installed for the subprocess the way any plugin is: a distribution on the path
whose ``mdopt`` entry point names its module, and a config package with ``system/counted.yaml``.
"""

from __future__ import annotations

import collections
import os
import subprocess
import sys
from pathlib import Path

import pytest

MDOPT = str(Path(sys.executable).with_name("mdopt"))

PLUGIN = '''
import os

from mdopt import OptimizerBackend, System, hookimpl
from mdopt.optimizers.nevergrad_backend import NevergradOptimizer
from mdopt.testing import quadratic_system


def _count(what):
    with open(os.environ["MDOPT_TEST_COUNTS"], "a") as handle:
        handle.write(what + "\\n")


def _setup(config):
    _count("setup")
    return quadratic_system("counted").setup(config)


def _build(spec, space, budget, num_workers, seed):
    _count("build")
    return NevergradOptimizer(spec, space, budget, num_workers, seed)


@hookimpl
def register_systems(register):
    register(System("counted", "a quadratic that counts its set-ups", _setup, config_package="counting_conf"))


@hookimpl
def register_optimizers(register):
    register(OptimizerBackend("counting", "Nevergrad, counting its builds", _build, lambda: ["CMA"]))
'''

SYSTEM_YAML = """name: counted
params:
  x: {subspace: physical, lower: 0.0, upper: 1.0}
  y: {subspace: control, lower: 0.0, upper: 1.0}
"""


def _install(site: Path) -> None:
    (site / "counting_conf" / "system").mkdir(parents=True)
    (site / "counting_conf" / "__init__.py").write_text("")
    (site / "counting_conf" / "system" / "counted.yaml").write_text(SYSTEM_YAML)
    (site / "counting_plugin.py").write_text(PLUGIN)
    dist = site / "mdopt_counting-0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: mdopt-counting\nVersion: 0\n")
    (dist / "entry_points.txt").write_text("[mdopt]\ncounting = counting_plugin\n")


@pytest.mark.slow
@pytest.mark.e2e
def test_each_job_sets_up_its_system_once_and_builds_its_optimizer_once(tmp_path):
    _install(tmp_path / "site")
    counts = tmp_path / "counts.txt"
    env = {**os.environ, "PYTHONPATH": str(tmp_path / "site"), "MDOPT_TEST_COUNTS": str(counts)}
    common = ["system=counted", "optimizer.backend=counting", "executor=serial", "tracking=none", "budget=8",
              "num_workers=4", "progress=none"]
    for extra, jobs in (([], 1), (["-m", "seed=0,1,2"], 3)):
        counts.write_text("")
        done = subprocess.run([MDOPT, *extra, *common], cwd=tmp_path, env=env, capture_output=True, text=True,
                              timeout=300)
        assert done.returncode == 0, done.stderr
        assert collections.Counter(counts.read_text().split()) == {"setup": jobs, "build": jobs}
