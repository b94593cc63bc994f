"""The LMI machinery shared by :mod:`verify.numerics.lmi`'s problems: named tolerances, the
solver call (cvxpy + Clarabel) with its statuses mapped fail-closed (an unknown status is a
failure), the result type, and the validation, scaling and bands of the inputs.
"""

import warnings
from dataclasses import asdict, dataclass, field

import cvxpy as cp
import numpy as np

from verify.core.errors import InputError
from verify.core.tolerances import EPS


@dataclass(frozen=True)
class LMITolerances:
    """The tolerances of the LMI module (passed to Clarabel explicitly; recorded in results).

    Attributes
    ----------
    tol_gap_abs, tol_gap_rel : float
        Clarabel's absolute and relative duality-gap tolerances.
    tol_feas : float
        Clarabel's primal/dual feasibility tolerance (relative to its scaled data).
    tol_infeas_abs, tol_infeas_rel : float
        Clarabel's tolerances for infeasibility certificates.
    max_iter : int
        Clarabel's iteration limit (reaching it maps to "failed").
    rounding_factor : float
        The rounding band of a re-evaluated N x N LMI matrix is
        ``rounding_factor * N * eps * scale``, scale the sum of the 2-norms of its terms.
    feasibility_factor : float
        A non-strict LMI passes its re-check when its largest eigenvalue is at most the rounding
        band plus ``feasibility_factor * tol_feas * scale`` (what the solver may leave).
    """

    tol_gap_abs: float = 1e-9
    tol_gap_rel: float = 1e-9
    tol_feas: float = 1e-9
    tol_infeas_abs: float = 1e-9
    tol_infeas_rel: float = 1e-9
    max_iter: int = 200
    rounding_factor: float = 100.0
    feasibility_factor: float = 10.0

    def solver_options(self):
        """Keyword arguments for ``problem.solve(solver=cp.CLARABEL, **options)``."""
        return {"tol_gap_abs": self.tol_gap_abs, "tol_gap_rel": self.tol_gap_rel,
                "tol_feas": self.tol_feas, "tol_infeas_abs": self.tol_infeas_abs,
                "tol_infeas_rel": self.tol_infeas_rel, "max_iter": int(self.max_iter)}

    def as_dict(self):
        """The tolerances as a JSON-ready dict."""
        return asdict(self)


LMI_DEFAULT = LMITolerances()

#: Default strict slack of ``bounded_real_feasible`` (on the normalized LMI, dimensionless).
DEFAULT_SLACK = 1e-7

#: cvxpy status -> our status. Anything not listed (None, user_limit, solver_error, ...) is
#: "failed". Only "optimal" answers are ever used, and only after their re-check.
STATUS_MAP = {
    cp.OPTIMAL: "optimal",
    cp.OPTIMAL_INACCURATE: "inaccurate",
    cp.INFEASIBLE: "infeasible",
    cp.INFEASIBLE_INACCURATE: "infeasible_inaccurate",
    cp.UNBOUNDED: "unbounded",
    cp.UNBOUNDED_INACCURATE: "unbounded_inaccurate",
}


# ---------------------------------------------------------------------------------------------
# Solving and status mapping


def map_status(cvxpy_status):
    """Map a cvxpy status string to ours, fail-closed (unknown or None -> "failed")."""
    if not isinstance(cvxpy_status, str):
        return "failed"
    return STATUS_MAP.get(cvxpy_status, "failed")


@dataclass(frozen=True)
class SolveOutcome:
    """What one Clarabel solve returned.

    Attributes
    ----------
    status : str
        One of "optimal", "inaccurate", "infeasible", "infeasible_inaccurate", "unbounded",
        "unbounded_inaccurate", "failed".
    cvxpy_status : str or None
        cvxpy's own status string.
    solver_stats : dict
        ``iterations``, ``solve_time``, ``clarabel_status`` and Clarabel's final residuals and
        gaps when available (``None`` otherwise), and the error message of a failed solve.
    """

    status: str
    cvxpy_status: str | None
    solver_stats: dict

    @property
    def usable(self):
        return self.status == "optimal"


def _clarabel_info(problem):
    """Clarabel's own final status and residuals, when cvxpy kept its solver object."""
    solver = getattr(problem, "_solver_cache", {}).get(cp.CLARABEL)
    try:
        info = solver.get_info()
        return {"clarabel_status": str(info.status), "gap_abs": float(info.gap_abs),
                "gap_rel": float(info.gap_rel), "res_primal": float(info.res_primal),
                "res_dual": float(info.res_dual)}
    except (AttributeError, TypeError, ValueError):
        return {"clarabel_status": None}


def _stats(problem, error=None):
    raw = getattr(problem, "solver_stats", None)
    stats = {"solver": cp.CLARABEL,
             "iterations": getattr(raw, "num_iters", None),
             "solve_time": getattr(raw, "solve_time", None),
             "error": error}
    stats.update(_clarabel_info(problem))
    return stats


