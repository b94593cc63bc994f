"""Iterative refinement of a structured Gramian, its residual in extended precision.

Where the loop is ill-conditioned (long directed paths and rings, high-gain observers), the
float64 residual of the structured Gramian (``verify.structured.kron_check``) is too large
for a useful H2 bound, although the Schur-coordinate solve itself still has correct digits.
As for the dense path (``verify.numerics.lyapunov.refined_lyapunov``), the candidate is then
refined: its residual A W + W A^T + RHS is computed in numpy longdouble in the original
coordinates (where A is agent-sized Kronecker data and a sparse L-bar, so the inner
products are short), carried into Schur coordinates, and the correction D solving
A D + D A^T + R = 0 (in float64, by the same structured solve) is added to the candidate,
which is kept in longdouble. Each step divides the residual by about the float64 solve's
relative accuracy on this loop, down to the floor of the longdouble residual (its rounding
bound): up to eps / eps_extended = 2048 times lower than float64's.

Nothing here needs an error analysis of its own: the candidate is any matrix, and the bound
returned is the residual bound of ``original_residual(extended=True)``, rounding included.
When the float64 solve has no correct digit (its relative residual is at least 1), no
residual precision helps; ``precision_needed`` says what a solve would need.

References
----------
.. [1] N. J. Higham, "Accuracy and Stability of Numerical Algorithms", 2nd ed., SIAM 2002,
   ch. 12 (iterative refinement) and 16.2 (the Sylvester equation).
"""

from dataclasses import dataclass

import numpy as np

from verify.structured import kron, kron_check
from verify.core.tolerances import EPS

__all__ = ["Refinement", "refine", "precision_needed", "REFINEMENT_STEPS"]

#: At most this many corrections.
REFINEMENT_STEPS = 6
#: Stop when a correction shrinks the residual bound by less than this factor.
STALL = 0.5


@dataclass
class Refinement:
    """A refined candidate and the history of its residual bounds.

    Attributes
    ----------
    W : dict (s, t) -> ndarray (n_s, n_t, k, k) longdouble, s <= t
    residual : float
        Bound on ||A W + W A^T + RHS||_2 (extended-precision residual, rounding included).
    history : list of float
        The residual bound of the float64 candidate, then after each correction.
    """

    W: dict
    residual: float
    history: list

    @property
    def steps(self):
        return len(self.history) - 1

    def describe(self):
        trail = " -> ".join(f"{r:.1e}" for r in self.history)
        return (f"refined {self.steps} time(s), the residual in extended precision "
                f"(longdouble): {trail}")


def refine(kl, sf, W, identity=False, steps=REFINEMENT_STEPS):
    """Refine the float64 candidate ``W`` (original coordinates, from ``to_original``).

    Parameters
    ----------
    kl : KronLoop
    sf : SchurForm of ``kl``
    W : dict (s, t) -> ndarray (n_s, n_t, k, k) float
        The candidate; not modified.
    identity : bool
        The certificate equation (right-hand side I) instead of the Gramian's (B B^T).
    steps : int

    Returns
    -------
    Refinement
        The candidate with the smallest residual bound met (possibly the unrefined one).
    """
    Wx = {key: np.asarray(Z, np.longdouble) for key, Z in W.items()}
    bound, _, R = kron_check.original_residual(kl, Wx, identity, extended=True, keep=True)
    history = [bound]
    best = Refinement({key: Z.copy() for key, Z in Wx.items()}, bound, history)
    for _ in range(steps):
        if not np.isfinite(bound):
            break
        D = kron_check.to_original(kl, sf, kron.gramian(kl, sf, rhs=kron_check.to_schur(
            kl, sf, R)))
        for key in Wx:
            Wx[key] += D[key]
        del D
        new, _, R = kron_check.original_residual(kl, Wx, identity, extended=True, keep=True)
        history.append(new)
        if new < best.residual:
            best = Refinement({key: Z.copy() for key, Z in Wx.items()}, new, history)
        if not new < STALL * bound:
            break
        bound = new
    best.history = history
    return best


def precision_needed(relative_residual, target=1e-3):
    """Significant decimal digits a solve would need (an estimate, not a proof).

    A float64 solve whose relative residual is ``relative_residual`` amplifies its unit
    roundoff by about relative_residual / eps; to carry ``target`` the unit roundoff must be
    at most target / that amplification.

    Returns
    -------
    digits : int
    name : str
        The smallest common format with that many digits.
    """
    amplification = max(float(relative_residual), EPS) / EPS
    digits = int(np.ceil(-np.log10(target / amplification)))
    for name, have in (("float64", 15), ("longdouble (x87 extended)", 18),
                       ("double-double", 31), ("quad precision (binary128)", 33)):
        if digits <= have:
            return digits, name
    return digits, f"multiprecision ({digits} digits, e.g. mpmath or arb)"
