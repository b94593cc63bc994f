"""The invariant zeros and left invertibility of (A, E, C, 0), from the system pencil.

:func:`invariant_zeros` reduces the Rosenbrock system matrix R(s) = [[A - sI, E], [C, 0]]
by orthogonal transformations (the left-invertible half of Emami-Naeini and Van Dooren's
algorithm) to a pencil without finite zeros, a pencil of deficient column rank, or a square
pencil whose generalized eigenvalues are the zeros, and samples the normal rank at random
complex points as a cross-check (``INFINITE_EIG_FACTOR``, ``NORMAL_RANK_SAMPLES`` and
``NORMAL_RANK_SEED`` are its constants). The float64 decision built on it,
:func:`min_phase_left_invertible_float`, settles a zero inside its band on the exact zero
polynomial; :mod:`verify.numerics.conditions` lets the exact test decide over it.

References
----------
.. [1] H. H. Rosenbrock, "State-space and Multivariable Theory", Nelson, 1970 (the system
   matrix and its invariant zeros).
.. [2] A. Emami-Naeini, P. Van Dooren, "Computation of zeros of linear multivariable
   systems", Automatica 18 (1982) 415-430 (the orthogonal reduction of the system pencil).
"""

import numpy as np
import scipy.linalg as sla

from verify.core.tolerances import DEFAULT, EPS
from verify.numerics import exact_spectrum
from verify.numerics.conditions_common import (RANK_FACTOR, Condition, _c, _fmt, _rank_tol,
                                               _roots_text, _unit_columns)
from verify.numerics.conditions_exact import _exact_zero_poly, hurwitz_exact

__all__ = ["INFINITE_EIG_FACTOR", "NORMAL_RANK_SAMPLES", "NORMAL_RANK_SEED", "invariant_zeros",
           "min_phase_left_invertible_float"]

#: A generalized eigenvalue alpha / beta counts as infinite when
#: |beta| <= INFINITE_EIG_FACTOR * size * eps * hypot(|alpha|, |beta|).
INFINITE_EIG_FACTOR = 100.0
#: Number of random complex points at which the normal rank of the system matrix is sampled.
NORMAL_RANK_SAMPLES = 3
#: Seed of those points (fixed: a run is reproducible).
NORMAL_RANK_SEED = 20261215


def _system_pencil(A, E, C):
    """M - s N = [[A - sI, E], [C, 0]] as the pair (M, N)."""
    n, w, p = A.shape[0], E.shape[1], C.shape[0]
    M = np.block([[A, E], [C, np.zeros((p, w))]])
    N = np.block([[np.eye(n), np.zeros((n, w))], [np.zeros((p, n + w))]])
    return M, N


def _reduce_pencil(M, N, rtol):
    """Orthogonal reduction of a pencil M - sN keeping its nullity at every s.

    Repeat: compress the rows of N (Q'N = [N1; 0]); the rows of Q'M below are a constant
    block M2; compress its columns (M2 V = [0, M2'], M2' of full column rank); since M2'
    has full column rank, a null vector of the pencil has no component along those columns,
    so the nullity of M - sN equals that of (Q'M)[top] V1 - s (Q'N)[top] V1 with V1 the null
    space of M2. Each step removes rows, until N has full row rank.

    Returns
    -------
    kind : {"full", "deficient", "square"}
        "full": full column rank at every s, no finite zeros; "deficient": column rank
        deficient at every s (not left invertible); "square": a square pencil with N
        nonsingular whose eigenvalues are the points of lost rank.
    pencil : (M, N) or None
    steps : list of (rows, cols, rank N, rank M2)
    """
    steps = []
    while True:
        r, c = M.shape
        if c == 0:
            return "full", None, steps
        if r == 0:
            return "deficient", None, steps
        U, sv, _ = np.linalg.svd(N)
        k = int(np.sum(sv > rtol))
        M, N = U.T @ M, U.T @ N
        if k == r:
            return ("square", (M, N), steps) if c == r else ("deficient", None, steps)
        _, svb, Vh = np.linalg.svd(M[k:])
        t = int(np.sum(svb > rtol))
        V1 = Vh[t:].conj().T
        steps.append((r, c, k, t))
        M, N = M[:k] @ V1, N[:k] @ V1


