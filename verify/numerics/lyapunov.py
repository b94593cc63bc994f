"""Lyapunov certificates: Hurwitz (or unstable) decisions that are solved, then checked.

Computed eigenvalues of a defective matrix scatter (the reduced Laplacian of a directed path
is one Jordan block: perturbations of size eps move its eigenvalues by eps^(1/k)), so a
Hurwitz decision never rests on them. Instead we solve A Y + Y A' = -I and check the answer:

* if the residual R = A Y + Y A' + I has ||R|| = r < 1 (the rounding of its own computation
  added), then A (-Y) + (-Y) A' = I - R > 0, and by the Ostrowski-Schneider inertia theorem A
  has no imaginary eigenvalue and as many eigenvalues in the open right half plane as Y has
  negative eigenvalues;
* so Y > 0 certifies A Hurwitz, with every eigenvalue satisfying
  Re(lambda) <= -(1 - r) / (2 lambda_max(Y)) (take a left eigenvector in the equation);
* and Y with k negative eigenvalues certifies k unstable eigenvalues.

The decision is made on the balanced matrix T^-1 A T, with T a diagonal of powers of two
(scipy.linalg.matrix_balance without permutation): the similarity is exact in floating point,
so it changes no eigenvalue, and it makes badly scaled loops (delta^-2 ~ 1e11 beside entries of
order one) decidable. The certificate is returned in the original coordinates, Y = T Yb T, so
that A Y + Y A' = T (-I + R) T.

"Certified" here is in floating point with the rounding error of the checks bounded; the
rigorous-arithmetic version belongs to ``verify.certify``.

References
----------
.. [1] A. Ostrowski, H. Schneider, "Some theorems on the inertia of general matrices",
   J. Math. Anal. Appl. 4 (1962) 72-84.
"""

from dataclasses import dataclass

import warnings

import numpy as np
import scipy.linalg as sla

from verify.core.tolerances import DEFAULT, EPS, EPS_EXTENDED

__all__ = ["HurwitzCertificate", "hurwitz_certificate", "residual_rounding_bound"]


@dataclass(frozen=True)
class HurwitzCertificate:
    """The outcome of a checked Lyapunov solve for Ab Yb + Yb Ab' = -I, Ab = T^-1 A T.

    Attributes
    ----------
    status : {"hurwitz", "unstable", "undecided"}
    unstable_count : int or None
        Eigenvalues in the open right half plane, when decided.
    decay_bound : float or None
        Certified: every eigenvalue has Re <= -decay_bound (status "hurwitz").
    residual : float
        r = ||Ab Yb + Yb Ab' + I||_2 plus the rounding bound of its computation.
    Y : ndarray or None
        The certificate in the original coordinates, T Yb T (n, n), symmetric.
    reason : str
        One line: why it is decided, or why not.
    scaling : ndarray or None
        The diagonal of T (powers of two).
    """

    status: str
    unstable_count: int | None
    decay_bound: float | None
    residual: float
    Y: np.ndarray | None
    reason: str
    scaling: np.ndarray | None = None

    @property
    def certified(self):
        """True when A is certified Hurwitz."""
        return self.status == "hurwitz"

    def summary(self):
        return {"status": self.status, "unstable_count": self.unstable_count,
                "decay_bound": self.decay_bound, "residual": self.residual,
                "reason": self.reason}


def norm2_upper(M):
    """An upper bound on ||M||_2, sqrt(||M||_1 ||M||_inf), in O(n^2) instead of an SVD:
    every residual bound here needs an upper bound only."""
    M = np.abs(np.asarray(M))
    return float(np.sqrt(M.sum(axis=0).max() * M.sum(axis=1).max()))


def residual_rounding_bound(A, Y, rhs_norm):
    """A bound on the rounding error of computing A Y + Y A' + S in float64.

    Each entry of a matrix product of inner dimension n is accurate to n eps |A| |Y|
    (entrywise); we use the 2-norm version with a factor for the two products and the sums.
    """
    n = A.shape[0]
    return 4 * (n + 2) * EPS * (2 * norm2_upper(A) * norm2_upper(Y) + rhs_norm)


REFINEMENT_STEPS = 4


def refined_lyapunov(A, S):
    """X solving A X + X A' + S = 0, with iterative refinement in extended precision.

    The residual is computed in numpy longdouble and the float64 correction added to an
    extended-precision X, which shrinks the residual by up to eps / eps_extended when the
    equation is ill-conditioned (and so every bound built on the residual).

    Parameters
    ----------
    A : ndarray, shape (n, n)
    S : ndarray, shape (n, n), symmetric

    Returns
    -------
    X : ndarray of longdouble, shape (n, n), symmetric
    bound : float
        ||A X + X A' + S||_2 plus the rounding bound of its extended-precision computation.

    Raises
    ------
    np.linalg.LinAlgError, ValueError
        From the float64 solver.
    """
    with warnings.catch_warnings():
        # scipy warns when it perturbs a near-singular equation; callers check the residual.
        warnings.simplefilter("ignore", RuntimeWarning)
        X = sla.solve_continuous_lyapunov(A, -S)
        X = (X + X.T) / 2
        if not np.isfinite(X).all():
            return np.asarray(X, np.longdouble), np.inf
        rounding = residual_rounding_bound(A, X, norm2_upper(S)) * EPS_EXTENDED / EPS
        A_x, S_x, X_x = (np.asarray(M, np.longdouble) for M in (A, S, X))
        best = None
        for _ in range(REFINEMENT_STEPS + 1):
            R = A_x @ X_x + X_x @ A_x.T + S_x
            bound = norm2_upper(np.asarray(R, float)) + rounding
            if best is None or bound < best[1]:
                best = (X_x.copy(), bound)
            if bound <= 4 * rounding or not np.isfinite(bound):
                break
            D = sla.solve_continuous_lyapunov(A, -np.asarray(R, float))
            X_x = X_x + np.asarray((D + D.T) / 2, np.longdouble)
    return best


