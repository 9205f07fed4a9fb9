"""SymEngine expressions to straight-line Python: the printer of the compiler.

:func:`straight_line` eliminates common subexpressions (SymEngine's ``cse``)
and prints one assignment a line, floats at full precision and small integer
powers unrolled into multiplications. :func:`kernel_source` wraps such lines in
a numba kernel for one state (``name_1``) and a loop over a batch (``name_b``),
declared with the template's ``@kernel(signature)`` decorator
(:mod:`mr_gym.symbolic.compiler.template`).
"""

from __future__ import annotations

import math

import numpy as np
import symengine as se

__all__ = ["Printer", "kernel_source", "local_name", "program_lines", "straight_line", "unpack"]

_FUNCS = {"sin": "sin", "cos": "cos", "tan": "tan", "exp": "exp", "log": "log", "Abs": "abs"}


class Printer:
    """SymEngine expression -> Python source; ``names`` maps symbols (and CSE temporaries) to variable names."""

    def __init__(self, names):
        self.names = names

    def __call__(self, e) -> str:
        kind = type(e).__name__
        if e in self.names:
            return self.names[e]
        if kind in ("Integer", "Zero", "One", "NegativeOne"):
            return _finite(float(int(e)) if abs(int(e)) < 2**1023 else math.inf, e)
        if kind in ("Rational", "Half", "RealDouble"):
            return _finite(float(e), e)
        if kind == "Pi":
            return repr(float(np.pi))
        if kind == "Add":
            return "(" + " + ".join(self(a) for a in e.args) + ")"
        if kind == "Mul":
            args = list(e.args)
            if type(args[0]).__name__ == "NegativeOne":
                return "(-" + "*".join(self(a) for a in args[1:]) + ")"
            return "(" + "*".join(self(a) for a in args) + ")"
        if kind == "Pow":
            b, x = e.args
            bs = self(b)
            if type(x).__name__ in ("Integer", "NegativeOne") and 1 <= abs(int(x)) <= 8:
                prod = "*".join([bs] * abs(int(x)))  # a few multiplications, not a call to pow()
                return f"({prod})" if int(x) > 0 else f"(1.0/({prod}))"
            if x == se.Rational(1, 2):
                return f"sqrt({bs})"
            return f"({bs}**{self(x)})"
        if kind in _FUNCS:
            return f"{_FUNCS[kind]}({self(e.args[0])})"
        raise NotImplementedError(f"cannot print {kind}: {e}")


def _finite(x: float, e) -> str:
    """``repr(x)``, refused where ``x`` is not finite: generated code would read ``inf`` or ``nan`` as names."""
    if not math.isfinite(x):
        raise ValueError(f"the model's equations hold a constant {e} that is not a finite float: the robot's data "
                         "are too large (mr_gym.symbolic.Robot refuses entries beyond 1e12)")  # fmt: skip
    return repr(x)


def straight_line(outputs, names, indent="    ", subs=None) -> list[str]:
    """Lines assigning ``target = expr`` for each ``(target, expr)`` of ``outputs``, after common-subexpression
    elimination; ``subs`` (a dict) is substituted into the eliminated program's small expressions, not into the
    outputs themselves (symengine rebuilds a substituted expression term by term, which can take the eliminator
    hundreds of times as long on the result)."""
    targets = [t for t, _ in outputs]
    reps, reduced = se.cse([e for _, e in outputs])
    if subs:
        reps = [(sym, val.subs(subs)) for sym, val in reps]
        reduced = [e.subs(subs) for e in reduced]
    names = dict(names)
    pr = Printer(names)
    lines = []
    for i, (sym, val) in enumerate(reps):
        code = pr(val)  # printed before its own name is known: a temporary never refers to itself
        names[sym] = f"x{i}"
        lines.append(f"{indent}x{i} = {code}")
    lines += [f"{indent}{t} = {pr(e)}" for t, e in zip(targets, reduced, strict=True)]
    return lines


