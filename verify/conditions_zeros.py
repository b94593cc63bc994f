"""The invariant zeros and left invertibility of (A, E, C, 0), from the system pencil.

:func:`invariant_zeros` reduces the Rosenbrock system matrix R(s) = [[A - sI, E], [C, 0]]
by orthogonal transformations (the left-invertible half of Emami-Naeini and Van Dooren's
algorithm) to a pencil without finite zeros, a pencil of deficient column rank, or a square
pencil whose generalized eigenvalues are the zeros, and samples the normal rank at random
complex points as a cross-check (``INFINITE_EIG_FACTOR``, ``NORMAL_RANK_SAMPLES`` and
``NORMAL_RANK_SEED`` are its constants). The decision built on it,
:func:`verify.conditions.min_phase_left_invertible`, and the rank tolerance and unit-column
helpers that all decisions share stay in :mod:`verify.conditions`, which re-exports these
names; the functions here import those helpers when called, not at import time, so that
either module may be imported first.

References
----------
.. [1] H. H. Rosenbrock, "State-space and Multivariable Theory", Nelson, 1970 (the system
   matrix and its invariant zeros).
.. [2] A. Emami-Naeini, P. Van Dooren, "Computation of zeros of linear multivariable
   systems", Automatica 18 (1982) 415-430 (the orthogonal reduction of the system pencil).
"""

import numpy as np
import scipy.linalg as sla

from verify.tolerances import EPS

__all__ = ["INFINITE_EIG_FACTOR", "NORMAL_RANK_SAMPLES", "NORMAL_RANK_SEED", "invariant_zeros"]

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
    from verify.conditions import _c, _rank_tol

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
    from verify.conditions import _rank_tol, _unit_columns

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
