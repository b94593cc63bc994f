"""(arespecial3) in high precision (mpmath), for where float64 stops being trustworthy.

As rho grows, delta_max(rho) falls (like rho^-3 for the paper's triple integrator) and the
equation's data span delta^-2 ~ 1e26 against entries of order one: float64 solutions fail
their residual and agreement checks. For small n the stable invariant subspace of the
Hamiltonian is affordable at 60+ significant digits; the answer is refined by Newton steps
(each a Lyapunov equation solved as a Kronecker linear system), and trusted when two precisions
agree.

The solution Q > 0 certifies A_o = A - delta^-2 Q C'C Hurwitz without an eigenvalue
computation: the equation rearranges to A_o Q + Q A_o' = -(EE' + delta^-2 QC'CQ + rho^2 Q^2)
+ Res, whose right side is <= -(rho^2 lambda_min(Q)^2 - ||Res||) I < 0.
"""

from dataclasses import dataclass

import mpmath as mp
import numpy as np

from verify.core.errors import NotApplicableError, SolverError

__all__ = ["MPSolution", "solve_Q_mp", "delta_max_mp", "DEFAULT_DPS"]

DEFAULT_DPS = 60
# Below delta = 1e-6 the data span delta^-2 against order one and the eigenvectors lose digits
# in proportion: add this many digits per decade of delta below 1e-6.
DPS_PER_DECADE = 3
CHECK_DPS_EXTRA = 30          # the second precision used to confirm the first
NEWTON_STEPS = 3
AGREEMENT_DIGITS = 20         # two precisions must agree to this many digits


@dataclass(frozen=True)
class MPSolution:
    """Q_rho in high precision, rounded to float64 for downstream use."""

    X: np.ndarray
    dps: int
    min_eigenvalue: float
    max_eigenvalue: float
    relative_residual: float
    decay_bound: float
    agreement_digits: float
    forward_error: float


def _mpm(a):
    return mp.matrix(np.asarray(a, float).tolist())


def _data(model, rho, delta):
    rho, delta = mp.mpf(rho), mp.mpf(delta)
    A, C, E = _mpm(model.A), _mpm(model.C), _mpm(model.E)
    n = A.rows
    G = C.T * C / delta**2 - rho**2 * mp.eye(n)
    return A.T, G, E * E.T


def _residual(a, G, q, X):
    return a.T * X + X * a - X * G * X + q


def _norm2(M):
    return mp.sqrt(max(mp.eigsy(M.T * M)[0]))


def _hamiltonian(a, G, q):
    """[[a, -G], [-q, -a']] as an mpmath matrix."""
    n = a.rows
    H = mp.matrix(2 * n, 2 * n)
    for i in range(n):
        for j in range(n):
            H[i, j], H[i, j + n] = a[i, j], -G[i, j]
            H[i + n, j], H[i + n, j + n] = -q[i, j], -a[j, i]
    return H


def _eig(H):
    """Eigenvalues and right eigenvectors of H at the working precision: python-flint's
    acb_mat.eig (in C; the midpoints of its enclosures), mpmath's eig where flint cannot
    isolate them (clustered eigenvalues). Newton steps follow, so only the subspace matters."""
    from flint import acb_mat, ctx

    k = H.rows
    bits = int(mp.mp.prec) + 16
    old = ctx.prec
    try:
        ctx.prec = bits
        M = acb_mat([[mp.nstr(H[i, j], mp.mp.dps + 5, strip_zeros=False) for j in range(k)]
                     for i in range(k)])
        ev, V = M.eig(right=True)
        out_V = mp.matrix(k, k)
        for i in range(k):
            for j in range(k):
                out_V[i, j] = _mp_midpoint(V[i, j])
        return [_mp_midpoint(e) for e in ev], out_V
    except (ValueError, ZeroDivisionError):
        return mp.eig(H)
    finally:
        ctx.prec = old


def _mp_midpoint(z):
    """The midpoint of a complex ball as an mpmath number at the working precision."""
    digits = mp.mp.dps + 5
    return mp.mpc(mp.mpf(z.real.mid().str(digits, radius=False)),
                  mp.mpf(z.imag.mid().str(digits, radius=False)))


