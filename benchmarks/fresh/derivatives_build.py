"""One shipped arm's model from ``import`` to its first forward-dynamics call (``baked``) or to its first
forward-dynamics derivatives call (``derivatives``: the derivatives module derived and compiled on first use, the
model's ``bias_1`` shared): ``{"first_call"}``.

    python -m benchmarks.fresh.derivatives_build panda derivatives
"""

import json
import sys
import time

t0 = time.perf_counter()
from mr_gym.symbolic import compile_model, robots  # noqa: E402 - the import is part of what is timed

r = robots.ROBOTS[sys.argv[1]]()
m = compile_model(r, progress=False)
q = [0.0] * r.n
if sys.argv[2] == "derivatives":
    m.forward_dynamics_derivatives(q, q, q)
else:
    m.forward_dynamics(q, q, q)
sys.stdout.write(json.dumps({"first_call": time.perf_counter() - t0}) + "\n")
