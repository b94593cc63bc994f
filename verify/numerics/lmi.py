"""LMI cross-checks of the H2 and H-infinity norms: cvxpy + Clarabel, fail-closed, post-checked.

The toolkit's primary norms come from a Gramian and a Hamiltonian iteration
(``verify.numerics.norms``); the semidefinite programs here are the independent second way. A
solver's "optimal" is never evidence by itself: every answer is re-evaluated in numpy in the
original (unscaled) inequality, and only a point that passes that re-check is used.

Problems
--------
* H2 (Boyd et al. [1]_, ch. 6, output energy / H2 bounds): minimize tr(C Th C') subject to
  ``A Th + Th A' + B B' <= -s I`` and ``Th >= 0``. With s = 0 the optimum is
  ||G||_H2^2 = tr(C W C') (W the controllability Gramian). With s > 0, any point with
  ``A Th + Th A' + B B' < 0`` and ``Th > 0`` proves A Hurwitz and ``Th - W`` positive definite
  (Th - W = int e^{At} Q e^{A't} dt with Q = -(A Th + Th A' + BB') > 0), so
  ``||G||_H2^2 < tr(C Th C')``: a certified-in-float64 upper bound once the strict inequality
  is re-checked with a margin beyond its rounding band.
* H-infinity, the bounded real lemma ([1]_ ch. 2 and 6 (L2 gain); [2]_): ||G||_inf < gamma
  if and only if there is X > 0 with
  ``L(X, gamma^2) = [[A'X + XA + C'C, XB], [B'X, -gamma^2 I]] < 0``.
  The non-strict program minimize g s.t. L(X, g) <= 0, X >= 0 has the value ||G||_inf^2.

Scaling
-------
The solver sees normalized data ``An = A / a``, ``Bn = B / b``, ``Cn = C / c`` with a, b, c the
powers of two nearest to ||A||_2, ||B||_2, ||C||_2, so the transformation and its inverse are
exact in floating point:

* Lyapunov LMI: ``A Th + Th A' + BB' = b^2 (An Thn + Thn An' + Bn Bn')`` with
  ``Th = (b^2 / a) Thn``; a slack s becomes ``s / b^2``.
* Bounded real LMI: ``L(X, g) = D Ln(Xn, gn) D`` with ``D = diag(c I_n, (c b / a) I_m)``,
  ``X = (c^2 / a) Xn`` and ``g = (c b / a)^2 gn`` (a congruence: definiteness is preserved).

Re-checks are always made on the unscaled point in the unscaled inequality.

Rounding bands
--------------
A symmetric M = F(point) evaluated in float64 from terms whose 2-norms add up to ``scale``
differs from the exact value by at most a few (N + 2) eps scale, and ``eigvalsh`` adds a
backward error of a few N eps ||M||; both are covered by
``rounding_factor * N * eps * scale`` (N the order of M). A non-strict LMI is accepted as
satisfied (to the solver's accuracy) when ``lambda_max(M) <= rounding band +
feasibility_factor * tol_feas * scale``; a strict one is certified only when
``lambda_max(M) < -rounding band``. "Certified" is in floating point with the rounding of the
checks bounded, as in ``verify.numerics.lyapunov``; the rigorous-arithmetic version belongs to
``verify.certify``.

Accuracy (measured with the default ``LMITolerances``, all Clarabel tolerances 1e-9, on the
reference problems and 80 random stable systems of order 2..8 with ||A|| spread over four
decades): H2^2 agrees with the Gramian (``verify.numerics.norms.h2_norm``) and gamma with the
Hamiltonian iteration (``verify.numerics.norms.hinf_norm``) to a relative 2.5e-9 at worst; the
tests assert 1e-7. Tighter solver tolerances (1e-10) gain one digit but end some solves
"AlmostSolved", which maps to "inaccurate" and is not used. Clarabel's infeasibility detection is
weaker: for gamma below the norm it reports PrimalInfeasible on the reference problems, but on
random systems a third to a half of the solves end in NumericalError / InsufficientProgress
("failed"); all of these fail closed (``verdict_ok`` False), none is evidence that the norm exceeds
gamma.

The reference problems (:func:`reference_problems`, systems with closed-form norms) are in
:mod:`verify.numerics.lmi_reference` and importable from here.

References
----------
.. [1] S. Boyd, L. El Ghaoui, E. Feron, V. Balakrishnan, "Linear Matrix Inequalities in System
   and Control Theory", SIAM Studies in Applied Mathematics 15, 1994.
.. [2] B. D. O. Anderson, S. Vongpanitlerd, "Network Analysis and Synthesis", Prentice-Hall,
   1973 (the bounded real lemma); see also K. Zhou, J. C. Doyle, K. Glover, "Robust and
   Optimal Control", Prentice-Hall, 1996 (the bounded real lemma, chapter 13).
.. [3] P. J. Goulart, Y. Chen, "Clarabel: an interior-point solver for conic programs with
   quadratic objectives", arXiv:2405.12762 (2024).
"""