def _finite_eigenvalues(M, N):
    """Finite generalized eigenvalues of a square pencil, infinite ones filtered out."""
    if M.shape[0] == 0:
        return np.zeros(0, complex)
    ab = sla.eig(M, N, right=False, homogeneous_eigvals=True)
    alpha, beta = ab[0], ab[1]
    size = M.shape[0]
    finite = np.abs(beta) > INFINITE_EIG_FACTOR * size * EPS * np.hypot(np.abs(alpha),
                                                                        np.abs(beta))
    return alpha[finite] / beta[finite]


def _normal_rank(M, N):
    """The rank of M - sN at NORMAL_RANK_SAMPLES random complex s (its maximum)."""

    rng = np.random.default_rng(NORMAL_RANK_SEED)
    scale = max(np.linalg.norm(M, 2), 1.0)
    ranks, points = [], []
    for _ in range(NORMAL_RANK_SAMPLES):
        s = scale * complex(rng.uniform(-1, 1), rng.uniform(-1, 1))
        R = M - s * N
        sv = np.linalg.svd(R, compute_uv=False)
        ranks.append(int(np.sum(sv > _rank_tol(max(R.shape), np.linalg.norm(R, 2)))))
        points.append(_c(s))
    return max(ranks), ranks, points


def invariant_zeros(A, E, C):
    """Invariant zeros and left invertibility of (A, E, C, 0) from the system pencil.

    The Rosenbrock system matrix R(s) = [[A - sI, E], [C, 0]] ((n + p) x (n + w)). Method:
    the orthogonal reduction of :func:`_reduce_pencil` (the left-invertible half of
    Emami-Naeini and Van Dooren's algorithm) turns it, for any p and w, into either a
    pencil without finite zeros, a pencil of deficient column rank everywhere (not left
    invertible), or a square pencil with nonsingular N whose generalized eigenvalues are
    exactly the invariant zeros. This is an exact reduction (orthogonal transformations,
    rank decisions by singular values with tolerance ``RANK_FACTOR * size * eps * scale``),
    not a random compression of the outputs, which would add spurious zeros when p > w.
    Independently, the normal rank is the rank of R(s) at a few random complex s, and for
    p == w the zeros are also the finite generalized eigenvalues of the square pencil
    itself; both are recorded as cross-checks. The data are first put in units where
    ||A|| = 1 (s scaled by ||A||) and every column of E and row of C has norm 1, which
    changes no rank of R(s). Limits: the rank decisions are relative to the norm of that
    scaled pencil, so a badly balanced A (entries of very different sizes) can still hide a
    rank; zeros of multiplicity k are accurate to about eps^(1/k).

    Parameters
    ----------
    A : array_like, shape (n, n)
    E : array_like, shape (n, w)
    C : array_like, shape (p, n)

    Returns
    -------
    dict
        ``left_invertible`` (bool, from the reduction), ``normal_rank`` (from the samples),
        ``zeros`` (ndarray, complex; empty unless left invertible), ``zero_residuals``
        (smallest singular value of R(z) relative to ||R(z)||, for each zero), ``steps``,
        ``scale``, ``rank_tolerance`` and, for p == w, ``square_pencil_zeros``.

    References
    ----------
    Rosenbrock (1970); Emami-Naeini and Van Dooren (1982).
    """

    A, E, C = (np.asarray(X, float) for X in (A, E, C))
    n, w, p = A.shape[0], E.shape[1], C.shape[0]
    # Units: frequency scaled by ||A|| (zeros scale with it), unit columns of E and rows of
    # C; none of these changes a rank of R(s), so the zeros are those of the data.
    freq = float(np.linalg.norm(A, 2)) or 1.0
    M, N = _system_pencil(A / freq, _unit_columns(E, 1.0), _unit_columns(C.T, 1.0).T)
    scale = max(np.linalg.norm(M, 2), 1.0)
    rtol = _rank_tol(n + max(p, w), scale)
    kind, pencil, steps = _reduce_pencil(M, N, rtol)
    zeros = _finite_eigenvalues(*pencil) if kind == "square" else np.zeros(0, complex)
    rank, ranks, points = _normal_rank(M, N)
    out = {"left_invertible": kind != "deficient", "reduction": kind,
           "normal_rank": rank, "normal_rank_samples": ranks,
           "sample_points": [[freq * x for x in pt] for pt in points],
           "n_plus_w": n + w, "zeros": freq * zeros, "steps": steps, "scale": freq * scale,
           "frequency_scale": freq, "rank_tolerance": rtol,
           "zero_residuals": [_zero_residual(M, N, z) for z in zeros]}
    if p == w:
        out["square_pencil_zeros"] = freq * _finite_eigenvalues(M, N)
    return out


