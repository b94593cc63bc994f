"""Trajectories and Monte Carlo of linear SDEs by exact discretization.

The closed loops are linear SDEs dx = A x dt + B dW with E[dW dW'] = q I dt (``intensity``
q; q = 1 is the paper's "white noise with unit power spectral density"). Over a step h the
solution is exactly

    x_{k+1} = Phi x_k + xi_k,   Phi = e^{A h},   xi_k ~ N(0, Q_h),
    Q_h = q int_0^h e^{A s} B B' e^{A' s} ds,

whatever h: there is no discretization error, which matters here because the high-gain
observer of Protocol 2 at delta = 4e-4 makes the loops stiff (||A|| ~ 1e5 beside decay
rates ~ 0.5), where Euler-Maruyama would need h ~ 1e-5.

Phi and Q_h come from Van Loan's block exponential [1]: with M = [[-A, BB'], [0, A']] s,
e^M = [[*, F12], [0, F22]], Phi_s = F22' and Q_s = F22' F12. The -A block grows like
e^{||A|| s}; on a stiff A at a long step that growth and the cancellation in F22' F12 would
lose every digit, so Van Loan is applied on a sub-step s = h / 2^k with ||A||_1 s <=
``VAN_LOAN_NORM`` and the step is doubled k times exactly,

    Phi_{2s} = Phi_s^2,   Q_{2s} = Q_s + Phi_s Q_s Phi_s',

a sum of positive semidefinite terms (no cancellation).

For a Hurwitz A the stationary covariance is the controllability Gramian X (A X + X A' +
BB' = 0, times q), and it is also the stationary covariance of the exact discretization:
X = Phi X Phi' + Q_h. :func:`stationarity_residual` checks this identity, an independent
consistency check of the Gramian against Van Loan's integral. The Monte Carlo estimator
(:func:`monte_carlo_second_moment`) starts its replicas from N(0, X), so that E[z' z] =
tr(C X C') = ||G||_H2^2 at every sample time: no transient bias, and the replicas are
independent, so the standard error across replicas is honest.

References
----------
.. [1] C. F. Van Loan, "Computing integrals involving the matrix exponential", IEEE Trans.
   Automatic Control 23 (1978) 395-404.
.. [2] K. J. Astrom, "Introduction to Stochastic Control Theory", Academic Press 1970,
   ch. 3 (sampling of continuous-time stochastic systems).
"""

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from verify.core.errors import InputError, UntrustworthyError
from verify.core.tolerances import EPS

__all__ = ["Discretization", "MonteCarloResult", "discretize", "psd_factor",
           "stationarity_residual", "deterministic_trajectory", "noisy_trajectory",
           "monte_carlo_second_moment", "slowest_decay_rate", "shared_noise_trajectory",
           "VAN_LOAN_NORM",
           "ROUNDING_FACTOR", "STATIONARITY_FACTOR"]

#: Van Loan's block exponential is evaluated on a sub-step s with ||A||_1 s <= VAN_LOAN_NORM:
#: then ||e^{-A s}|| <= e^{VAN_LOAN_NORM}, so F22' F12 loses at most a factor e^{2 * 0.5} ~ 3
#: to cancellation.
VAN_LOAN_NORM = 0.5
#: Rounding band of the doubling recursion: each doubling is two products of inner dimension
#: n, accurate to n eps ||Phi||^2 ||Q||; ROUNDING_FACTOR covers the constants of those
#: bounds. Symmetry and positive semidefiniteness of Q_h are judged against this band.
ROUNDING_FACTOR = 100.0
#: The stationary identity X = Phi X Phi' + Q_h is judged against STATIONARITY_FACTOR times
#: the rounding band of its evaluation, plus the propagated error of the Gramian itself.
STATIONARITY_FACTOR = 100.0
#: A factor of a covariance is refused when it reproduces the covariance worse than this
#: multiple of the clipping band (a failed eigen-decomposition).
FACTOR_CHECK = 10.0