from dataclasses import dataclass

import cvxpy as cp
import numpy as np

from verify.core.errors import InputError
from verify.numerics.lmi_reference import ReferenceProblem, reference_problems
from verify.numerics.lmi_solve import (  # noqa: F401 -- the solver's names, exposed here too
    DEFAULT_SLACK, LMI_DEFAULT, STATUS_MAP, LMIResult, LMITolerances, SolveOutcome,
    _eig_extremes, _feasibility_band, _matrix, _norm, _normalization, _rounding_band, _sym,
    _symmetric_value, _system, _unusable, map_status, solve)

__all__ = ["LMITolerances", "LMI_DEFAULT", "STATUS_MAP", "SolveOutcome", "LMIResult",
           "InequalityCheck", "ReferenceProblem", "map_status", "solve", "h2_lmi", "hinf_lmi",
           "bounded_real_feasible", "bounded_real_matrix", "lyapunov_inequality",
           "reference_problems", "DEFAULT_SLACK"]


# ---------------------------------------------------------------------------------------------
# Lyapunov inequality (no solver)


@dataclass(frozen=True)
class InequalityCheck:
    """The re-evaluation of A Theta + Theta A' + S at a given Theta.

    Attributes
    ----------
    lambda_max : float
        Largest eigenvalue of ``A Th + Th A' + S`` (Th symmetrized) in float64.
    band : float
        Its rounding band: ``rounding_factor * n * eps * (2 ||A|| ||Th|| + ||S||)``.
    margin : float
        ``-lambda_max - band``: positive when the strict inequality is certified.
    theta_min : float
        Smallest eigenvalue of Th (with ``theta_band`` its band).
    theta_band : float
    asymmetry : float
        ``||Theta - Theta'||_2 / 2`` of the given Theta (it is symmetrized before use).
    verdict : str
        "negative_definite" (lambda_max < -band), "violated" (lambda_max > band: the
        eigenvector ``witness`` has v' M v > 0 beyond rounding), or "undecided".
    witness : ndarray or None
        Unit eigenvector of lambda_max when violated.
    """

    lambda_max: float
    band: float
    margin: float
    theta_min: float
    theta_band: float
    asymmetry: float
    verdict: str
    witness: np.ndarray | None = None

    @property
    def holds(self):
        """True when A Th + Th A' + S < 0 is certified (beyond the rounding band)."""
        return self.verdict == "negative_definite"

    @property
    def theta_positive(self):
        """True when Th > 0 is certified (beyond its rounding band)."""
        return self.theta_min > self.theta_band


def _lyapunov_matrix(A, Th, S):
    M = A @ Th + Th @ A.T + S
    scale = 2 * _norm(A) * _norm(Th) + _norm(S)
    return (M + M.T) / 2, scale