def _zero_residual(M, N, z):
    R = M - z * N
    sv = np.linalg.svd(R, compute_uv=False)
    return float(sv[-1] / max(sv[0], EPS))


# ------------------------------------------------- (c) of Theorem 2: the float64 decision


def _zero_band(scale, size, count):
    """How far from the axis a computed zero may be while the true one is on it."""
    return scale * (RANK_FACTOR * size * EPS) ** (1.0 / max(count, 1))


def min_phase_left_invertible_float(A, E, C, tol=DEFAULT):
    """(c) of Theorem 2 (not a hypothesis of Theorem 1): (A, E, C, 0) is minimum phase and
    left invertible.

    Left invertible: the system matrix R(s) = [[A - sI, E], [C, 0]] has normal rank n + w
    (full column rank; impossible when p < w). Minimum phase: every invariant zero has
    Re < 0; a zero on the imaginary axis makes the system non-minimum-phase. Two-sided: a
    computed zero with Re > band fails, all with Re < -band hold, where band = scale
    (RANK_FACTOR size eps)^(1/k), k the number of zeros (the error of a k-fold zero); a zero
    within the band on either side, or a normal rank found deficient to within the rank
    tolerance, is settled exactly on the data as stored (the zero polynomial, gcd of the
    maximal minors, and where its roots lie: :func:`verify.numerics.exact_spectrum.root_location`,
    cross-checked by the Routh array) when n + w <= ``EXACT_MAX_ORDER``, else undecidable.
    p < w is structural (never left invertible). The zeros come from
    :func:`invariant_zeros`.

    Parameters
    ----------
    A : array_like, shape (n, n)
    E : array_like, shape (n, w)
    C : array_like, shape (p, n)
    tol : Tolerances
        Unused (the rank constants of this module decide); kept for a uniform signature.

    Returns
    -------
    Condition
        A failing reason names the rank deficiency or the zero in the closed right half
        plane. ``data`` holds the zeros, their residuals, the normal rank, the band.

    References
    ----------
    Rosenbrock (1970); Emami-Naeini and Van Dooren (1982).
    """
    A, E, C = (np.asarray(X, float) for X in (A, E, C))
    n, w, p = A.shape[0], E.shape[1], C.shape[0]
    letters = {"thm1": None, "thm2": "(c)"}
    z = invariant_zeros(A, E, C)
    zeros = z["zeros"]
    band = _zero_band(z["scale"], n + max(p, w), len(zeros))
    data = {"left_invertible": z["left_invertible"], "normal_rank": z["normal_rank"],
            "normal_rank_samples": z["normal_rank_samples"], "n_plus_w": n + w,
            "reduction": z["reduction"], "reduction_steps": z["steps"],
            "zeros": [_c(x) for x in zeros], "zero_residuals": z["zero_residuals"],
            "band": band, "rank_tolerance": z["rank_tolerance"], "rank_factor": RANK_FACTOR,
            "method": "orthogonal reduction of the system pencil (Emami-Naeini-Van Dooren)",
            "rigor": "numerical"}
    if "square_pencil_zeros" in z:
        data["square_pencil_zeros"] = [_c(x) for x in z["square_pencil_zeros"]]
    if (z["normal_rank"] == n + w) != z["left_invertible"]:
        return Condition("min_phase_left_invertible", None,
                         f"the reduction and the sampled normal rank ({z['normal_rank']} of "
                         f"{n + w}) disagree on left invertibility", letters, data)
    if p < w:  # structural: the normal rank is at most n + p < n + w, whatever the entries
        data["rigor"] = "symbolic"
        return Condition("min_phase_left_invertible", False,
                         f"(A, E, C, 0) is not left invertible: the system matrix has normal "
                         f"rank {z['normal_rank']} < n + w = {n + w} (p = {p} outputs < w = {w} "
                         "disturbances)", letters, data)
    if not z["left_invertible"]:
        return _decide_deficient(A, E, C, z, letters, data)
    return _decide_zeros(A, E, C, zeros, band, letters, data)


