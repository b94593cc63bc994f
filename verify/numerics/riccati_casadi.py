"""A third, independent solution of the Riccati equations, with casadi.

Both methods work on the CARE form  a'X + Xa - X G X + q = 0  (see ``riccati.care_data_P`` and
``riccati.care_data_Q``) in diagonally scaled coordinates X = D Xs D, the equation multiplied
by D^-1 on both sides, so that the unknowns are of order one (Q_rho of the paper's example
spans six orders of magnitude). D is the only information taken from another solver: the
square roots of a reference solution's diagonal.

* ``newton``: casadi's rootfinder ("newton") on the n(n+1)/2 entries of the symmetric
  unknown, with the exact Jacobian of casadi's automatic differentiation.
* ``ipopt``: the NLP  min ||F(L L')||_F^2  over lower-triangular L with a nonnegative
  diagonal (Cholesky parametrization: the answer is positive semidefinite by construction),
  then polished by ``newton``.

Newton is local: from far away it converges to other solutions of the equation, which is how
``multistart_roots`` finds them (an independent count for the uniqueness claims).

References
----------
.. [1] J. A. E. Andersson et al., "CasADi: a software framework for nonlinear optimization and
   optimal control", Math. Prog. Comp. 11 (2019) 1-36.
.. [2] A. Waechter, L. T. Biegler, "On the implementation of an interior-point filter
   line-search algorithm for large-scale nonlinear programming", Math. Prog. 106 (2006).
"""

from dataclasses import dataclass

import numpy as np

__all__ = ["CasadiSolution", "newton", "ipopt", "multistart_roots", "positive_definite_root",
           "continuation", "relative_residual", "care_closed_loop_abscissa", "NEWTON_REL_TOL",
           "ATTAINABLE_REL_RESIDUAL"]

# Newton stops when the scaled residual is below this times the size of the scaled terms.
NEWTON_REL_TOL = 1e-12
#: The unscaled relative residual a root of an ill-conditioned equation can attain: Newton
#: accepts an answer below it even when casadi's own (scaled) test did not stop.
ATTAINABLE_REL_RESIDUAL = NEWTON_REL_TOL * 1e4
NEWTON_MAX_ITER = 100
IPOPT_TOL = 1e-24
IPOPT_MAX_ITER = 3000


@dataclass(frozen=True)
class CasadiSolution:
    X: np.ndarray
    method: str
    converged: bool
    relative_residual: float
    status: str


def _scaled(a, G, q, D):
    Di = 1.0 / D
    return (D[:, None] * a * Di[None, :], D[:, None] * G * D[None, :],
            Di[:, None] * q * Di[None, :])


def _scale_of(a, G, q):
    return 2 * np.linalg.norm(a, 2) + np.linalg.norm(G, 2) + np.linalg.norm(q, 2)


def relative_residual(a, G, q, X):
    """||a'X + Xa - XGX + q||_2 over the sum of the 2-norms of its terms (unscaled)."""
    F = a.T @ X + X @ a - X @ G @ X + q
    scale = 2 * np.linalg.norm(a.T @ X, 2) + np.linalg.norm(X @ G @ X, 2) + np.linalg.norm(q, 2)
    return float(np.linalg.norm(F, 2) / scale)


def _symmetric_unknown(ca, n):
    iu = np.triu_indices(n)
    x = ca.SX.sym("x", len(iu[0]))
    X = ca.SX.zeros(n, n)
    for k, (i, j) in enumerate(zip(*iu)):
        X[i, j] = x[k]
        X[j, i] = x[k]
    return x, X, iu


def _from_upper(values, n, iu):
    X = np.zeros((n, n))
    X[iu] = values
    return X + X.T - np.diag(np.diag(X))


def newton(a, G, q, X0, D=None):
    """Newton's method (exact AD Jacobian) on a'X + Xa - XGX + q = 0 from X0.

    Parameters
    ----------
    a, G, q : ndarray, shape (n, n)
        CARE data, G and q symmetric.
    X0 : ndarray, shape (n, n)
        Symmetric starting point.
    D : ndarray, shape (n,), optional
        Diagonal scaling (default: ones).

    Returns
    -------
    CasadiSolution
        ``converged`` when casadi reports success or the unscaled relative residual is below
        ``ATTAINABLE_REL_RESIDUAL`` (attainable accuracy of an ill-conditioned equation).
    """
    import casadi as ca

    n = a.shape[0]
    D = np.ones(n) if D is None else np.asarray(D, float)
    at, Gt, qt = _scaled(a, G, q, D)
    x, X, iu = _symmetric_unknown(ca, n)
    F = at.T @ X + X @ at - X @ Gt @ X + qt
    f = ca.Function("f", [x], [ca.vertcat(*[F[i, j] for i, j in zip(*iu)])])
    rf = ca.rootfinder("rf", "newton", f, {"abstol": NEWTON_REL_TOL * _scale_of(at, Gt, qt),
                                          "max_iter": NEWTON_MAX_ITER, "error_on_fail": False})
    X0s = X0 / D[:, None] / D[None, :]
    Xs = _from_upper(np.array(rf(X0s[iu])).ravel(), n, iu)
    Xn = D[:, None] * Xs * D[None, :]
    rel = relative_residual(a, G, q, Xn) if np.isfinite(Xn).all() else np.inf
    ok = bool(rf.stats().get("success")) or rel < ATTAINABLE_REL_RESIDUAL
    return CasadiSolution(Xn, "casadi-newton", ok and np.isfinite(rel), rel,
                          str(rf.stats().get("return_status", "")))