def lyapunov_inequality(A, S, Theta, tol=LMI_DEFAULT):
    """Re-evaluate a candidate certificate: is ``A Theta + Theta A' + S < 0``?

    No solver: this checks a certificate given from elsewhere (e.g. a paper's
    ``Theta = P^-1 / rho``).

    Parameters
    ----------
    A : ndarray, shape (n, n)
    S : ndarray, shape (n, n), symmetric
        Symmetrized before use.
    Theta : ndarray, shape (n, n)
        Symmetrized before use; its asymmetry is recorded.
    tol : LMITolerances
        Uses ``rounding_factor``.

    Returns
    -------
    InequalityCheck

    Raises
    ------
    InputError
        Wrong shapes or non-finite entries.
    """
    A = _matrix(A, "A")
    n = A.shape[0]
    if A.shape != (n, n):
        raise InputError("A", f"a square matrix, got shape {A.shape}")
    S, Theta = _matrix(S, "S", n, n), _matrix(Theta, "Theta", n, n)
    Th = (Theta + Theta.T) / 2
    M, scale = _lyapunov_matrix(A, Th, (S + S.T) / 2)
    w, V = np.linalg.eigh(M)
    lam, band = float(w[-1]), _rounding_band(n, scale, tol)
    theta_min = float(np.linalg.eigvalsh(Th)[0])
    verdict = ("negative_definite" if lam < -band else "violated" if lam > band
               else "undecided")
    return InequalityCheck(lam, band, -lam - band, theta_min,
                           _rounding_band(n, _norm(Th), tol), _norm(Theta - Theta.T) / 2,
                           verdict, V[:, -1].copy() if verdict == "violated" else None)


# ---------------------------------------------------------------------------------------------
# H2


def _h2_problem(An, Bn, Cn, slack_n):
    n = An.shape[0]
    Th = cp.Variable((n, n), symmetric=True, name="Theta")
    lyap = An @ Th + Th @ An.T + Bn @ Bn.T + slack_n * np.eye(n)
    constraints = [_sym(lyap) << 0, Th >> 0]
    return cp.Problem(cp.Minimize(cp.trace(Cn @ Th @ Cn.T)), constraints), Th


def _trace_upper(C, Th, tol):
    """tr(C Th C') computed in float64 plus a bound on its rounding error."""
    p, n = C.shape
    t = float(np.trace(C @ Th @ C.T))
    return t + _rounding_band(n + p, p * _norm(C) ** 2 * _norm(Th), tol)


def _h2_recheck(A, B, C, Th, slack, tol):
    n = A.shape[0]
    M0, scale = _lyapunov_matrix(A, Th, B @ B.T)
    lam0 = _eig_extremes(M0)[1]
    th_min = _eig_extremes(Th)[0]
    rec = {"lambda_max": lam0 + slack, "lambda_max_no_slack": lam0,
           "rounding_band": _rounding_band(n, scale, tol),
           "feasibility_band": _feasibility_band(n, scale, tol), "scale": scale,
           "theta_min": th_min, "theta_band": _feasibility_band(n, _norm(Th), tol),
           "slack": slack}
    if slack > 0:
        rec["strict_margin"] = -lam0 - rec["rounding_band"]
        rec["theta_margin"] = th_min - _rounding_band(n, _norm(Th), tol)
    return rec


def _h2_verdict(rec, value, C, Th, tol):
    if rec["slack"] > 0:
        if rec["strict_margin"] <= 0:
            return False, (f"strict Lyapunov LMI not certified: lambda_max "
                           f"{rec['lambda_max_no_slack']:.3e} within its rounding band "
                           f"{rec['rounding_band']:.1e}")
        if rec["theta_margin"] <= 0:
            return False, f"Theta > 0 not certified: lambda_min {rec['theta_min']:.3e}"
        rec["upper_bound_squared"] = _trace_upper(C, Th, tol)
        return True, (f"A Th + Th A' + BB' < 0 certified (margin {rec['strict_margin']:.2e})"
                      f" and Th > 0: ||G||_H2^2 < {rec['upper_bound_squared']:.10g} "
                      "(certified upper bound)")
    if rec["lambda_max"] > rec["feasibility_band"]:
        return False, (f"returned Theta violates A Th + Th A' + BB' <= 0: lambda_max "
                       f"{rec['lambda_max']:.3e} > band {rec['feasibility_band']:.1e}")
    if rec["theta_min"] < -rec["theta_band"]:
        return False, f"returned Theta is not >= 0: lambda_min {rec['theta_min']:.3e}"
    return True, (f"optimal and re-checked (lambda_max {rec['lambda_max']:.2e} <= band "
                  f"{rec['feasibility_band']:.1e}): ||G||_H2^2 ~ {value:.10g} to the solver's "
                  "accuracy (not a certified bound)")


