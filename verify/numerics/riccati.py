"""The two algebraic Riccati equations of the paper.

(arespecial)   A'P + PA - P B B' P + I = 0,                      P > 0, A - BB'P Hurwitz;
(arespecial3)  Q A' + A Q + E E' - delta^-2 Q C'C Q + rho^2 Q^2 = 0,     Q_rho > 0.

Each is solved two independent ways (the ordered Schur form of its Hamiltonian, and scipy's
CARE solver; for (arespecial3) in its dual form with the indefinite weight
diag(delta^2 I, -rho^-2 I)). Every answer is post-checked (symmetric, residual small relative
to the size of its terms, definite, closed loop Hurwitz) and refused when it fails, in the
manner of scipy.linalg's own solvers.

References
----------
.. [1] A. J. Laub, "A Schur method for solving algebraic Riccati equations", IEEE TAC 24, 1979.
.. [2] P. Benner, A. J. Laub, V. Mehrmann, "A collection of benchmark examples for the numerical
   solution of algebraic Riccati equations I: continuous-time case", TU Chemnitz, 1995.
"""

from dataclasses import dataclass, field, replace

import numpy as np
import scipy.linalg as sla

from verify.core.errors import InputError, NotApplicableError, SolverError
from verify.core.tolerances import DEFAULT, EPS
from verify.numerics import lyapunov

__all__ = [
    "RiccatiSolution",
    "solve_P",
    "solve_Q",
    "solve_Q_checked",
    "admissible_Q",
    "delta_max",
    "choose_delta",
    "riccati_residual_P",
    "riccati_residual_Q",
]


@dataclass(frozen=True)
class RiccatiSolution:
    """A post-checked solution of (arespecial) or (arespecial3).

    Attributes
    ----------
    X : ndarray, shape (n, n)
        The symmetric solution (P or Q_rho).
    equation : str
        ``"arespecial"`` or ``"arespecial3"``.
    method : str
        ``"schur"`` or ``"care"``.
    residual : float
        2-norm of the residual with X put back into the equation.
    relative_residual : float
        ``residual`` divided by the sum of the 2-norms of the equation's terms.
    min_eigenvalue, max_eigenvalue : float
        Extreme eigenvalues of X.
    closed_loop : ndarray, shape (n, n)
        A - BB'P, or A - delta^-2 Q C'C, the matrix the paper needs Hurwitz.
    certificate : lyapunov.HurwitzCertificate
        The checked Lyapunov certificate that ``closed_loop`` is Hurwitz.
    params : dict
        rho and delta where they apply.
    agreement : float or None
        Relative difference to the second method's solution (set by the ``*_checked`` solvers).
    """

    X: np.ndarray
    equation: str
    method: str
    residual: float
    relative_residual: float
    min_eigenvalue: float
    max_eigenvalue: float
    closed_loop: np.ndarray
    certificate: object
    params: dict = field(default_factory=dict)
    agreement: float | None = None

    @property
    def condition(self):
        """2-norm condition number of X."""
        return self.max_eigenvalue / self.min_eigenvalue

    def summary(self):
        """JSON-ready summary (the matrix itself included)."""
        return {
            "equation": self.equation,
            "method": self.method,
            "X": self.X.tolist(),
            "residual": self.residual,
            "relative_residual": self.relative_residual,
            "min_eigenvalue": self.min_eigenvalue,
            "max_eigenvalue": self.max_eigenvalue,
            "condition": self.condition,
            "closed_loop_decay_bound": self.certificate.decay_bound,
            "agreement": self.agreement,
            **self.params,
        }


# ---------------------------------------------------------------------------------------------
# residuals


def riccati_residual_P(A, B, P):
    """Residual of (arespecial) and the sum of the norms of its terms.

    Returns
    -------
    residual : ndarray, shape (n, n)
    scale : float
        ||A'P|| + ||PA|| + ||PBB'P|| + 1 (2-norms).
    """
    AtP = A.T @ P
    PB = P @ B
    PBBP = PB @ PB.T
    residual = AtP + AtP.T - PBBP + np.eye(A.shape[0])
    scale = 2 * np.linalg.norm(AtP, 2) + np.linalg.norm(PBBP, 2) + 1.0
    return residual, scale


