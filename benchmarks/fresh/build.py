"""The UR5 model from ``import`` to ready, and to its first forward-dynamics call (which loads or compiles that
kernel), in this process: ``{"seconds", "first_call"}``.

    python -m benchmarks.fresh.build
"""

import json
import sys
import time

t0 = time.perf_counter()
from mr_gym.symbolic import compile_model, robots  # noqa: E402 - the import is part of what is timed

m = compile_model(robots.ur5(), progress=False)
t1 = time.perf_counter()
m.forward_dynamics([0.0] * 6, [0.0] * 6, [0.0] * 6)
sys.stdout.write(json.dumps({"seconds": t1 - t0, "first_call": time.perf_counter() - t0}) + "\n")
