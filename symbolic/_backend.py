"""Dual NumPy / SymPy / SymEngine arithmetic for the formula functions.

Every formula in :mod:`mr_gym.symbolic` is written once, against the small namespace
returned by :func:`backend_of`. NumPy input gives NumPy output (1-D arrays for
vectors, like the Modern Robotics library); SymPy input gives SymPy ``Matrix``
output (column matrices for vectors); SymEngine input gives SymEngine
matrices (used internally by :func:`mr_gym.symbolic.derive`: much faster than
SymPy on large expression trees).
"""

from __future__ import annotations

import math
import sys
from fractions import Fraction

import numpy as np
import symengine as se

__all__ = ["NUMPY", "SYMENGINE", "backend_of", "is_symbolic", "sympy_backend"]


def _is_sympy(x) -> bool:
    # SymPy is imported only by code that makes SymPy objects, so an argument can only be
    # one if SymPy is loaded: ``import mr_gym.symbolic`` stays fast for purely numeric users.
    sp = sys.modules.get("sympy")
    return sp is not None and isinstance(x, (sp.MatrixBase, sp.Basic))


def _is_symengine(x) -> bool:
    return isinstance(x, (se.DenseMatrix, se.Basic))


def _scan(x):
    """Return 'symengine', 'sympy' or None for one argument (lists are scanned)."""
    if _is_symengine(x):
        return "symengine"
    if _is_sympy(x):
        return "sympy"
    if isinstance(x, (list, tuple)) or (isinstance(x, np.ndarray) and x.dtype == object):
        kinds = {_scan(e) for e in (x.ravel() if isinstance(x, np.ndarray) else x)}
        if "symengine" in kinds:
            return "symengine"
        if "sympy" in kinds:
            return "sympy"
    return None


def is_symbolic(*args) -> bool:
    """True when any argument holds a SymPy or SymEngine object."""
    return any(_scan(a) is not None for a in args)


