"""The functions the rollout calls at every step compile without numba's reference counts.

Each count is an atomic increment and decrement around a call; they took 44 % of an
evaluation's CPU time before ``mdopt_racecar.per_step`` (docs/benchmarks-log.md). The
kernels are compiled afresh, in an interpreter of their own with an empty numba cache,
because numba shows no code for what it loads from its cache. The paper's LQR is not among
them: it solves its Riccati equation in arrays it makes at every step, which need the counts.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

# Compiles the rollout kernel of each controller and lists, per kernel, the functions of its
# LLVM module (the kernel's own entry points and numba's runtime aside) that still count references.
_SCRIPT = r"""
import json, re
import numpy as np
from mdopt_racecar.controllers import LQR, PurePursuit, RacePath, Stanley
from mdopt_racecar.controllers.paper import PaperStanley
from mdopt_racecar.rollout import Rollout, kernel_for
from mdopt_racecar.track import Track

track = Track.named("spielberg")
line = RacePath(px=track.cx, py=track.cy, ppsi=track.cpsi, pkappa=track.ckappa, ps=track.cs,
                pv=np.full(track.cs.shape, 3.0), plength=track.clength)
rollout = Rollout(track, time_limit=2.0)
found = {}
for controller in (PurePursuit(lookahead=1.0), Stanley(), LQR(), PaperStanley(k=1.0)):
    result = rollout.run(line, controller)
    (ir,) = kernel_for(type(controller).step).inspect_llvm().values()
    counting = []
    for define in re.split(r"\n(?=define )", ir)[1:]:
        name = re.match(r"define [^@]*@([^(]+)\(", define).group(1)
        counts = "@NRT_incref(" in define or "@NRT_decref(" in define
        if counts and not name.startswith(("NRT_", "nrt_")) and "rollout_kernel" not in name:
            counting.append(name)
    found[type(controller).__name__] = {"steps": result.steps, "counting": counting}
print(json.dumps(found))
"""


@pytest.mark.slow
def test_the_kernels_callees_count_no_references(tmp_path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    done = subprocess.run([sys.executable, "-c", _SCRIPT], env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    found = json.loads(done.stdout.splitlines()[-1])
    assert set(found) == {"PurePursuit", "Stanley", "LQR", "PaperStanley"}
    for controller, kernel in found.items():
        assert kernel["steps"] > 100, controller  # the kernel drove: its callees were compiled and called
        assert kernel["counting"] == [], controller
