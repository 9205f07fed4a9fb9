"""One shipped arm's model from ``import`` to ready, and to its first forward-dynamics call, baked (the inertias
compiled in), parametric (``params=``, the inertial parameters an argument) or sparse (the parametric kernels that
read only the parameters a randomized env's masses and payload can change, :class:`ArmDraws.free
<mr_gym.envs.randomization.ArmDraws>`): ``{"seconds", "first_call"}``.

    python -m benchmarks.fresh.parametric_build ur5 parametric
"""

import json
import sys
import time

t0 = time.perf_counter()
import numpy as np  # noqa: E402

from mr_gym.symbolic import compile_model, robots  # noqa: E402 - the import is part of what is timed

r = robots.ROBOTS[sys.argv[1]]()
m = compile_model(r, progress=False)
kind = sys.argv[2]
params = None if kind == "baked" else m.parameters
if kind == "sparse":
    free = params != 0  # the nominal pattern (a mass scale keeps a zero), with the last link's ten for a payload
    free[-10:] = True
    kernels = m.parametric_kernels_for(free)
elif kind == "parametric":
    m.parametric_kernels  # noqa: B018 - the parametric module, derived (cold) or imported (warm)
t1 = time.perf_counter()
q = np.zeros(r.n)
if kind == "sparse":
    kernels.forward_dynamics_p_1(q, q, q, params, np.empty(r.n))
else:
    m.forward_dynamics(q, q, q, params=params)
sys.stdout.write(json.dumps({"seconds": t1 - t0, "first_call": time.perf_counter() - t0}) + "\n")