def ipopt(a, G, q, D, L0=None):
    """IPOPT on min ||F(L L')||^2 with L lower triangular, diag(L) >= 0, then Newton.

    Parameters
    ----------
    a, G, q : ndarray, shape (n, n)
    D : ndarray, shape (n,)
        Diagonal scaling; the NLP's unknown is Xs = L L' with X = D Xs D.
    L0 : ndarray, shape (n, n), optional
        Start (default: identity, i.e. X0 = diag(D^2)).

    Returns
    -------
    CasadiSolution
        The Newton-polished answer; ``status`` carries IPOPT's return status.
    """
    import casadi as ca

    n = a.shape[0]
    D = np.asarray(D, float)
    at, Gt, qt = _scaled(a, G, q, D)
    il = np.tril_indices(n)
    z = ca.SX.sym("z", len(il[0]))
    L = ca.SX.zeros(n, n)
    for k, (i, j) in enumerate(zip(*il)):
        L[i, j] = z[k]
    Xs = L @ L.T
    F = at.T @ Xs + Xs @ at - Xs @ Gt @ Xs + qt
    objective = ca.sumsqr(F) / _scale_of(at, Gt, qt) ** 2
    lbx = np.full(len(il[0]), -np.inf)
    lbx[[k for k, (i, j) in enumerate(zip(*il)) if i == j]] = 0.0
    solver = ca.nlpsol("nlp", "ipopt", {"x": z, "f": objective},
                       {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes",
                        "ipopt.tol": IPOPT_TOL, "ipopt.max_iter": IPOPT_MAX_ITER})
    L0 = np.eye(n) if L0 is None else L0
    out = solver(x0=L0[il], lbx=lbx)
    Lz = np.zeros((n, n))
    Lz[il] = np.array(out["x"]).ravel()
    X_nlp = D[:, None] * (Lz @ Lz.T) * D[None, :]
    polished = newton(a, G, q, X_nlp, D)
    status = solver.stats()["return_status"]
    return CasadiSolution(polished.X, "casadi-ipopt+newton", polished.converged,
                          polished.relative_residual, f"ipopt: {status}")


def multistart_roots(a, G, q, D, starts=40, seed=0, spread=3.0):
    """Distinct real symmetric roots found by Newton from random symmetric starts.

    Starts are D (S) D with S symmetric, entries uniform in [-spread, spread].

    Returns
    -------
    list of ndarray
        The distinct converged roots (relative distance > 1e-6 apart).
    """
    rng = np.random.default_rng(seed)
    n = a.shape[0]
    roots = []
    for _ in range(starts):
        S = rng.uniform(-spread, spread, (n, n))
        sol = newton(a, G, q, D[:, None] * ((S + S.T) / 2) * D[None, :], D)
        if not sol.converged:
            continue
        if all(np.linalg.norm(sol.X - r, 2) > 1e-6 * max(np.linalg.norm(r, 2), 1e-300)
               for r in roots):
            roots.append(sol.X)
    return roots


IPOPT_STARTS = 4


def positive_definite_root(a, G, q, D, starts=IPOPT_STARTS, seed=0):
    """The first positive definite root found by IPOPT + Newton from L0 = I, then from random
    lower-triangular starts; None when none converges to one."""
    rng = np.random.default_rng(seed)
    n = a.shape[0]
    for k in range(starts):
        L0 = np.eye(n) if k == 0 else np.tril(rng.standard_normal((n, n)))
        sol = ipopt(a, G, q, D, L0)
        if sol.converged and np.linalg.eigvalsh(sol.X)[0] > 0:
            return sol
    return None


def care_closed_loop_abscissa(a, G, X):
    """The largest real part of eig(a - G X): negative when X is the stabilizing solution of
    a'X + Xa - XGX + q = 0 (the one the Schur method computes; unique when it exists)."""
    return float(np.max(np.linalg.eigvals(a - G @ X).real))


def continuation(data, params, X0, D):
    """Newton along a path of parameters: ``data(p) -> (a, G, q)``, each solve started from
    the previous root; returns the root at ``params[-1]`` (or the first failure)."""
    X, sol = X0, None
    for p in params:
        sol = newton(*data(p), X, D)
        if not sol.converged or np.linalg.eigvalsh(sol.X)[0] <= 0:
            # a step that jumps to another (indefinite) root has left the branch
            return CasadiSolution(sol.X, "casadi-newton-continuation", False,
                                  sol.relative_residual, f"left the branch at {p:.6g}")
        X = sol.X
    return CasadiSolution(sol.X, "casadi-newton-continuation", sol.converged,
                          sol.relative_residual, sol.status)