def _stable_subspace(a, G, q):
    n = a.rows
    H = _hamiltonian(a, G, q)
    ev, V = _eig(H)
    tiny = mp.mpf(10) ** (-(mp.mp.dps // 2)) * mp.mnorm(H, 1)
    if any(abs(mp.re(e)) <= tiny for e in ev):
        raise NotApplicableError("the Hamiltonian has eigenvalues on the imaginary axis "
                                 f"(at {mp.mp.dps} digits): no stabilizing solution")
    stable = [k for k in range(2 * n) if mp.re(ev[k]) < 0]
    if len(stable) != n:
        raise NotApplicableError(f"the Hamiltonian has {len(stable)} stable eigenvalues, not {n}")
    U1 = mp.matrix([[V[i, k] for k in stable] for i in range(n)])
    U2 = mp.matrix([[V[i + n, k] for k in stable] for i in range(n)])
    X = U2 * mp.inverse(U1)
    return mp.matrix([[mp.re((X[i, j] + X[j, i]) / 2) for j in range(n)] for i in range(n)])


def _solve_lyapunov(Ac, S):
    """D with Ac' D + D Ac = S, as a Kronecker linear system (n^2 unknowns)."""
    n = Ac.rows
    K = mp.matrix(n * n, n * n)
    for i in range(n):
        for j in range(n):
            for k in range(n):
                # vec index (i, j) -> i * n + j;  (Ac' D + D Ac)_ij
                K[i * n + j, k * n + j] += Ac[k, i]
                K[i * n + j, i * n + k] += Ac[k, j]
    d = mp.lu_solve(K, mp.matrix([S[i, j] for i in range(n) for j in range(n)]))
    D = mp.matrix([[d[i * n + j] for j in range(n)] for i in range(n)])
    return (D + D.T) / 2


def _newton(a, G, q, X, steps):
    """Newton steps: (a - G X)' D + D (a - G X) = -F(X)."""
    for _ in range(steps):
        X = X + _solve_lyapunov(a - G * X, -_residual(a, G, q, X))
    return X


def _forward_error(a, G, X, res):
    """First-order forward error ||Res|| ||Z||, Acl' Z + Z Acl = -I, Acl = a - G X: the
    linearization of the equation at X is D -> Acl' D + D Acl."""
    Z = _solve_lyapunov(a - G * X, -mp.eye(a.rows))
    return res * _norm2(Z)


def working_dps(delta, dps=DEFAULT_DPS):
    """The precision used at this delta: ``dps`` plus DPS_PER_DECADE per decade below 1e-6."""
    return dps + max(0, int(np.ceil(DPS_PER_DECADE * np.log10(1e-6 / delta))))


def _solve(model, rho, delta, dps, forward_error=True):
    """(X, lambda_min, lambda_max, relative residual, decay bound, forward error or None);
    ``forward_error`` False skips the error's Lyapunov solve (admissibility needs none)."""
    dps = working_dps(delta, dps)
    with mp.workdps(dps):
        a, G, q = _data(model, rho, delta)
        X = _newton(a, G, q, _stable_subspace(a, G, q), NEWTON_STEPS)
        eig = mp.eigsy(X)[0]
        F = _residual(a, G, q, X)
        scale = 2 * _norm2(a.T * X) + _norm2(X * G * X) + _norm2(q)
        res = _norm2(F)
        lam_min, lam_max = min(eig), max(eig)
        if lam_min <= 0:
            raise NotApplicableError(f"arespecial3 (mpmath, {dps} digits): the stabilizing "
                                     f"solution is not positive definite (smallest eigenvalue "
                                     f"{mp.nstr(lam_min, 5)})")
        rho2 = mp.mpf(rho) ** 2
        margin = rho2 * lam_min**2 - res
        if margin <= 0:
            raise SolverError(f"arespecial3 (mpmath, {dps} digits): residual too large to "
                              "certify A - delta^-2 Q C'C Hurwitz")
        error = _forward_error(a, G, X, res) if forward_error else None
        return X, lam_min, lam_max, res / scale, margin / (2 * lam_max), error


def solve_Q_mp(model, rho, delta, dps=DEFAULT_DPS):
    """Q_rho of (arespecial3) at ``dps`` digits, confirmed at ``dps + CHECK_DPS_EXTRA``.

    Returns
    -------
    MPSolution

    Raises
    ------
    NotApplicableError
        No positive definite stabilizing solution at this delta.
    SolverError
        The two precisions disagree, or the residual is too large.
    """
    X1, lmin, lmax, rel, decay, error = _solve(model, rho, delta, dps)
    X2 = _solve(model, rho, delta, dps + CHECK_DPS_EXTRA, forward_error=False)[0]
    dps = working_dps(delta, dps)
    with mp.workdps(dps + CHECK_DPS_EXTRA):
        diff = mp.mnorm(X1 - X2, 1) / mp.mnorm(X2, 1)
        digits = float(-mp.log10(diff)) if diff > 0 else float(dps)
    if digits < AGREEMENT_DIGITS:
        raise SolverError(f"arespecial3 (mpmath): {dps} and {dps + CHECK_DPS_EXTRA} digits "
                          f"agree to only {digits:.1f} digits")
    X = np.array([[float(X1[i, j]) for j in range(X1.cols)] for i in range(X1.rows)])
    return MPSolution(X, dps, float(lmin), float(lmax), float(rel), float(decay), digits,
                      float(error))


def admissibility_mp(model, rho, delta, dps=DEFAULT_DPS):
    """"yes", "no" or "unknown" for Q_rho > 0 at ``dps`` digits."""
    try:
        _solve(model, rho, delta, dps, forward_error=False)
    except NotApplicableError:
        return "no"
    except SolverError:
        return "unknown"
    return "yes"


def delta_max_mp(model, rho, dps=DEFAULT_DPS, rel_precision=1e-6, search=(1e-20, 1e6)):
    """delta_max(rho) by bisection on log(delta) with the admissibility decided at ``dps``.

    Raises
    ------
    NotApplicableError
        No delta down to ``search[0]`` is admissible.
    """
    from verify.numerics.riccati import largest_admissible

    return largest_admissible(lambda d: admissibility_mp(model, rho, d, dps),
                              f"rho = {rho:g} ({dps} digits)", rel_precision, search)


MAX_ORDER = 8  # beyond this the mpmath eigenproblem is no longer affordable in a run


def as_riccati_solution(model, rho, delta, sol):
    """An MPSolution as a ``riccati.RiccatiSolution`` (method "mpmath-<dps>") so that the
    rest of the toolkit uses it like any other; its Hurwitz certificate is the mpmath
    argument of the module docstring, not a float64 Lyapunov solve."""
    from verify.numerics.lyapunov import HurwitzCertificate
    from verify.numerics.riccati import RiccatiSolution

    closed = model.A - sol.X @ model.C.T @ model.C / delta**2
    cert = HurwitzCertificate(
        "hurwitz", 0, sol.decay_bound, 0.0, None,
        f"Q > 0 at {sol.dps} digits with rho^2 lambda_min(Q)^2 > ||residual||: every "
        f"eigenvalue of A - delta^-2 Q C'C has Re <= {-sol.decay_bound:.4g}")
    return RiccatiSolution(
        X=sol.X, equation="arespecial3", method=f"mpmath-{sol.dps}", residual=float("nan"),
        relative_residual=sol.relative_residual, min_eigenvalue=sol.min_eigenvalue,
        max_eigenvalue=sol.max_eigenvalue, closed_loop=closed, certificate=cert,
        params={"rho": float(rho), "delta": float(delta),
                "forward_error": sol.forward_error},
        agreement=10.0 ** (-sol.agreement_digits))


def all_symmetric_solutions_mp(model, rho, delta, dps=DEFAULT_DPS):
    """Every real symmetric solution of (arespecial3) at ``dps`` digits (as float64 arrays),
    by the eigenvector subsets of ``riccati.all_symmetric_solutions``, for where float64
    cannot separate the Hamiltonian's eigenvalues.

    Returns
    -------
    solutions : list of ndarray
    complete : bool
        False when two eigenvalues agree to half the working precision.
    """
    from itertools import combinations

    with mp.workdps(dps):
        a, G, q = _data(model, rho, delta)
        n = a.rows
        H = _hamiltonian(a, G, q)
        ev, V = mp.eig(H)
        half = mp.mpf(10) ** (-(dps // 2))
        tiny = half * mp.mnorm(H, 1)
        complete = all(abs(ev[i] - ev[j]) > tiny for i in range(2 * n) for j in range(i))
        out = []
        for subset in combinations(range(2 * n), n):
            # A conjugation-closed subset has imaginary parts summing to zero; any other
            # subset that slips through gives a complex X, refused below.
            if abs(sum(mp.im(ev[k]) for k in subset)) > tiny:
                continue
            U1 = mp.matrix([[V[i, k] for k in subset] for i in range(n)])
            U2 = mp.matrix([[V[i + n, k] for k in subset] for i in range(n)])
            try:
                U1inv = mp.inverse(U1)
            except ZeroDivisionError:
                continue
            if mp.mnorm(U1, 1) * mp.mnorm(U1inv, 1) > 1 / half:
                continue
            X = U2 * U1inv
            size = mp.mnorm(X, 1)
            if max(abs(mp.im(X[i, j])) + abs(X[i, j] - X[j, i]) for i in range(n)
                   for j in range(n)) > half * size:
                continue
            Xr = mp.matrix([[mp.re(X[i, j]) for j in range(n)] for i in range(n)])
            terms = 2 * mp.mnorm(a.T * Xr, 1) + mp.mnorm(Xr * G * Xr, 1) + mp.mnorm(q, 1)
            if mp.mnorm(_residual(a, G, q, Xr), 1) > half * terms:
                continue
            out.append(np.array([[float(Xr[i, j]) for j in range(n)] for i in range(n)]))
    return out, complete