@dataclass(frozen=True)
class Discretization:
    """The exact discretization of dx = A x dt + B dW over one step.

    Attributes
    ----------
    h : float
        The step.
    intensity : float
        q in E[dW dW'] = q I dt.
    Phi : ndarray, shape (n, n)
        e^{A h}.
    Q : ndarray, shape (n, n)
        q int_0^h e^{A s} B B' e^{A' s} ds, symmetric positive semidefinite.
    factor : ndarray, shape (n, r)
        F with F F' = Q (to the clipping band), r the numerical rank.
    doublings : int
        k: Van Loan on h / 2^k, then k exact doublings.
    checks : dict
        Symmetry defect, smallest eigenvalue, clipping band, factor residual (relative).
    """

    h: float
    intensity: float
    Phi: np.ndarray
    Q: np.ndarray
    factor: np.ndarray
    doublings: int
    checks: dict = field(default_factory=dict)

    @property
    def order(self):
        return self.Phi.shape[0]


@dataclass(frozen=True)
class MonteCarloResult:
    """Monte Carlo estimates of E[z' z] for several outputs z = C x.

    Attributes
    ----------
    estimates : ndarray, shape (k,)
        Mean over replicas of each replica's time average of z' z.
    standard_errors : ndarray, shape (k,)
        Sample standard deviation of the replica averages / sqrt(replicas).
    replica_means : ndarray, shape (k, replicas)
        The per-replica time averages (for diagnostics and tests).
    replicas, steps : int
        Independent replicas; steps per replica (steps + 1 samples, t = 0..steps h).
    h, horizon : float
        Step and horizon steps * h.
    seed : int
    intensity : float
    stationarity : dict
        :func:`stationarity_residual` of the start covariance.
    discretization_checks : dict
    """

    estimates: np.ndarray
    standard_errors: np.ndarray
    replica_means: np.ndarray
    replicas: int
    steps: int
    h: float
    horizon: float
    seed: int
    intensity: float
    stationarity: dict
    discretization_checks: dict

    def summary(self):
        return {"estimates": self.estimates.tolist(),
                "standard_errors": self.standard_errors.tolist(),
                "replicas": self.replicas, "steps": self.steps, "h": self.h,
                "horizon": self.horizon, "seed": self.seed, "intensity": self.intensity,
                "stationarity": self.stationarity}


# ---------------------------------------------------------------------------------------------
# input checks


def _matrix(name, M, rows=None, cols=None):
    M = np.asarray(M, dtype=float)
    if M.ndim != 2 or (rows is not None and M.shape[0] != rows) or (
            cols is not None and M.shape[1] != cols):
        raise InputError(name, f"expected a matrix of shape ({rows}, {cols}), got shape "
                               f"{M.shape}")
    if not np.isfinite(M).all():
        raise InputError(name, "expected finite entries")
    return M


def _positive(name, value):
    if not (isinstance(value, (int, float, np.floating, np.integer)) and np.isfinite(value)
            and value > 0):
        raise InputError(name, f"expected a finite number > 0, got {value!r}")
    return float(value)


def _count(name, value):
    if not (isinstance(value, (int, np.integer)) and value >= 1):
        raise InputError(name, f"expected an integer >= 1, got {value!r}")
    return int(value)


# ---------------------------------------------------------------------------------------------
# factors of covariances