def riccati_residual_Q(A, C, E, Q, rho, delta):
    """Residual of (arespecial3) and the sum of the norms of its terms."""
    AQ = A @ Q
    EE = E @ E.T
    QC = Q @ C.T
    QCCQ = QC @ QC.T / delta**2
    QQ = rho**2 * (Q @ Q)
    residual = AQ + AQ.T + EE - QCCQ + QQ
    scale = (2 * np.linalg.norm(AQ, 2) + np.linalg.norm(EE, 2) + np.linalg.norm(QCCQ, 2)
             + np.linalg.norm(QQ, 2))
    return residual, scale


# ---------------------------------------------------------------------------------------------
# the data of each equation in the CARE form  a'X + Xa - X G X + q = 0


def care_data_P(model):
    """(a, G, q) of (arespecial): a = A, G = BB', q = I."""
    return model.A, model.B @ model.B.T, np.eye(model.A.shape[0])


def care_data_Q(model, rho, delta):
    """(a, G, q) of (arespecial3): a = A', G = delta^-2 C'C - rho^2 I, q = EE'."""
    _check_rho_delta(rho, delta)
    n = model.A.shape[0]
    return (model.A.T, model.C.T @ model.C / delta**2 - rho**2 * np.eye(n),
            model.E @ model.E.T)


def all_symmetric_solutions(a, G, q, max_order=6):
    """Every real symmetric solution of a'X + Xa - XGX + q = 0, from the n-dimensional
    invariant subspaces of the Hamiltonian [[a, -G], [-q, -a']] spanned by eigenvectors.

    With 2n distinct eigenvalues, the n-dimensional invariant subspaces are the spans of n
    eigenvectors; those that are graphs [I; X] with X real symmetric are exactly the real
    symmetric solutions (the Lagrangian ones). Brute force over the C(2n, n) subsets closed
    under conjugation, so only for n <= ``max_order``.

    Returns
    -------
    solutions : list of ndarray
    complete : bool
        False when the Hamiltonian's eigenvalues are not well separated (a repeated eigenvalue
        has a continuum or a defective structure, and the enumeration proves nothing).
    """
    from itertools import combinations

    n = a.shape[0]
    if n > max_order:
        raise InputError("n", f"the enumeration of all solutions is for n <= {max_order}")
    H = np.block([[a, -G], [-q, -a.T]])
    eigs, V = np.linalg.eig(H)
    gaps = np.abs(eigs[:, None] - eigs[None, :])
    np.fill_diagonal(gaps, np.inf)
    separated = bool(gaps.min() > 1e6 * EPS * np.linalg.norm(H, 1)
                     and np.linalg.cond(V) < 1 / (1e4 * EPS))
    out = []
    for subset in combinations(range(2 * n), n):
        chosen = eigs[list(subset)]
        if not np.allclose(np.sort_complex(chosen), np.sort_complex(chosen.conj()),
                           rtol=1e-9, atol=1e-12 * np.abs(eigs).max()):
            continue
        U1, U2 = V[:n, list(subset)], V[n:, list(subset)]
        if np.linalg.cond(U1) > 1 / (1e6 * EPS):
            continue
        X = np.linalg.solve(U1.T, U2.T).T
        scale = max(np.linalg.norm(X, 2), 1e-300)
        if np.abs(X.imag).max() > 1e-8 * scale or np.abs(X - X.T).max() > 1e-8 * scale:
            continue
        X = ((X + X.T) / 2).real
        if _relative_residual_care(a, G, q, X) < 1e-8:
            out.append(X)
    return out, separated


def _relative_residual_care(a, G, q, X):
    F = a.T @ X + X @ a - X @ G @ X + q
    scale = (2 * np.linalg.norm(a.T @ X, 2) + np.linalg.norm(X @ G @ X, 2)
             + np.linalg.norm(q, 2))
    return float(np.linalg.norm(F, 2) / scale)


# ---------------------------------------------------------------------------------------------
# the two solution methods of a CARE  a'X + Xa - X G X + q = 0