def balance(A):
    """(Ab, t): Ab = T^-1 A T exactly, T = diag(t) with powers of two."""
    A = np.asarray(A, float)
    if not np.isfinite(A).all():
        return A, np.ones(A.shape[0])
    Ab, (t, _) = sla.matrix_balance(A, permute=False, separate=True)
    return Ab, t


def hurwitz_certificate(A, tol=DEFAULT):
    """Decide whether A is Hurwitz, with the sharpest decay bound two certificates give.

    The plain certificate (Ab Yb + Yb Ab' = -I) proves the decision; its decay bound
    (1 - r) / (2 lambda_max(Yb)) is weak for non-normal A. A second certificate for
    Ab + alpha I, with alpha half the computed spectral abscissa, proves decay rate >= alpha
    whenever it succeeds (computed eigenvalues only choose alpha; they prove nothing).

    Parameters
    ----------
    A : ndarray, shape (n, n)
    tol : Tolerances
        Uses ``lyapunov_residual`` and ``definiteness_factor``.

    Returns
    -------
    HurwitzCertificate
        ``status`` "undecided" when the solve fails, the residual is too large (an eigenvalue
        on or too near the imaginary axis, or A too ill-conditioned), or Yb is too close to
        singular to read its inertia.
    """
    Ab, t = balance(A)
    cert = _plain_certificate(Ab, t, tol)
    if cert.status != "hurwitz":
        return cert
    abscissa = float(np.max(np.linalg.eigvals(Ab).real))
    if not abscissa < 0:
        return cert
    alpha = -abscissa / 2
    shifted = _plain_certificate(Ab + alpha * np.eye(Ab.shape[0]), t, tol)
    if shifted.status == "hurwitz" and alpha + shifted.decay_bound > cert.decay_bound:
        decay = alpha + shifted.decay_bound
        return HurwitzCertificate(
            "hurwitz", 0, float(decay), cert.residual, cert.Y,
            f"Y > 0 with residual {cert.residual:.1e}, and A + {alpha:.4g} I certified too: "
            f"every eigenvalue has Re <= {-decay:.4g}", t)
    return cert


def _plain_certificate(Ab, t, tol):
    n = Ab.shape[0]

    def undecided(residual, Y, reason):
        return HurwitzCertificate("undecided", None, None, residual, Y, reason, t)

    if not np.isfinite(Ab).all():
        return undecided(np.inf, None, "A is not finite")
    try:
        Yb_x, residual = refined_lyapunov(Ab, np.eye(n))
    except (np.linalg.LinAlgError, ValueError) as exc:
        return undecided(np.inf, None, f"the Lyapunov solve failed ({exc})")
    Yb = np.asarray(Yb_x, float)
    if not np.isfinite(Yb).all():
        return undecided(np.inf, None,
                         "the Lyapunov solution is not finite (eigenvalue on the axis)")
    # Rounding Yb to float64 perturbs the residual by at most 2 ||Ab|| ||Yb - Yb_x||.
    residual += 2 * norm2_upper(Ab) * float(np.abs(Yb_x - Yb).max()) * n
    Y = t[:, None] * Yb * t[None, :]
    if not np.isfinite(residual) or residual > tol.lyapunov_residual:
        return undecided(residual, Y,
                         f"Lyapunov residual {residual:.2e} exceeds {tol.lyapunov_residual:.0e}"
                         " (an eigenvalue on or near the imaginary axis, or A too "
                         "ill-conditioned)")
    eigs = np.linalg.eigvalsh(Yb)
    ynorm = max(abs(eigs[0]), abs(eigs[-1]))
    smallest = np.min(np.abs(eigs))
    floor = tol.definiteness_factor * n * EPS * ynorm
    # Only the accuracy of eigvalsh on the computed Y matters for its inertia: the inertia
    # theorem applies to the computed Y with its own residual.
    if smallest <= floor:
        return undecided(residual, Y,
                         "the certificate Y is too close to singular to read its inertia "
                         f"(condition {ynorm / max(smallest, 1e-300):.1e})")
    negative = int(np.sum(eigs < 0))
    if negative:
        return HurwitzCertificate(
            "unstable", negative, None, residual, Y,
            f"Y has {negative} negative eigenvalue(s): A has {negative} eigenvalue(s) in the "
            "open right half plane (inertia theorem)", t)
    decay = (1 - residual) / (2 * eigs[-1])
    return HurwitzCertificate(
        "hurwitz", 0, float(decay), residual, Y,
        f"Y > 0 with residual {residual:.1e}: every eigenvalue has Re <= {-decay:.4g}", t)