def psd_factor(S, name="covariance", band=None):
    """F (n, r) with F F' = S for a symmetric positive semidefinite S, robust to rank loss.

    S is symmetrized; its eigenvalues below ``band`` in magnitude are set to zero (they are
    rounding: S is semidefinite in exact arithmetic, often singular, where Cholesky fails);
    an eigenvalue below -band means S is not semidefinite, and is refused.

    Parameters
    ----------
    S : ndarray, shape (n, n)
    name : str
        Named in the error message.
    band : float, optional
        Absolute clipping band; default ``ROUNDING_FACTOR * n * eps * ||S||_2``.

    Returns
    -------
    F : ndarray, shape (n, n)
        The symmetric square root (of rank r = the number of eigenvalues above the band).
    info : dict
        ``min_eigenvalue``, ``band``, ``rank``, ``factor_residual`` (||F F' - S|| / ||S||).

    Raises
    ------
    UntrustworthyError
        S is not finite, clearly indefinite, or the factor does not reproduce it.
    """
    S = np.asarray(S, dtype=float)
    if not np.isfinite(S).all():
        raise UntrustworthyError(f"{name}: not finite")
    S = (S + S.T) / 2
    n = S.shape[0]
    w, V = np.linalg.eigh(S)
    scale = max(float(np.max(np.abs(w))), 0.0) if n else 0.0
    if band is None:
        band = ROUNDING_FACTOR * n * EPS * scale
    if scale == 0.0:
        return np.zeros((n, 0)), {"min_eigenvalue": 0.0, "band": 0.0, "rank": 0,
                                  "factor_residual": 0.0}
    if w[0] < -band:
        raise UntrustworthyError(
            f"{name} is not positive semidefinite: eigenvalue {w[0]:.3e} below the rounding "
            f"band -{band:.1e} (||S|| = {scale:.3e})")
    keep = w > band
    # The symmetric square root V sqrt(w) V', not V sqrt(w): it is unique, so the same seed
    # draws the same noise on every machine (eigenvector signs and the basis of a repeated
    # eigenvalue depend on the BLAS kernel; the product V sqrt(w) V' does not).
    Vk = V[:, keep]
    F = (Vk * np.sqrt(w[keep])[None, :]) @ Vk.T
    residual = float(np.linalg.norm(F @ F.T - S, 2)) / scale
    if residual > FACTOR_CHECK * max(band / scale, n * EPS):
        raise UntrustworthyError(f"{name}: its factor reproduces it only to {residual:.1e} "
                                 "(relative)")
    return F, {"min_eigenvalue": float(w[0]), "band": float(band), "rank": int(keep.sum()),
               "factor_residual": residual}


# ---------------------------------------------------------------------------------------------
# exact discretization


def _van_loan(A, BBt, s):
    """(Phi_s, Q_s) by Van Loan's block exponential on a short step (||A||_1 s small)."""
    n = A.shape[0]
    M = np.block([[-A, BBt], [np.zeros((n, n)), A.T]]) * s
    E = sla.expm(M)
    F12, F22 = E[:n, n:], E[n:, n:]
    Phi = F22.T
    return Phi, Phi @ F12


def discretize(A, B, h, intensity=1.0):
    """The exact discretization of dx = A x dt + B dW, E[dW dW'] = intensity I dt.

    Parameters
    ----------
    A : ndarray, shape (n, n)
        Any square matrix (Hurwitz or not: the step is exact either way).
    B : ndarray, shape (n, m)
    h : float
        Step > 0.
    intensity : float
        q > 0.

    Returns
    -------
    Discretization

    Raises
    ------
    InputError
        Bad shapes, non-finite entries, h or intensity not > 0.
    UntrustworthyError
        Phi or Q_h not finite, Q_h not symmetric or not positive semidefinite within the
        rounding band of the doubling recursion.
    """
    A = _matrix("A", A)
    n = A.shape[0]
    if A.shape != (n, n):
        raise InputError("A", f"expected a square matrix, got shape {A.shape}")
    B = _matrix("B", B, rows=n)
    h, q = _positive("h", h), _positive("intensity", intensity)
    normA = float(np.linalg.norm(A, 1))
    k = max(0, int(np.ceil(np.log2(normA * h / VAN_LOAN_NORM)))) if normA > 0 else 0
    # Q_h is linear in q BB': a huge one (E of 4.5e15, BB' of 2e31) is scaled to norm <= 1 by
    # a power of two (exact) and the scale put back at the end, so that the block exponential
    # does not overflow on the way; below 2^52 nothing changes (the same rounding as always)
    BBt = q * (B @ B.T)
    normS = float(np.linalg.norm(BBt, 1))
    scale = 2.0 ** int(np.ceil(np.log2(normS))) if normS > 2.0**52 else 1.0
    Phi, Q = _van_loan(A, BBt / scale, h / 2.0**k)
    for _ in range(k):
        # exact: x over 2s is Phi_s (Phi_s x + xi_1) + xi_2, xi_1, xi_2 independent
        Q = Q + Phi @ Q @ Phi.T
        Phi = Phi @ Phi
    Q = Q * scale
    if not (np.isfinite(Phi).all() and np.isfinite(Q).all()):
        raise UntrustworthyError(f"exact discretization at h = {h:g}: Phi or Q_h not finite")
    checks = _covariance_checks(Phi, Q, k)
    Qs = (Q + Q.T) / 2
    F, info = psd_factor(Qs, "the step covariance Q_h", band=checks["band"])
    checks.update({"rank": info["rank"], "factor_residual": info["factor_residual"],
                   "min_eigenvalue": info["min_eigenvalue"]})
    return Discretization(h, q, Phi, Qs, F, k, checks)