def h2_lmi(A, B, C, strict_slack=0.0, tol=LMI_DEFAULT):
    """Squared H2 norm of G(s) = C (sI - A)^-1 B from the Lyapunov LMI.

    minimize ``tr(C Th C')`` subject to ``A Th + Th A' + B B' <= -strict_slack I``,
    ``Th >= 0`` (Th symmetric), solved on the normalized data (module docstring) and re-checked
    on the unscaled Theta.

    Parameters
    ----------
    A : ndarray, shape (n, n)
    B : ndarray, shape (n, m)
    C : ndarray, shape (p, n)
    strict_slack : float, default 0
        In the original units of ``A Th + Th A' + BB'``. With 0 the optimum equals
        ||G||_H2^2 (to the solver's accuracy). With > 0 the returned Theta must satisfy the
        strict inequality with a margin beyond its rounding band (and Th > 0); then
        ``recheck["upper_bound_squared"]`` (also ``result.upper_bound_squared``) is a
        certified-in-float64 upper bound on ||G||_H2^2, larger by O(strict_slack tr(C Y C'))
        with A Y + Y A' = -I.
    tol : LMITolerances

    Returns
    -------
    LMIResult
        ``value`` is tr(C Th C') in the original units; ``variables["Theta"]`` (n, n).
        An unstable A (with a controllable unstable mode) gives status "infeasible".

    Raises
    ------
    InputError
        Wrong shapes, non-finite entries, or a negative slack.
    """
    A, B, C = _system(A, B, C)
    if not (np.isfinite(strict_slack) and strict_slack >= 0):
        raise InputError("strict_slack", f"a finite number >= 0, got {strict_slack!r}")
    s = _normalization(A, B, C)
    problem, Th_var = _h2_problem(A / s["a"], B / s["b"], C / s["c"],
                                  strict_slack / s["b"] ** 2)
    outcome = solve(problem, tol)
    if not outcome.usable or Th_var.value is None:
        return _unusable(outcome, "H2 LMI", tol)
    Th = _symmetric_value(Th_var) * (s["b"] ** 2 / s["a"])
    value = float(np.trace(C @ Th @ C.T))
    rec = _h2_recheck(A, B, C, Th, float(strict_slack), tol)
    ok, reason = _h2_verdict(rec, value, C, Th, tol)
    rec.update(normalization=s, tolerances=tol.as_dict(), solver_value=float(problem.value))
    return LMIResult(outcome.status, value, {"Theta": Th}, rec, ok, reason,
                     outcome.solver_stats)


# ---------------------------------------------------------------------------------------------
# H-infinity (bounded real lemma)


def _bounded_real_expr(An, Bn, Cn, X, g):
    m = Bn.shape[1]
    L = cp.bmat([[An.T @ X + X @ An + Cn.T @ Cn, X @ Bn], [Bn.T @ X, -g * np.eye(m)]])
    return _sym(L)


def bounded_real_matrix(A, B, C, X, g):
    """The bounded real matrix ``[[A'X + XA + C'C, XB], [B'X, -g I]]`` in numpy, and its scale.

    Returns
    -------
    L : ndarray, shape (n + m, n + m), symmetric
    scale : float
        ``2 ||A|| ||X|| + ||C||^2 + 2 ||X|| ||B|| + |g|``.
    """
    m = B.shape[1]
    XB = X @ B
    L = np.block([[A.T @ X + X @ A + C.T @ C, XB], [XB.T, -g * np.eye(m)]])
    scale = 2 * _norm(A) * _norm(X) + _norm(C) ** 2 + 2 * _norm(X) * _norm(B) + abs(g)
    return (L + L.T) / 2, scale


def _unscale_X(Xn, s):
    return Xn * (s["c"] ** 2 / s["a"])


def _gamma_scale(s):
    """gamma (original) = gamma_n * c b / a."""
    return s["c"] * s["b"] / s["a"]


