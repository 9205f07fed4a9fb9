"""Controllers on the compiled model's derivatives: LQR and a box-constrained iLQR.

- :func:`lqr` — the discrete linear-quadratic regulator of ``x' = A x + B u`` (the Riccati equation, by scipy);
- :func:`ilqr` — iterative LQR (Li and Todorov 2004; Tassa, Erez and Todorov 2012), with box torque limits
  by a projected-Newton QP in each backward step (Tassa, Mansard and Todorov 2014), over the compiled
  :meth:`~mr_gym.symbolic.CompiledModel.step_with_derivatives` of any arm;
- :class:`PoseCost` — reaching a pose ``T_sd`` in SE(3) (a position and a rotation error, ``log(R_sd^T R)``, ch 3),
  with regularised state and torques: the cost of Crocoddyl's reaching examples;
- :class:`StateCost` — reaching a state (quadratic, the wrapping joints' angles the short way round): a swing-up.
"""

from .ilqr import ILQRResult, PoseCost, StateCost, ilqr
from .lqr import lqr

__all__ = ["ILQRResult", "PoseCost", "StateCost", "ilqr", "lqr"]
