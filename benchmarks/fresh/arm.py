"""One arm of :data:`benchmarks.arms.ARMS` from ``import`` to a ready environment (one step, and one call of each
kernel the model-based controller uses), then to the full model (every other kernel, the Christoffel symbols
included), and the generated model's lines: ``{"env_ready", "full", "lines"}``.

    python -m benchmarks.fresh.arm ur5
"""

import json
import sys
import time

t0 = time.perf_counter()
import numpy as np  # noqa: E402 - the imports are part of what is timed

from benchmarks.arms import arm  # noqa: E402
from mr_gym import envs  # noqa: E402

r = arm(sys.argv[1])
env = envs.ReachEnv(robot=r)
env.reset(seed=0)
env.step(np.zeros(r.n, np.float32))
m = env.task.physics.model
q = np.zeros(r.n)
m.fk(q)
m.jacobian_space(q)
m.inverse_dynamics(q, q, q)
t1 = time.perf_counter()
for f in (m.mass_matrix, m.gravity_forces, m.jacobian_body, m.christoffel):
    f(q)
m.velocity_forces(q, q)
m.bias_forces(q, q)
m.forward_dynamics(q, q, q)
m.coriolis_matrix(q, q)
t2 = time.perf_counter()
lines = sum(len(p.read_text().splitlines()) for p in m.source_path.parent.glob("mr_model_*.py"))
print(json.dumps({"env_ready": t1 - t0, "full": t2 - t0, "lines": lines}))