def program_lines(statements, outputs, names, indent="    ") -> list[str]:
    """Lines of a straight-line program: ``statements`` ``(symbol, expr)`` in order (each may use the symbols
    before it), then ``outputs`` ``(target, expr)``, after one more common-subexpression pass over all of them
    (temporaries ``y0``, ``y1``, ...; each statement's symbol printed as its own name ``str(symbol)``)."""
    exprs = [e for _, e in statements] + [e for _, e in outputs]
    reps, reduced = se.cse(exprs)
    value = dict(reps)
    names = dict(names)
    for sym, _ in statements:
        names[sym] = str(sym)
    pr = Printer(names)
    lines = []

    def need(e):
        """Emit the new temporaries ``e`` uses, each after those it uses (in order of first use: a temporary of
        statement ``j`` holds only symbols of the statements before ``j``)."""
        for a in sorted(e.free_symbols - names.keys(), key=str):
            if a in value and a not in names:  # (an earlier one's dependencies may have emitted it)
                need(value[a])
                names[a] = f"y{len(lines)}"
                lines.append(f"{indent}{names[a]} = {pr(value[a])}")

    k = len(statements)
    for (sym, _), e in zip(statements, reduced[:k], strict=True):
        need(e)
        lines.append(f"{indent}{sym} = {pr(e)}")
    for (t, _), e in zip(outputs, reduced[k:], strict=True):
        need(e)
        lines.append(f"{indent}{t} = {pr(e)}")
    return lines


def local_name(symbol) -> str:
    """The variable name of a joint symbol in generated code: ``theta_1`` -> ``q_1``, ``thetadot_1`` -> ``qd_1``."""
    return str(symbol).replace("thetaddot", "qdd").replace("thetadot", "qd").replace("theta", "q")


def unpack(symbols, arg):
    """Lines ``q_1 = q[0]``, ... reading ``symbols`` from the array ``arg``, and the symbol -> name map."""
    return [f"    {local_name(s)} = {arg}[{i}]" for i, s in enumerate(symbols)], {s: local_name(s) for s in symbols}


def _arr(rank):
    return "float64[" + ", ".join([":"] * (rank - 1) + ["::1"]) + "]"


def kernel_source(name, inputs, out_rank, lines, shared=()) -> str:
    """Source of ``name_1`` (one state) around the body ``lines``, and ``name_b`` (a loop over a batch).

    The inputs named in ``shared`` (a parametric model's ``params``) may hold one row for every state of the
    batch (shape ``(1, k)``) or one row per state (``(B, k)``); a kernel that takes them returns whether they are
    all finite (``all_finite``, the parametric template's), computing nothing for a row that is not."""
    checked = [a for a in inputs if a in shared]
    one = ", ".join(["float64[::1]"] * len(inputs) + [_arr(out_rank)])
    many = ", ".join(["float64[:, ::1]"] * len(inputs) + [_arr(out_rank + 1)])
    args = ", ".join(f"{a}[0 if {a}.shape[0] == 1 else b]" if a in shared else f"{a}[b]" for a in inputs)
    if not checked:
        ret, first, last, call = "void", [], [], [f"        {name}_1({args}, out[b])"]
    else:
        test = " and ".join(f"all_finite({a})" for a in checked)
        ret, first, last = "boolean", [f"    if not ({test}):", "        return False"], ["    return True"]
        call = [f"        if not {name}_1({args}, out[b]):", "            ok = False"]
    src = [
        f'@kernel("{ret}({one})")',
        f"def {name}_1({', '.join(inputs)}, out):",
        *first,
        *lines,
        *last,
        "",
        f'@kernel("{ret}({many})")',
        f"def {name}_b({', '.join(inputs)}, out):",
        *(["    ok = True"] if checked else []),
        f"    for b in range({inputs[0]}.shape[0]):",
        *call,
        *(["    return ok"] if checked else []),
        "",
    ]
    return "\n".join(src) + "\n"