def _covariance_checks(Phi, Q, k):
    """Symmetry of Q_h within the rounding band of the doubling recursion (refused beyond)."""
    n = Q.shape[0]
    normQ = float(np.linalg.norm(Q, 2))
    growth = max(1.0, float(np.linalg.norm(Phi, 2)) ** 2)
    band = ROUNDING_FACTOR * n * EPS * (k + 1) * growth * normQ
    asym = float(np.linalg.norm(Q - Q.T, 2))
    if asym > band:
        raise UntrustworthyError(f"Q_h is not symmetric: ||Q - Q'|| = {asym:.1e} exceeds the "
                                 f"rounding band {band:.1e}")
    return {"norm_Q": normQ, "asymmetry": asym, "band": band, "doublings": k}


def stationarity_residual(disc, X, gramian_error=0.0):
    """The identity X = Phi X Phi' + Q_h for a stationary covariance X of the continuous SDE.

    Parameters
    ----------
    disc : Discretization
        Its intensity must be the one X is the stationary covariance for.
    X : ndarray, shape (n, n)
        The candidate (the controllability Gramian times the intensity).
    gramian_error : float
        A bound on ||X - X_true||_2 (the Gramian's own error): it propagates to the
        residual as (1 + ||Phi||^2) gramian_error.

    Returns
    -------
    dict
        ``residual`` ||X - Phi X Phi' - Q_h||_2, ``relative`` (over ||X||), ``band`` the
        tolerance, ``holds``.
    """
    X = np.asarray(X, dtype=float)
    n = X.shape[0]
    Phi = disc.Phi
    normX = float(np.linalg.norm(X, 2))
    growth = max(1.0, float(np.linalg.norm(Phi, 2)) ** 2)
    R = X - Phi @ X @ Phi.T - disc.Q
    res = float(np.linalg.norm(R, 2))
    band = (STATIONARITY_FACTOR * n * EPS * (disc.doublings + 1) * growth
            * (normX + disc.checks["norm_Q"]) + (1 + growth) * gramian_error)
    return {"residual": res, "relative": res / normX if normX > 0 else np.inf,
            "band": band, "holds": bool(res <= band)}


# ---------------------------------------------------------------------------------------------
# trajectories


def slowest_decay_rate(A):
    """-max Re eig(A): chooses horizons and steps (a design choice, never evidence).

    Raises
    ------
    UntrustworthyError
        A is not (numerically) Hurwitz: no decay rate to choose a horizon from.
    """
    a = float(np.max(np.linalg.eigvals(np.asarray(A, float)).real))
    if not a < 0:
        raise UntrustworthyError(f"the spectral abscissa {a:.3g} is not negative: no decay "
                                 "rate to size the horizon")
    return -a


def _propagator(A, h):
    Phi = sla.expm(_matrix("A", A) * _positive("h", h))
    if not np.isfinite(Phi).all():
        raise UntrustworthyError(f"e^(A h) at h = {h:g} is not finite")
    return Phi


def deterministic_trajectory(A, x0, h, steps):
    """x(t_k) = e^{A t_k} x0, t_k = k h, k = 0..steps (no noise), by powers of e^{A h}.

    Exact up to rounding for any A, including the marginally stable N-agent loop over a
    finite horizon (e^{A h} is bounded on the sync subspace).

    Parameters
    ----------
    A : ndarray, shape (n, n)
    x0 : ndarray, shape (n,) or (n, r)
        One initial state, or r of them as columns.
    h : float
    steps : int

    Returns
    -------
    t : ndarray, shape (steps + 1,)
    x : ndarray, shape (steps + 1, n) or (steps + 1, n, r)
    """
    steps = _count("steps", steps)
    Phi = _propagator(A, h)
    x = np.asarray(x0, float)
    if x.shape[0] != Phi.shape[0] or not np.isfinite(x).all():
        raise InputError("x0", f"expected {Phi.shape[0]} finite entries per initial state")
    out = np.empty((steps + 1,) + x.shape)
    out[0] = x
    for k in range(steps):
        out[k + 1] = Phi @ out[k]
    if not np.isfinite(out).all():
        raise UntrustworthyError("the trajectory left float64 (not finite)")
    return h * np.arange(steps + 1), out