def _stable_subspace_solution(a, G, q):
    """X = U2 U1^-1 from the stable invariant subspace of the Hamiltonian [[a, -G], [-q, -a']].

    Raises
    ------
    NotApplicableError
        The Hamiltonian has eigenvalues on the imaginary axis, or U1 is singular: no
        stabilizing solution.
    """
    n = a.shape[0]
    H = np.block([[a, -G], [-q, -a.T]])
    eigs = np.linalg.eigvals(H)
    scale = np.linalg.norm(H, 1)
    on_axis = np.abs(eigs.real) <= 1e3 * n * EPS * scale
    if np.any(on_axis):
        # Within rounding of the axis float64 cannot tell an imaginary eigenvalue (no
        # stabilizing solution) from a small real part (an ill-conditioned one).
        raise SolverError(
            "the Hamiltonian has eigenvalues within rounding of the imaginary axis "
            f"(|Re| <= {1e3 * n * EPS * scale:.1e}): float64 cannot decide solvability")
    try:
        T, Z, sdim = sla.schur(H, output="real", sort="lhp")
    except np.linalg.LinAlgError as exc:
        # LAPACK's reordering fails when eigenvalues are too close to separate: a limit of
        # float64 on this Hamiltonian, not an answer about the equation
        raise SolverError(f"ordered Schur form of the Hamiltonian failed: {exc}") from None
    if sdim != n:
        raise NotApplicableError(f"the Hamiltonian has {sdim} stable eigenvalues, not {n}")
    U1, U2 = Z[:n, :n], Z[n:, :n]
    if np.linalg.cond(U1) > 1 / (1e3 * EPS):
        raise NotApplicableError("the stable invariant subspace is not a graph (U1 singular):"
                                 " no stabilizing solution")
    X = np.linalg.solve(U1.T, U2.T).T
    return (X + X.T) / 2


def _care_solution(a, b, q, r):
    """scipy's CARE a'X + Xa - X b r^-1 b' X + q = 0 (r may be indefinite)."""
    try:
        X = sla.solve_continuous_are(a, b, q, r)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise NotApplicableError(f"scipy's CARE solver found no stabilizing solution ({exc})")
    return (X + X.T) / 2


# ---------------------------------------------------------------------------------------------
# post-conditions


def _postcheck(X, residual, scale, closed_loop, equation, method, params, tol):
    """Refuse a solution that is not symmetric-definite, accurate, and stabilizing."""
    res = float(np.linalg.norm(residual, 2))
    # the terms' size (scale) is 0 only for the zero equation, solved exactly by X = 0
    rel = res / scale if scale > 0 else (0.0 if res == 0 else np.inf)
    if not np.isfinite(X).all():
        raise SolverError(f"{equation} ({method}): the solution is not finite")
    if rel > tol.riccati_residual:
        raise SolverError(f"{equation} ({method}): relative residual {rel:.2e} exceeds "
                          f"{tol.riccati_residual:.0e}")
    eigs = np.linalg.eigvalsh(X)
    floor = tol.definiteness_factor * X.shape[0] * EPS * max(abs(eigs[-1]), abs(eigs[0]))
    if eigs[0] < -floor:
        raise NotApplicableError(f"{equation} ({method}): the stabilizing solution is not "
                                 f"positive definite (smallest eigenvalue {eigs[0]:.3e})")
    if eigs[0] <= floor:
        raise SolverError(f"{equation} ({method}): the smallest eigenvalue {eigs[0]:.3e} is "
                          f"within rounding ({floor:.1e}) of zero: definiteness undecided")
    certificate = lyapunov.hurwitz_certificate(closed_loop, tol=tol)
    if not certificate.certified:
        raise SolverError(f"{equation} ({method}): closed loop not certified Hurwitz "
                          f"({certificate.reason})")
    return RiccatiSolution(
        X=X, equation=equation, method=method,
        residual=float(np.linalg.norm(residual, 2)), relative_residual=rel,
        min_eigenvalue=float(eigs[0]), max_eigenvalue=float(eigs[-1]),
        closed_loop=closed_loop, certificate=certificate, params=params)


# ---------------------------------------------------------------------------------------------
# (arespecial)


