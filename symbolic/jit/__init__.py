"""The numba helpers, written once: the kernels that compiled code shares.

- :mod:`~mr_gym.symbolic.jit.lie`: Lie-group kernels (``e^{[S] t}``, transform products, the adjoint, the matrix
  logarithm, the product of exponentials with its space Jacobian, transform checks; ch 3-5);
- :mod:`~mr_gym.symbolic.jit.linalg`: the Cholesky factorisation and its two triangular solves;
- :mod:`~mr_gym.symbolic.jit.angles`: the angle wrap;
- :mod:`~mr_gym.symbolic.jit.pcg64`: NumPy's SeedSequence and PCG64 stream, drawn inside a kernel;
- :mod:`~mr_gym.symbolic.jit.threads`: how many threads a batched kernel runs on (:class:`ThreadChoice`).

Importing this package imports nothing: each module loads numba when it is itself imported, so the formula
modules of :mod:`mr_gym.symbolic` stay free of it until something compiled is used.
"""
