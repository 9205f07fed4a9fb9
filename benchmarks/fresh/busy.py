"""Keeps one core busy until it is killed (the *contended* condition of :mod:`benchmarks.vector_threads`).

python -m benchmarks.fresh.busy
"""

while True:
    pass