def solve_P(model, method="schur", tol=DEFAULT):
    """Solve (arespecial) A'P + PA - PBB'P + I = 0 for the stabilizing P > 0.

    Parameters
    ----------
    model : AgentModel
        Uses A (n, n) and B (n, m).
    method : {"schur", "care"}
        Ordered Schur form of the Hamiltonian, or ``scipy.linalg.solve_continuous_are``.
    tol : Tolerances

    Returns
    -------
    RiccatiSolution
        With ``closed_loop`` = A - BB'P.

    Raises
    ------
    NotApplicableError
        (A, B) admits no stabilizing solution (not stabilizable).
    SolverError
        The solution fails its post-conditions.
    """
    A, B = model.A, model.B
    n = A.shape[0]
    G = B @ B.T
    if method == "schur":
        P = _stable_subspace_solution(A, G, np.eye(n))
    elif method == "care":
        P = _care_solution(A, B, np.eye(n), np.eye(B.shape[1]))
    else:
        raise InputError("method", f"expected 'schur' or 'care', got {method!r}")
    residual, scale = riccati_residual_P(A, B, P)
    return _postcheck(P, residual, scale, A - G @ P, "arespecial", method, {}, tol)


def solve_P_checked(model, tol=DEFAULT):
    """P by the Schur method, refused unless scipy's CARE solver agrees."""
    first = solve_P(model, "schur", tol)
    second = solve_P(model, "care", tol)
    return _with_agreement(first, second, tol)


def _with_agreement(first, second, tol):
    agreement = float(np.linalg.norm(first.X - second.X, 2) / np.linalg.norm(first.X, 2))
    if agreement > tol.riccati_agreement:
        raise SolverError(f"{first.equation}: the Schur and CARE solutions differ by "
                          f"{agreement:.2e} (relative), more than {tol.riccati_agreement:.0e}")
    return replace(first, agreement=agreement)


# ---------------------------------------------------------------------------------------------
# (arespecial3)


def _check_rho_delta(rho, delta):
    if not (isinstance(rho, (int, float)) and np.isfinite(rho) and rho > 0):
        raise InputError("rho", f"expected a finite number > 0, got {rho!r}")
    if not (isinstance(delta, (int, float)) and np.isfinite(delta) and delta > 0):
        raise InputError("delta", f"expected a finite number > 0 or 'auto', got {delta!r}")


def solve_Q(model, rho, delta, method="schur", tol=DEFAULT):
    """Solve (arespecial3) for Q_rho > 0.

    The equation is the dual CARE  A Q + Q A' - Q (delta^-2 C'C - rho^2 I) Q + EE' = 0, i.e.
    ``solve_continuous_are(A', [C', I], EE', diag(delta^2 I_p, -rho^-2 I_n))``. Any Q > 0
    solving it makes A - delta^-2 Q C'C Hurwitz: the equation rearranges to
    A_o Q + Q A_o' = -(EE' + delta^-2 QC'CQ + rho^2 Q^2) < 0.

    Parameters
    ----------
    model : AgentModel
        Uses A (n, n), C (p, n), E (n, w).
    rho, delta : float
        Positive.
    method : {"schur", "care"}
    tol : Tolerances

    Returns
    -------
    RiccatiSolution
        With ``closed_loop`` = A - delta^-2 Q C'C and ``params`` = {rho, delta}.

    Raises
    ------
    NotApplicableError
        No admissible Q_rho > 0 at this delta (no stabilizing solution, or not definite).
    SolverError
        The solution fails its accuracy post-conditions.
    """
    _check_rho_delta(rho, delta)
    A, C, E = model.A, model.C, model.E
    n, p = A.shape[0], C.shape[0]
    G = C.T @ C / delta**2 - rho**2 * np.eye(n)
    EE = E @ E.T
    if method == "schur":
        Q = _stable_subspace_solution(A.T, G, EE)
    elif method == "care":
        b = np.hstack([C.T, np.eye(n)])
        r = sla.block_diag(delta**2 * np.eye(p), -np.eye(n) / rho**2)
        Q = _care_solution(A.T, b, EE, r)
    else:
        raise InputError("method", f"expected 'schur' or 'care', got {method!r}")
    residual, scale = riccati_residual_Q(A, C, E, Q, rho, delta)
    closed = A - Q @ C.T @ C / delta**2
    return _postcheck(Q, residual, scale, closed, "arespecial3", method,
                      {"rho": float(rho), "delta": float(delta)}, tol)