def noisy_trajectory(A, B, x0, h, steps, seed, intensity=1.0, disc=None):
    """One or several sample paths of dx = A x dt + B dW from x0, exactly at t_k = k h.

    The draws are ``numpy.random.default_rng(seed).standard_normal`` in step order, so the
    same seed gives the same standard normals at every step whatever A is (the figures use
    this to run one noise realization at several rho).

    Parameters
    ----------
    A, B : ndarray
    x0 : ndarray, shape (n,) or (n, r)
    h : float
    steps : int
    seed : int
    intensity : float
    disc : Discretization, optional
        Reused when given (must match A, B, h, intensity).

    Returns
    -------
    t : ndarray, shape (steps + 1,)
    x : ndarray, shape (steps + 1, n) or (steps + 1, n, r)
    """
    steps = _count("steps", steps)
    disc = disc if disc is not None else discretize(A, B, h, intensity)
    rng = np.random.default_rng(seed)
    x = np.asarray(x0, float)
    if x.shape[0] != disc.order or not np.isfinite(x).all():
        raise InputError("x0", f"expected {disc.order} finite entries per initial state")
    cols = x.reshape(disc.order, -1)
    out = np.empty((steps + 1,) + cols.shape)
    out[0] = cols
    F, r = disc.factor, disc.factor.shape[1]
    for k in range(steps):
        out[k + 1] = disc.Phi @ out[k] + F @ rng.standard_normal((r, cols.shape[1]))
    if not np.isfinite(out).all():
        raise UntrustworthyError("the sample path left float64 (not finite)")
    return h * np.arange(steps + 1), out.reshape((steps + 1,) + x.shape)


def shared_noise_trajectory(A, B, x0, h, steps, seed, intensity=1.0):
    """A sample path of dx = A x dt + B dW driven by one Brownian path W, fixed by ``seed``
    whatever A is: runs at several rho then see the same disturbance.

    The pair (x, W) is itself a linear SDE, d[x; W] = [[A, 0], [0, 0]] [x; W] dt + [B; I] dW;
    its exact discretization gives the joint law of the step's state noise xi_k and the
    Brownian increment dW_k = W(t_{k+1}) - W(t_k): cov = [[Q_h, G], [G', q h I]],
    G = q int_0^h e^{A s} B ds. The increments are drawn first (stream 0 of ``seed``, the same
    for every A with m noise inputs), then xi_k = G dW_k / (q h) + eta_k, eta_k ~ N(0, Q_h -
    G G' / (q h)) (stream 1): exact in law, and W is the same path on the grid t_k.

    Parameters
    ----------
    A : ndarray, shape (n, n)
    B : ndarray, shape (n, m)
    x0 : ndarray, shape (n,)
    h : float
    steps : int
    seed : int
    intensity : float

    Returns
    -------
    t : ndarray, shape (steps + 1,)
    x : ndarray, shape (steps + 1, n)
    dW : ndarray, shape (steps, m)
        The Brownian increments (the same for every A at this seed, m and h).
    """
    steps = _count("steps", steps)
    A = _matrix("A", A)
    n = A.shape[0]
    B = _matrix("B", B, rows=n)
    m = B.shape[1]
    A_aug = np.block([[A, np.zeros((n, m))], [np.zeros((m, n + m))]])
    B_aug = np.vstack([B, np.eye(m)])
    aug = discretize(A_aug, B_aug, h, intensity)
    Phi, G = aug.Phi[:n, :n], aug.Q[:n, n:]
    var_w = aug.intensity * aug.h
    cond = aug.Q[:n, :n] - G @ G.T / var_w
    F, _ = psd_factor(cond, "the conditional step covariance", band=aug.checks["band"])
    x = np.asarray(x0, float)
    if x.shape != (n,) or not np.isfinite(x).all():
        raise InputError("x0", f"expected {n} finite entries")
    w_stream, eta_stream = (np.random.default_rng(s)
                            for s in np.random.SeedSequence(int(seed)).spawn(2))
    dW = np.sqrt(var_w) * w_stream.standard_normal((steps, m))
    eta = eta_stream.standard_normal((steps, F.shape[1]))
    out = np.empty((steps + 1, n))
    out[0] = x
    gain = G / var_w
    for k in range(steps):
        out[k + 1] = Phi @ out[k] + gain @ dW[k] + F @ eta[k]
    if not np.isfinite(out).all():
        raise UntrustworthyError("the sample path left float64 (not finite)")
    return h * np.arange(steps + 1), out, dW