class _Numeric:
    """NumPy arithmetic; vectors are 1-D float arrays."""

    name = "numpy"
    symbolic = False
    sin = staticmethod(np.sin)
    cos = staticmethod(np.cos)
    sqrt = staticmethod(np.sqrt)
    pi = math.pi

    @staticmethod
    def mat(x, shape, name):
        try:
            a = np.array(x, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{name} must be a numeric array of shape {shape}; got {x!r}") from exc
        if len(shape) == 1 and a.shape == (shape[0], 1):
            a = a[:, 0]
        if a.ndim != len(shape) or any(s is not None and s != t for s, t in zip(shape, a.shape, strict=True)):
            raise ValueError(f"{name} must have shape {_fmt(shape)}; got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{name} contains NaN or infinite entries")
        return a

    @staticmethod
    def scalar(x, name):
        try:
            v = float(x)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{name} must be a real number; got {x!r}") from exc
        if not math.isfinite(v):
            raise ValueError(f"{name} must be finite; got {v}")
        return v

    eye = staticmethod(lambda n: np.eye(n))
    zeros = staticmethod(lambda r, c=None: np.zeros(r) if c is None else np.zeros((r, c)))
    vec = staticmethod(lambda entries: np.array(entries, dtype=float))
    matrix = staticmethod(lambda rows: np.array(rows, dtype=float))
    mm = staticmethod(lambda a, b: a @ b)
    T = staticmethod(lambda a: a.T)
    hstack = staticmethod(lambda *ms: np.hstack(ms))
    vstack = staticmethod(lambda *ms: np.vstack(ms))
    col = staticmethod(lambda m, j: m[:, j])
    seg = staticmethod(lambda v, a, b: v[a:b])
    as_column = staticmethod(lambda v: v[:, None])
    dot = staticmethod(lambda a, b: float(a @ b))

    @staticmethod
    def block(rows):
        return np.block(rows)

    @staticmethod
    def norm(v):
        return math.hypot(*np.ravel(v))  # scaled inside: no overflow for |v| up to the largest float

    @staticmethod
    def is_zero(x, tol=1e-12):
        return abs(x) <= tol


class _Symbolic:
    """SymPy or SymEngine arithmetic; vectors are column matrices."""

    symbolic = True

    def __init__(self, lib):
        self.lib = lib
        self.name = lib.__name__
        self.sin = lib.sin
        self.cos = lib.cos
        self.sqrt = lib.sqrt
        self.pi = lib.pi

    def _matrix(self, x):
        if isinstance(x, np.ndarray):
            x = x.tolist()
        m = self.lib.Matrix(x)
        return m.applyfunc(self.exact) if any(isinstance(e, float) or getattr(e, "is_Float", False) for e in m) else m

    def exact(self, e):
        """A float that is a small-denominator fraction (0.0, 1.0, -0.5) becomes exact,
        so ``0.0*sin(q)`` does not linger in the expressions; other floats stay."""
        if isinstance(e, float) or getattr(e, "is_Float", False):
            f = Fraction(float(e)).limit_denominator(64)
            if float(f) == float(e):
                return self.lib.Integer(f.numerator) / f.denominator
            return self.lib.Float(float(e)) if self.name == "sympy" else self.lib.RealDouble(float(e))
        return e

    def mat(self, x, shape, name):
        try:
            m = self._matrix(x)
        except Exception as exc:
            raise ValueError(f"{name} must be a matrix of shape {_fmt(shape)}; got {x!r}") from exc
        if len(shape) == 1:
            if m.shape == (1, shape[0]):
                m = m.T
            if m.shape != (shape[0], 1) and shape[0] is not None:
                raise ValueError(f"{name} must have shape {_fmt(shape)}; got {m.shape}")
        elif any(s is not None and s != t for s, t in zip(shape, m.shape, strict=True)):
            raise ValueError(f"{name} must have shape {_fmt(shape)}; got {m.shape}")
        return m

    def scalar(self, x, name):
        try:
            return self.lib.sympify(x)
        except Exception as exc:
            raise ValueError(f"{name} must be a scalar expression; got {x!r}") from exc

    def eye(self, n):
        return self.lib.eye(n)

    def zeros(self, r, c=None):
        return self.lib.zeros(r, 1 if c is None else c)

    def vec(self, entries):
        return self.lib.Matrix(list(entries))

    def matrix(self, rows):
        return self.lib.Matrix(rows)

    @staticmethod
    def mm(a, b):
        return a * b

    @staticmethod
    def T(a):
        return a.T

    @staticmethod
    def hstack(*ms):
        out = ms[0]
        for m in ms[1:]:
            out = out.row_join(m)
        return out

    @staticmethod
    def vstack(*ms):
        out = ms[0]
        for m in ms[1:]:
            out = out.col_join(m)
        return out

    def block(self, rows):
        return self.vstack(*[self.hstack(*r) for r in rows])

    @staticmethod
    def col(m, j):
        return m[:, j]

    @staticmethod
    def seg(v, a, b):
        return v[a:b, :]

    @staticmethod
    def as_column(v):
        return v

    @staticmethod
    def dot(a, b):
        return sum(a[i] * b[i] for i in range(a.shape[0]))

    def norm(self, v):
        return self.sqrt(sum(v[i] ** 2 for i in range(v.shape[0])))

    @staticmethod
    def is_zero(x, tol=None):
        return x == 0


NUMPY = _Numeric()
SYMENGINE = _Symbolic(se)
_SYMPY = []


def sympy_backend():
    """The SymPy namespace (SymPy is imported on first use)."""
    if not _SYMPY:
        import sympy

        _SYMPY.append(_Symbolic(sympy))
    return _SYMPY[0]


def backend_of(*args):
    """The arithmetic namespace for these arguments: SymEngine > SymPy > NumPy."""
    kinds = {_scan(a) for a in args}
    if "symengine" in kinds:
        return SYMENGINE
    if "sympy" in kinds:
        return sympy_backend()
    return NUMPY


def _fmt(shape):
    return "(" + ", ".join("n" if s is None else str(s) for s in shape) + ("," if len(shape) == 1 else "") + ")"
