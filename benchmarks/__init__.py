"""mr-gym's benchmarks, run by ``python -m benchmarks`` (``make bench``): every table measured side by side in one
run, written to ``benchmarks/RESULTS.md`` and into the ``<!-- results:NAME -->`` blocks of ``README.md`` and
``docs/*.md``.

- :mod:`.dynamics` — UR5 dynamics beside pinocchio and the Modern Robotics library, and its build times;
- :mod:`.rates` — how an env's steps per second are measured (one env, a vector env, our native vector env);
- :mod:`.envs_speed` — env throughput beside MuJoCo's Reacher-v5;
- :mod:`.vector_threads` — native vector envs quiet, contended and beside a policy, on one thread and more;
- :mod:`.warm_start` — ``make_vec`` + ``reset`` + 100 steps in a fresh process, cold and warm;
- :mod:`.ik` — inverse kinematics beside the Robotics Toolbox and the library;
- :mod:`.scaling` — cold builds and speed across arms of 2 to 10 joints (:mod:`.arms`);
- :mod:`.training_results` — the training table from ``mr-gym train`` run folders;
- :mod:`.results` — the blocks, the targets and the headline, and the markdown files they are written into;
- :mod:`.fresh` — measurements made in a fresh process (``python -m benchmarks.fresh.NAME``);
- :mod:`.timing` — best-of timings and markdown tables.

Each module runs alone too: ``python -m benchmarks.ik --targets 100``.
"""