def _br_recheck(A, B, C, X, g, tol):
    N = A.shape[0] + B.shape[1]
    L, scale = bounded_real_matrix(A, B, C, X, g)
    lam = _eig_extremes(L)[1]
    x_min = _eig_extremes(X)[0]
    return {"lambda_max": lam, "scale": scale,
            "rounding_band": _rounding_band(N, scale, tol),
            "feasibility_band": _feasibility_band(N, scale, tol),
            "x_min": x_min, "x_rounding_band": _rounding_band(A.shape[0], _norm(X), tol),
            "x_feasibility_band": _feasibility_band(A.shape[0], _norm(X), tol)}


def _hinf_problem(An, Bn, Cn):
    n = An.shape[0]
    X = cp.Variable((n, n), symmetric=True, name="X")
    g = cp.Variable(name="gamma_squared")
    constraints = [_bounded_real_expr(An, Bn, Cn, X, g) << 0, X >> 0]
    return cp.Problem(cp.Minimize(g), constraints), X, g


def _hinf_verdict(rec, gamma):
    if rec["lambda_max"] > rec["feasibility_band"]:
        return False, (f"returned (X, gamma^2) violates the bounded real LMI: lambda_max "
                       f"{rec['lambda_max']:.3e} > band {rec['feasibility_band']:.1e}")
    if rec["x_min"] < -rec["x_feasibility_band"]:
        return False, f"returned X is not >= 0: lambda_min {rec['x_min']:.3e}"
    gap = rec.get("solver_gap_rel")
    gap = f"{gap:.1e}" if isinstance(gap, float) else "unknown"
    return True, (f"optimal and re-checked (lambda_max {rec['lambda_max']:.2e} <= band "
                  f"{rec['feasibility_band']:.1e}): ||G||_inf ~ {gamma:.10g} to the solver's "
                  f"accuracy (relative duality gap {gap}; not a certified bound)")


def hinf_lmi(A, B, C, tol=LMI_DEFAULT):
    """H-infinity norm of G(s) = C (sI - A)^-1 B from the bounded real LMI.

    minimize ``g`` subject to ``[[A'X + XA + C'C, XB], [B'X, -g I]] <= 0``, ``X >= 0``,
    solved on the normalized data (module docstring) and re-checked on the unscaled (X, g).

    Parameters
    ----------
    A : ndarray, shape (n, n)
    B : ndarray, shape (n, m)
    C : ndarray, shape (p, n)
    tol : LMITolerances

    Returns
    -------
    LMIResult
        ``value`` is gamma^2 in the original units; ``variables`` holds ``X`` (n, n),
        ``gamma_squared`` and ``gamma`` = sqrt(gamma_squared) (also ``result.gamma``).
        ``recheck["solver_gap_rel"]`` is Clarabel's final relative duality gap (when
        available). The answer is approximate: its accuracy is the solver's, measured in the
        tests against ``verify.numerics.norms.hinf_norm`` (module docstring); a certified upper
        bound comes from ``bounded_real_feasible``.

    Raises
    ------
    InputError
        Wrong shapes or non-finite entries.
    """
    A, B, C = _system(A, B, C)
    s = _normalization(A, B, C)
    problem, X_var, g_var = _hinf_problem(A / s["a"], B / s["b"], C / s["c"])
    outcome = solve(problem, tol)
    if not outcome.usable or X_var.value is None or g_var.value is None:
        return _unusable(outcome, "bounded real LMI", tol)
    X = _unscale_X(_symmetric_value(X_var), s)
    g = float(g_var.value) * _gamma_scale(s) ** 2
    gamma = float(np.sqrt(max(g, 0.0)))
    rec = _br_recheck(A, B, C, X, g, tol)
    rec.update(solver_gap_rel=outcome.solver_stats.get("gap_rel"), normalization=s,
               tolerances=tol.as_dict())
    ok, reason = _hinf_verdict(rec, gamma)
    return LMIResult(outcome.status, g, {"X": X, "gamma_squared": g, "gamma": gamma}, rec, ok,
                     reason, outcome.solver_stats)


