"""Chapter 2 of *Modern Robotics*: configuration space.

Grübler's formula for the degrees of freedom of a mechanism, and Pfaffian
velocity constraints ``A(theta) theta_dot = 0`` derived symbolically from a
closed chain's loop-closure equations.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["MECHANISMS", "Mechanism", "four_bar_loop_closure", "grubler", "pfaffian_constraints"]


def grubler(N: int, J: int, f, m: int) -> int:
    """Grübler's formula ``dof = m (N - 1 - J) + sum_i f_i`` (ch 2, eq 2.4).

    ``N`` links including ground, ``J`` joints, ``f`` the freedoms of each joint
    (a sequence of length ``J``, or one int shared by all), ``m = 3`` planar or
    ``6`` spatial. Valid when the joint constraints are independent.
    """
    if m not in (3, 6):
        raise ValueError(f"m must be 3 (planar) or 6 (spatial); got {m!r}")
    if int(N) != N or N < 1:
        raise ValueError(f"N (links, ground included) must be a positive integer; got {N!r}")
    if int(J) != J or J < 0:
        raise ValueError(f"J (joints) must be a non-negative integer; got {J!r}")
    fs = [f] * int(J) if isinstance(f, int) else list(f)
    if len(fs) != J:
        raise ValueError(f"f must give one freedom per joint: {J} joints but {len(fs)} values")
    if any(int(fi) != fi or not 1 <= fi <= m for fi in fs):
        raise ValueError(f"each joint freedom f_i must be an integer in 1..{m}; got {fs}")
    return int(m * (N - 1 - J) + sum(fs))


@dataclass(frozen=True)
class Mechanism:
    """A mechanism for :func:`grubler`, with the freedoms the book counts for it."""

    name: str
    N: int
    J: int
    f: tuple
    m: int
    note: str = ""

    @property
    def dof(self) -> int:
        return grubler(self.N, self.J, self.f, self.m)


#: The book's examples (ch 2.2.3). R and P joints have 1 freedom, U 2, S 3.
MECHANISMS = {
    "four-bar": Mechanism("four-bar linkage", 4, 4, (1, 1, 1, 1), 3, "a closed planar chain of four R joints"),
    "slider-crank": Mechanism("slider-crank", 4, 4, (1, 1, 1, 1), 3, "three R joints and one P joint"),
    "planar 5R": Mechanism("planar five-bar", 5, 5, (1,) * 5, 3, "two actuated joints fix the tip"),
    "stephenson six-bar": Mechanism("Stephenson six-bar", 6, 7, (1,) * 7, 3),
    "stewart-gough": Mechanism(
        "Stewart-Gough platform", 14, 18, (2, 1, 3) * 6, 6, "six UPS legs between base and platform"
    ),
    "delta": Mechanism(
        "Delta robot",
        17,
        21,
        (1, 1, 1, 3, 3, 3, 3) * 3,
        6,
        "three legs, each an R joint and a parallelogram of four S joints; 12 of the 15 "
        "freedoms are internal (links spinning about their own axes), so the platform has 3",
    ),
}


def four_bar_loop_closure(lengths=None):
    """The loop-closure equations ``g(theta) = 0`` of a planar four-bar (ch 2.4, eq 2.5).

    ``L1 cos th1 + L2 cos(th1+th2) + L3 cos(th1+th2+th3) + L4 cos(th1+...+th4) = 0``,
    the same with ``sin``, and ``th1 + th2 + th3 + th4 - 2 pi = 0``. Returns
    ``(g, theta, L)`` with SymPy symbols; ``lengths`` substitutes numbers for ``L``.
    """
    import sympy as sp

    th = sp.Matrix(sp.symbols("theta1:5", real=True))
    L = sp.Matrix(sp.symbols("L1:5", positive=True))
    cum = [sum(th[: i + 1]) for i in range(4)]
    g = sp.Matrix(
        [
            sum(L[i] * sp.cos(cum[i]) for i in range(4)),
            sum(L[i] * sp.sin(cum[i]) for i in range(4)),
            cum[3] - 2 * sp.pi,
        ]
    )
    if lengths is not None:
        if len(lengths) != 4:
            raise ValueError(f"lengths must give the four link lengths; got {lengths!r}")
        g = g.subs(dict(zip(L, lengths, strict=True)))
    return g, th, L


def pfaffian_constraints(g, theta):
    """The Pfaffian constraint matrix ``A(theta) = dg/dtheta`` of holonomic constraints ``g(theta) = 0``.

    Differentiating ``g(theta(t)) = 0`` in time gives ``A(theta) theta_dot = 0`` (ch 2.4, eq 2.6).
    """
    import sympy as sp

    g = sp.Matrix(g)
    theta = sp.Matrix(theta)
    if not g.free_symbols & set(theta):
        raise ValueError("g does not depend on theta: there is nothing to differentiate")
    return g.jacobian(theta)
