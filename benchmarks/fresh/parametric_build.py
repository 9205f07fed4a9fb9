"""One shipped arm's model from ``import`` to ready, and to its first forward-dynamics call, baked (the inertias
compiled in) or parametric (``params=``, the inertial parameters an argument): ``{"seconds", "first_call"}``.

    python -m benchmarks.fresh.parametric_build ur5 parametric
"""

import json
import sys
import time

t0 = time.perf_counter()
from mr_gym.symbolic import compile_model, robots  # noqa: E402 - the import is part of what is timed

r = robots.ROBOTS[sys.argv[1]]()
m = compile_model(r, progress=False)
params = m.parameters if sys.argv[2] == "parametric" else None
if params is not None:
    m.parametric_kernels  # noqa: B018 - the parametric module, derived (cold) or imported (warm)
t1 = time.perf_counter()
q = [0.0] * r.n
m.forward_dynamics(q, q, q, params=params)
sys.stdout.write(json.dumps({"seconds": t1 - t0, "first_call": time.perf_counter() - t0}) + "\n")