def _br_feasibility_problem(An, Bn, Cn, gamma_n, slack):
    # X > 0 is not imposed: when A is Hurwitz it follows from L < 0 (A'X + XA < -C'C), and
    # it is re-checked. Leaving it out measurably improves Clarabel's infeasibility detection
    # (fewer NumericalError terminations for gamma below the norm).
    n, m = An.shape[0], Bn.shape[1]
    X = cp.Variable((n, n), symmetric=True, name="X")
    L = _bounded_real_expr(An, Bn, Cn, X, gamma_n ** 2)
    return cp.Problem(cp.Minimize(0), [L << -slack * np.eye(n + m)]), X


def _br_strict_verdict(rec, gamma):
    rec["strict_margin"] = -rec["lambda_max"] - rec["rounding_band"]
    rec["x_margin"] = rec["x_min"] - rec["x_rounding_band"]
    if rec["strict_margin"] <= 0:
        return False, (f"bounded real LMI < 0 not certified at gamma = {gamma:.10g}: "
                       f"lambda_max {rec['lambda_max']:.3e} within rounding band "
                       f"{rec['rounding_band']:.1e}")
    if rec["x_margin"] <= 0:
        return False, (f"X > 0 not certified (lambda_min {rec['x_min']:.3e}): without it the "
                       "LMI proves nothing (A need not be Hurwitz)")
    return True, (f"X > 0 and the bounded real LMI < 0 certified (margin "
                  f"{rec['strict_margin']:.2e}): ||G||_inf < {gamma:.10g}")


def bounded_real_feasible(A, B, C, gamma, slack=DEFAULT_SLACK, tol=LMI_DEFAULT):
    """Certify ``||G||_inf < gamma`` by a strictly feasible point of the bounded real LMI.

    Find X with ``Ln(Xn, gamma_n^2) <= -slack I`` on the normalized data (module docstring;
    X > 0 is not imposed on the solver, since it follows when A is Hurwitz), then re-check the
    unscaled X in the unscaled LMI: ``X > 0`` and
    ``[[A'X + XA + C'C, XB], [B'X, -gamma^2 I]] < 0``, each beyond its rounding band. By the
    bounded real lemma this proves A Hurwitz and ||G||_inf < gamma.

    Parameters
    ----------
    A : ndarray, shape (n, n)
    B : ndarray, shape (n, m)
    C : ndarray, shape (p, n)
    gamma : float
        > 0, in the original units.
    slack : float, default ``DEFAULT_SLACK``
        Dimensionless, imposed on the normalized LMI; by the congruence it equals
        ``L(X) <= -slack diag(c^2 I_n, (c b / a)^2 I_m)`` in the original units.
    tol : LMITolerances

    Returns
    -------
    LMIResult
        ``verdict_ok`` True: ||G||_inf < gamma is certified (in float64). Status "infeasible"
        (gamma at or below the norm, or too close to it for the slack) never certifies
        anything. ``value`` is gamma^2; ``variables["X"]`` (n, n).

    Raises
    ------
    InputError
        Wrong shapes, non-finite entries, gamma <= 0 or slack < 0.
    """
    A, B, C = _system(A, B, C)
    if not (np.isfinite(gamma) and gamma > 0):
        raise InputError("gamma", f"a finite number > 0, got {gamma!r}")
    if not (np.isfinite(slack) and slack >= 0):
        raise InputError("slack", f"a finite number >= 0, got {slack!r}")
    s = _normalization(A, B, C)
    problem, X_var = _br_feasibility_problem(A / s["a"], B / s["b"], C / s["c"],
                                             gamma / _gamma_scale(s), slack)
    outcome = solve(problem, tol)
    if not outcome.usable or X_var.value is None:
        return _unusable(outcome, f"bounded real LMI at gamma = {gamma:.10g}", tol)
    X = _unscale_X(_symmetric_value(X_var), s)
    rec = _br_recheck(A, B, C, X, float(gamma) ** 2, tol)
    ok, reason = _br_strict_verdict(rec, gamma)
    rec.update(gamma=float(gamma), slack=slack, normalization=s, tolerances=tol.as_dict())
    return LMIResult(outcome.status, float(gamma) ** 2, {"X": X}, rec, ok, reason,
                     outcome.solver_stats)