# ---------------------------------------------------------------------------------------------
# Monte Carlo


def monte_carlo_second_moment(A, B, outputs, X, h, steps, replicas, seed, intensity=1.0,
                              gramian_error=0.0):
    """Estimate E[z' z] for z = C_j x, j = 1..k, from replicas started at N(0, q X).

    Each replica starts from x_0 ~ N(0, q X) (X the Gramian of (A, B); q the intensity) and
    runs ``steps`` exact steps; its estimate is the time average of z' z over the steps + 1
    samples. The estimate is the mean over replicas, its standard error the sample standard
    deviation of the replica averages over sqrt(replicas) (the replicas are independent; the
    samples within one are not, which the time average absorbs). Replicas are columns,
    propagated together.

    When X is the stationary covariance of the simulated SDE, E[z' z] = tr(C X C') q at every
    sample; a wrong X (or a simulation at another intensity) relaxes towards the true
    stationary covariance within a few decay times and biases the estimate.

    Parameters
    ----------
    A : ndarray, shape (n, n)
        Hurwitz.
    B : ndarray, shape (n, m)
    outputs : sequence of ndarray, each shape (p_j, n)
    X : ndarray, shape (n, n)
        The start covariance (the controllability Gramian for intensity 1).
    h : float
    steps, replicas : int
        replicas >= 2.
    seed : int
    intensity : float
        q, the intensity of the simulated noise; the replicas start from N(0, q X), the
        stationary law at that intensity when X is the Gramian of (A, B).
    gramian_error : float
        Bound on ||X - X_true||_2, for the stationarity check.

    Returns
    -------
    MonteCarloResult

    Raises
    ------
    InputError
        Bad shapes or counts.
    UntrustworthyError
        The discretization or the factor of X fails its checks, or a path leaves float64.
    """
    steps, replicas = _count("steps", steps), _count("replicas", replicas)
    if replicas < 2:
        raise InputError("replicas", "expected at least 2 (the standard error needs them)")
    disc = discretize(A, B, h, intensity)
    n = disc.order
    Cs = [_matrix(f"outputs[{j}]", C, cols=n) for j, C in enumerate(outputs)]
    X = _matrix("X", np.asarray(X, float), rows=n, cols=n)
    stationarity = stationarity_residual(disc, X * disc.intensity,
                                         gramian_error * disc.intensity)
    FX, _ = psd_factor(X, "the stationary covariance X")
    rng = np.random.default_rng(seed)
    x = FX @ rng.standard_normal((FX.shape[1], replicas))
    return _run_replicas(disc, Cs, x, steps, rng, seed, stationarity)


def _run_replicas(disc, Cs, x, steps, rng, seed, stationarity):
    """Propagate the replica columns x and accumulate z' z per output and replica."""
    replicas = x.shape[1]
    sums = np.zeros((len(Cs), replicas))
    C_all = np.vstack(Cs)
    cuts = np.cumsum([0] + [C.shape[0] for C in Cs])
    F, r = disc.factor, disc.factor.shape[1]

    def accumulate(x):
        z2 = (C_all @ x) ** 2
        for j in range(len(Cs)):
            sums[j] += z2[cuts[j]:cuts[j + 1]].sum(axis=0)

    accumulate(x)
    for _ in range(steps):
        x = disc.Phi @ x + F @ rng.standard_normal((r, replicas))
        accumulate(x)
    if not np.isfinite(sums).all():
        raise UntrustworthyError("a Monte Carlo path left float64 (not finite)")
    means = sums / (steps + 1)
    est = means.mean(axis=1)
    se = means.std(axis=1, ddof=1) / np.sqrt(replicas)
    return MonteCarloResult(est, se, means, replicas, steps, disc.h, steps * disc.h, int(seed),
                            disc.intensity, stationarity, dict(disc.checks))