def _decide_deficient(A, E, C, z, letters, data):
    """A normal rank found deficient in float64 (singular values at or under the rank
    tolerance at every sample) is only possibly deficient: settle it exactly (every maximal
    minor of the system matrix vanishes) when the system is small, else undecidable."""
    n, w = A.shape[0], E.shape[1]
    lost = (f"the system matrix has normal rank {z['normal_rank']} < n + w = {n + w} to within "
            f"the rank tolerance {z['rank_tolerance']:.1e}")
    return _settle_exactly(
        A, E, C, lost,
        f"(A, E, C, 0) is not left invertible: {lost}; exactly, every maximal minor of the "
        "system matrix vanishes",
        f"{lost}, yet exactly it has full column normal rank (left invertible)", letters, data)


def _settle_exactly(A, E, C, doubt, deficient, full_rank, letters, data):
    """What float64 left in doubt (``doubt`` says what), settled on the exact zero polynomial:
    undecidable when the system is too large for it, not left invertible (``deficient``) when
    every maximal minor vanishes, else minimum phase decided on its roots (``full_rank``
    prefixes that reason)."""
    name = "min_phase_left_invertible"
    poly = _exact_zero_poly(A, E, C)
    if poly is None:
        return Condition(name, None, f"{doubt}: undecidable in float64 (too large for the exact "
                         "test)", letters, data)
    data["exact_zero_poly"] = [str(c) for c in poly]
    if not poly:
        data["rigor"] = "symbolic"
        return Condition(name, False, deficient, letters, data)
    return _exact_zero_decision(poly, full_rank, letters, data)


def _exact_zero_decision(poly, near, letters, data):
    """Minimum phase from the exact zero polynomial (a nonzero one): every root Re < 0."""
    name = "min_phase_left_invertible"
    loc = exact_spectrum.root_location(poly)
    if loc is None:
        return Condition(name, None, f"{near}: the exact test could not separate a real part "
                         f"from 0 at {exact_spectrum.ROOT_MAX_PREC} bits", letters, data)
    if loc.hurwitz != hurwitz_exact(poly):  # two exact methods; cannot disagree
        raise ArithmeticError("root location and Routh array disagree on the zero polynomial")
    data.update({"rigor": "symbolic", "n_rhp": loc.rhp, "n_axis": loc.axis, "n_lhp": loc.lhp,
                 "exact": loc.to_dict()})
    if loc.degree == 0:
        return Condition(name, True, f"{near}; exactly, (A, E, C, 0) has no finite invariant "
                         "zeros", letters, data)
    if loc.hurwitz:
        return Condition(name, True, f"{near}; exactly, all {loc.degree} invariant zero(s) lie "
                         f"in the open left half plane ({_roots_text(loc, 'lhp')})", letters,
                         data)
    listed = "; ".join(f"{k}: {_roots_text(loc, key)}" for k, key in
                       (("Re > 0", "rhp"), ("on the axis", "axis")) if loc.on_side(key))
    return Condition(name, False, f"{near}; exactly, the zero polynomial has {loc.rhp} root(s) "
                     f"with Re > 0 and {loc.axis} on the imaginary axis ({listed}): not "
                     "minimum phase", letters, data)


def _decide_zeros(A, E, C, zeros, band, letters, data):
    """Minimum phase from the computed zeros, settling zeros inside the band exactly.

    Two-sided: the largest real part > band fails, every real part < -band holds; a zero
    within the band of the axis, on either side, is settled on the exact zero polynomial.
    """
    name = "min_phase_left_invertible"
    if len(zeros) == 0:
        return Condition(name, True, "left invertible (normal rank n + w = "
                         f"{data['n_plus_w']}) with no finite invariant zeros", letters, data)
    worst = zeros[np.argmax(zeros.real)]
    listed = ", ".join(_fmt(x) for x in sorted(zeros, key=lambda x: -x.real))
    if worst.real > band:
        return Condition(name, False, f"invariant zero at s = {_fmt(worst)} in the open right "
                         f"half plane (zeros: {listed}): not minimum phase", letters, data)
    if worst.real < -band:
        return Condition(name, True, f"left invertible; every invariant zero has Re < "
                         f"-{band:.1e} (zeros: {listed})", letters, data)
    near = f"invariant zero at s = {_fmt(worst)} within the band {band:.1e} of the axis"
    return _settle_exactly(
        A, E, C, near,
        f"{near}; exactly, every maximal minor of the system matrix vanishes: not left "
        "invertible for the data as stored", near, letters, data)