def solve(problem, tol=LMI_DEFAULT):
    """Solve a cvxpy problem with Clarabel, tolerances passed explicitly; status fail-closed.

    Parameters
    ----------
    problem : cvxpy.Problem
    tol : LMITolerances

    Returns
    -------
    SolveOutcome
        A ``cvxpy.SolverError`` raised by the solve is caught and reported as "failed".

    Raises
    ------
    cvxpy.error.DCPError, TypeError
        A malformed problem or an unknown Clarabel setting: programming errors, not solver
        outcomes, so they are not turned into a status.
    """
    getattr(problem, "_solver_cache", {}).pop(cp.CLARABEL, None)  # no stale solver info
    try:
        with warnings.catch_warnings():
            # cvxpy warns on inaccurate answers; the status says so, and it is never used.
            warnings.filterwarnings("ignore", message="Solution may be inaccurate")
            problem.solve(solver=cp.CLARABEL, **tol.solver_options())
    except cp.error.SolverError as exc:
        return SolveOutcome("failed", None, _stats(problem, error=f"cvxpy.SolverError: {exc}"))
    cvxpy_status = problem.status
    return SolveOutcome(map_status(cvxpy_status), cvxpy_status, _stats(problem))


# ---------------------------------------------------------------------------------------------
# Results


@dataclass
class LMIResult:
    """A checked LMI answer.

    Attributes
    ----------
    status : str
        The fail-closed solver status (see ``SolveOutcome``).
    value : float or None
        The objective in the original (unscaled) units; None unless status is "optimal".
    variables : dict of str -> ndarray
        The returned point in the original units (empty unless status is "optimal").
    recheck : dict
        The numbers of the numpy re-check: largest eigenvalues, their bands, margins, the
        normalization, the tolerances, and derived bounds (``upper_bound_squared``).
    verdict_ok : bool
        True only when the status is "optimal" AND the re-check passes.
    reason : str
        One line: why the verdict is what it is.
    solver_stats : dict
        Iterations, solve time, Clarabel's own status string and residuals when available.
    """

    status: str
    value: float | None
    variables: dict
    recheck: dict
    verdict_ok: bool
    reason: str
    solver_stats: dict = field(default_factory=dict)

    @property
    def upper_bound_squared(self):
        """The certified upper bound on ||G||_H2^2 of a strict ``h2_lmi`` (else None)."""
        return self.recheck.get("upper_bound_squared")

    @property
    def gamma(self):
        """sqrt of the optimal gamma^2 of ``hinf_lmi`` (else None)."""
        return self.variables.get("gamma")

    def summary(self):
        return {"status": self.status, "value": self.value, "verdict_ok": self.verdict_ok,
                "reason": self.reason, "recheck": _jsonable(self.recheck),
                "solver_stats": _jsonable(self.solver_stats)}


def _jsonable(d):
    return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in d.items()}


def _unusable(outcome, what, tol):
    reason = (f"{what}: solver status {outcome.status!r} (cvxpy {outcome.cvxpy_status!r}); "
              "only an 'optimal' answer is used")
    if outcome.solver_stats.get("error"):
        reason += f" [{outcome.solver_stats['error']}]"
    return LMIResult(outcome.status, None, {}, {"tolerances": tol.as_dict()}, False, reason,
                     outcome.solver_stats)


# ---------------------------------------------------------------------------------------------
# Validation, scaling, bands


def _matrix(M, name, rows=None, cols=None):
    try:
        M = np.array(M, dtype=float)
    except (TypeError, ValueError):
        raise InputError(name, "a 2-d array of real numbers") from None
    if M.ndim != 2:
        raise InputError(name, f"a 2-d array, got {M.ndim} dimension(s)")
    if (rows is not None and M.shape[0] != rows) or (cols is not None and M.shape[1] != cols):
        raise InputError(name, f"shape ({rows}, {cols}), got {M.shape}")
    if not np.isfinite(M).all():
        raise InputError(name, "finite entries (no NaN or inf)")
    return M


def _system(A, B, C):
    A = _matrix(A, "A")
    n = A.shape[0]
    if A.shape != (n, n) or n == 0:
        raise InputError("A", f"a non-empty square matrix, got shape {A.shape}")
    return A, _matrix(B, "B", rows=n), _matrix(C, "C", cols=n)


def _pow2(x):
    """The power of two nearest to x (1 for x == 0): scaling by it is exact."""
    return 1.0 if x == 0 else float(2.0 ** np.round(np.log2(x)))


def _norm(M):
    return float(np.linalg.norm(M, 2)) if M.size else 0.0


def _normalization(A, B, C):
    a, b, c = (_pow2(_norm(M)) for M in (A, B, C))
    return {"a": a, "b": b, "c": c}


def _rounding_band(N, scale, tol):
    return tol.rounding_factor * N * EPS * scale


def _feasibility_band(N, scale, tol):
    return _rounding_band(N, scale, tol) + tol.feasibility_factor * tol.tol_feas * scale


def _eig_extremes(M):
    w = np.linalg.eigvalsh((M + M.T) / 2)
    return float(w[0]), float(w[-1])


def _symmetric_value(var):
    V = np.asarray(var.value, dtype=float)
    return (V + V.T) / 2


def _sym(expr):
    return (expr + expr.T) / 2