def solve_Q_checked(model, rho, delta, tol=DEFAULT):
    """Q_rho by the Schur method, refused unless scipy's CARE solver agrees.

    Raises
    ------
    NotApplicableError
        Neither method finds an admissible Q_rho > 0.
    SolverError
        One method fails its post-conditions, or the two disagree.
    """
    first = solve_Q(model, rho, delta, "schur", tol)
    second = solve_Q(model, rho, delta, "care", tol)
    return _with_agreement(first, second, tol)


def admissible_Q(model, rho, delta, tol=DEFAULT):
    """True when (arespecial3) has a post-checked Q_rho > 0 at this delta (Schur method)."""
    return admissibility_Q(model, rho, delta, tol) == "yes"


def admissibility_Q(model, rho, delta, tol=DEFAULT):
    """"yes" (a post-checked Q_rho > 0), "no" (no admissible solution), or "unknown" (float64
    cannot decide: the solution fails its accuracy post-conditions)."""
    try:
        solve_Q(model, rho, delta, "schur", tol)
    except NotApplicableError:
        return "no"
    except SolverError:
        return "unknown"
    return "yes"


def delta_max(model, rho, tol=DEFAULT, rel_precision=1e-6, search=(1e-12, 1e6)):
    """The largest delta admitting Q_rho > 0, by bisection on log(delta).

    The admissible deltas form an interval (0, delta_max): (arespecial3) is the H-infinity
    filtering Riccati equation of level 1 for estimating rho x from y = C x + delta v, and
    less measurement noise never makes the filtering problem harder. At delta_max the
    Hamiltonian reaches the imaginary axis or Q_rho grows without bound (for the paper's
    triple integrator it blows up), so the bisection locates the edge of *numerically*
    admissible deltas (post-checks pass) to relative precision ``rel_precision``.

    Returns
    -------
    float
        delta_max, or ``inf`` when every delta up to ``search[1]`` is admissible.

    Raises
    ------
    NotApplicableError
        No delta down to ``search[0]`` is admissible.
    SolverError
        No delta was found admissible and float64 could not decide some of them.
    """
    return largest_admissible(lambda d: admissibility_Q(model, rho, d, tol),
                              f"rho = {rho:g}", rel_precision, search)


def largest_admissible(answer, where, rel_precision=1e-6, search=(1e-12, 1e6)):
    """The edge of the interval (0, delta_max) on which ``answer(delta) == "yes"``.

    Steps down from 1e-2 by decades to the first admissible delta, up by decades past the
    edge, then bisects on log(delta). ``answer`` returns "yes", "no" or "unknown".
    """
    lo_bound, hi_bound = search
    lo, undecided = None, False
    d = 1e-2
    while d >= lo_bound:
        verdict = answer(d)
        if verdict == "yes":
            lo = d
            break
        undecided |= verdict == "unknown"
        d /= 10
    if lo is None:
        if undecided:
            raise SolverError(f"cannot decide which deltas admit Q_rho > 0 at {where} "
                              "(the solutions fail their accuracy checks)")
        raise NotApplicableError(f"no delta >= {lo_bound:g} admits Q_rho > 0 at {where}")
    hi = lo * 10
    while answer(hi) == "yes":
        lo, hi = hi, hi * 10
        if hi > hi_bound:
            return float("inf")
    while hi / lo - 1 > rel_precision:
        mid = float(np.sqrt(lo * hi))
        if answer(mid) == "yes":
            lo = mid
        else:
            hi = mid
    return float(lo)


def choose_delta(model, rho, spec, tol=DEFAULT):
    """The delta of a case and how it was chosen.

    Parameters
    ----------
    spec : float or "auto"
        An explicit delta is never replaced; ``"auto"`` takes delta_max(rho) / 2.

    Returns
    -------
    delta : float
    how : str
        ``"explicit"`` or ``"auto: delta_max/2 with delta_max = ..."``.
    """
    if spec == "auto":
        dmax = delta_max(model, rho, tol)
        if not np.isfinite(dmax):
            return 1.0, "auto: every delta admissible, delta = 1"
        return dmax / 2, f"auto: delta_max/2 with delta_max = {dmax:.6g}"
    _check_rho_delta(rho, spec)
    return float(spec), "explicit"
