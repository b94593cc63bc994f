"""Rigorous arithmetic: ball matrices and definiteness proved, three-valued.

Every float64 number is an exact binary rational, so a model typed in floats is exact data,
and python-flint's ball arithmetic (arb: a midpoint and a radius that provably contains the
true value) can carry it through a proof. This module holds the shared pieces:

* ball matrices from float arrays (exact) and back (midpoint and a rigorous radius);
* **definiteness, proved**: ``positive_definite(M)`` answers True (proved, with a rigorous
  lower bound on lambda_min), False (proved not: a Rayleigh quotient <= 0 enclosed, or a
  non-positive pivot of an exact or ball LDL'), or None (cannot be decided at this precision:
  definite, if at all, by less than the rounding of the test). Kronecker products of
  identical agents have repeated eigenvalues; nothing here encloses eigenvalues, so they do
  no harm.

Two routes decide True, cheapest first:

1. **Rump's criterion** (the fast path, any size): if a floating-point Cholesky factorization
   of A~ = fl(mid(M) - sigma I) runs to completion, then R~'R~ = A~ + Delta with
   ||Delta||_2 <= gamma_{n+1} / (1 - gamma_{n+1}) tr(A~) plus an underflow term, whatever the
   order of evaluation (blocked LAPACK included) [1, 2]; so lambda_min(mid M) >= sigma - that
   - the rounding of the subtraction, and lambda_min(M) >= that - ||rad M||_2 for every
   matrix in the ball. The bound is evaluated in ball arithmetic, so the proof rests on the
   theorem and IEEE arithmetic in the factorization only.
2. **LDL' in ball arithmetic** (n <= ``BALL_LDL_MAX``): every pivot proved positive. An exact
   (rational) matrix is decided exactly this way, a semidefinite one included.

References
----------
.. [1] S. M. Rump, "Verification of positive definiteness", BIT Numer. Math. 46 (2006) 433-452.
.. [2] N. J. Higham, Accuracy and Stability of Numerical Algorithms, 2nd ed., SIAM 2002,
   Theorem 10.3.
"""

from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from verify.core.errors import ProofLimit

__all__ = ["Definiteness", "positive_definite", "negative_definite", "lambda_max_enclosure",
           "lambda_min_enclosure", "ball_matrix", "ball_kron", "mid_rad", "upper_float",
           "lower_float", "working_precision", "powers_of_two",
           "PRECISION", "BALL_LDL_MAX"]

#: Bits of the ball arithmetic (float64 data are exact at any precision; this only sets how
#: much the radii grow in the proofs' evaluations).
PRECISION = 128
#: LDL' in ball arithmetic costs n^3 / 3 Python-level ball operations: up to this size only.
BALL_LDL_MAX = 40
U = 2.0 ** -53              # unit roundoff of float64
ETA = 2.0 ** -1074          # smallest positive subnormal


@contextmanager
def working_precision(bits=PRECISION):
    """python-flint's precision is global: set it for a block and restore it."""
    from flint import ctx

    old = ctx.prec
    ctx.prec = max(int(bits), old)
    try:
        yield
    finally:
        ctx.prec = old


# ---------------------------------------------------------------------------------------------
# conversions


def ball_matrix(M, rad=None):
    """An arb_mat holding the float array ``M`` exactly (with entrywise radii ``rad``)."""
    from flint import arb, arb_mat

    M = np.asarray(M, float)
    if M.ndim != 2:
        raise ValueError("ball_matrix needs a 2-d array")
    if not np.isfinite(M).all():
        # a float step overflowed (or was handed inf/nan): no proof can start from it
        raise ProofLimit("a matrix to be enclosed is not finite")
    if rad is None:
        return arb_mat(M.tolist())
    R = np.asarray(rad, float)
    return arb_mat([[arb(float(m), float(r)) for m, r in zip(mr, rr)]
                    for mr, rr in zip(M, R)])


def powers_of_two(t):
    """``t`` as a float array, every entry checked to be a power of two (a balancing scale:
    division and multiplication by it are exact, which the proofs that undo a balancing
    assume); raises ProofLimit otherwise."""
    t = np.asarray(t, float)
    mantissa, _ = np.frexp(t)
    if not (np.isfinite(t).all() and (t > 0).all() and (mantissa == 0.5).all()):
        raise ProofLimit("a balancing scale is not a power of two: the scaled matrices would "
                         "not be exact")
    return t


def upper_float(x):
    """A float64 >= every point of the arb ball ``x`` (inf when x is not finite)."""
    from flint import arb

    if not x.is_finite():
        return np.inf
    u = x.upper()
    v = float(u.mid()) + float(u.rad())
    v = np.nextafter(v, np.inf)
    while not arb(v) >= x:
        v = np.nextafter(v + abs(v) * 1e-15, np.inf)
    return float(v)


def lower_float(x):
    """A float64 <= every point of the arb ball ``x``."""
    return -upper_float(-x)


def mid_rad(Mb):
    """(mid, rad): float arrays with every matrix in the ball Mb within mid +- rad entrywise
    (the rounding of the midpoint to float64 is folded into rad; an exact float entry has
    rad 0)."""
    rows, cols = Mb.nrows(), Mb.ncols()
    mids, rads, rests = [], [], []
    for x in Mb.entries():
        c = x.mid()
        m = float(c)
        mids.append(m)
        rads.append(float(x.rad()))
        rests.append(float((c - m).abs_upper()))
    mid = np.array(mids, float).reshape(rows, cols)
    rad = (np.abs(np.array(rads, float)) + np.abs(np.array(rests, float))).reshape(rows, cols)
    # float(.) rounds to nearest: each of the two conversions and the sum can lose a relative
    # 2^-53 (and a subnormal's absolute 2^-1075); outward by more than both
    inexact = rad != 0
    rad = np.where(inexact, rad * (1 + 2.0 ** -50) + 2.0 ** -1073, 0.0)
    if not np.isfinite(mid).all():
        rad = np.where(np.isfinite(mid), rad, np.inf)
    return mid, rad


def abs2(z):
    """|z|^2 of a complex ball as re^2 + im^2 by products: arb's ** on a ball containing 0
    gives nan (exp(2 log |z|))."""
    return z.real * z.real + z.imag * z.imag


def frobenius_upper(*parts):
    """A float >= ||R||_F (>= ||R||_2) for R = |parts[0]| + |parts[1]| + ... (entrywise, the
    sum taken exactly).

    Evaluated in float64 with every rounding bounded a priori (the terms are nonnegative):
    the K-term entry sums lose at most a factor (1 + u)^(K - 1), the squares (1 + u) and an
    underflow of 2^-1075 each, and numpy's sum of the m squares, in whatever order,
    at most a factor 1 / (1 - gamma_{m-1}) (Higham, Accuracy and Stability, Lemma 3.1 and
    section 4.2); the factors and the square root are applied in ball arithmetic."""
    from flint import arb

    arrays = [np.abs(np.asarray(P, float)).ravel() for P in parts]
    if not arrays or arrays[0].size == 0:
        return 0.0
    entry = arrays[0].copy()
    for x in arrays[1:]:
        entry = entry + x
    top = float(entry.max())
    if not np.isfinite(top):
        return np.inf
    m, k = entry.size, len(arrays)
    if top == 0:
        return 0.0
    if top > 1e150 or top < 1e-150:
        # squares would overflow or underflow: ||R||_F <= sqrt(m) max |r_ij|, and the float
        # entry sums are at most (1 + u)^(K - 1) below the exact ones (subnormal sums exact)
        with working_precision():
            return upper_float(arb(top) * (1 + arb(U)) ** (k - 1) * arb(m).sqrt())
    total = float(np.sum(entry * entry))
    with working_precision():
        u = arb(U)
        gamma = (m - 1) * u / (1 - (m - 1) * u) if m > 1 else arb(0)
        bound = (arb(total) / (1 - gamma) * (1 + u) ** (2 * k - 1)
                 + m * arb(ETA))
        return upper_float(bound.sqrt())


def _symmetrized(Mb):
    """The ball matrix whose (i, j) and (j, i) entries are both the (i, j) entry for i <= j:
    every symmetric matrix in Mb lies in it (and only symmetric matrices matter here)."""
    n = Mb.nrows()
    out = Mb.__class__(n, n)
    for i in range(n):
        for j in range(i, n):
            out[i, j] = Mb[i, j]
            out[j, i] = Mb[i, j]
    return out


def _as_ball(M):
    from flint import arb_mat, fmpq_mat

    if isinstance(M, fmpq_mat):
        return arb_mat(M)
    if isinstance(M, arb_mat):
        return M
    return ball_matrix(M)


# ---------------------------------------------------------------------------------------------
# definiteness


@dataclass(frozen=True)
class Definiteness:
    """A three-valued answer to "is this symmetric matrix positive definite?".

    Attributes
    ----------
    holds : bool or None
        True proved definite, False proved not, None undecided at this precision.
    bound : float or None
        holds True: a rigorous lower bound on lambda_min (> 0; for every symmetric matrix in
        the ball). holds False: a rigorous upper bound on a Rayleigh quotient (<= 0), so on
        lambda_min; None for an exact non-positive pivot.
    method : str
        "rump", "ball-ldl", "exact-ldl" or "rayleigh".
    reason : str
        One line.
    """

    holds: bool | None
    bound: float | None
    method: str
    reason: str

    def summary(self):
        return {"holds": self.holds, "bound": self.bound, "method": self.method,
                "reason": self.reason}


def _gamma(n):
    g = (n + 1) * U
    return g / (1 - g)


def rump_lower_bound(mid, r, sigma):
    """A rigorous lower bound on lambda_min of every symmetric matrix within ||.||_2 <= r of
    ``mid``, when the float Cholesky of fl(mid - sigma I) completes; None when it fails.

    Parameters
    ----------
    mid : ndarray, shape (n, n), symmetric float64
    r : float
        An upper bound on the 2-norm of the ball's radius matrix.
    sigma : float
        The shift (any real; lambda_max_enclosure uses negative ones on -M).
    """
    from flint import arb

    n = mid.shape[0]
    shifted = mid - sigma * np.eye(n)
    try:
        factor = sla.cholesky(shifted, lower=False, check_finite=True)
    except (np.linalg.LinAlgError, ValueError):
        return None
    if not np.isfinite(factor).all():
        return None   # an overflow inside the factorization: the error bound assumes none
    diag = np.diag(shifted)
    if not (diag > 0).all():
        return None
    with working_precision():
        trace = arb(0)
        for d in diag:
            trace += arb(float(d))
        g = arb(n + 1) * arb(U)
        gamma = g / (1 - g)
        biggest = arb(float(np.max(np.abs(diag))))
        # Cholesky backward error (Rump's Theorem 2.3 / Higham 10.3), the underflow term, the
        # rounding of the diagonal subtraction (<= u |a~_ii|), then the ball's radius.
        # (the underflow term is taken twice Rump's, which costs nothing at these sizes)
        backward = (gamma / (1 - gamma) * trace
                    + 8 * (n + 2) * (2 * (n + 2) + biggest) * arb(ETA))
        lower = arb(float(sigma)) - backward - arb(U) * biggest * 2 - arb(float(r))
        return lower_float(lower)


def _shifts(mid, r, est):
    """Shifts to try, largest first: near the estimate (a sharp lower bound), half of it,
    and the smallest one that can succeed (twice the bound the criterion subtracts)."""
    n = len(mid)
    diag = np.abs(np.diag(mid))
    least = 2 * (_gamma(n) / (1 - _gamma(n)) * float(diag.sum()) * (1 + 2 * n * U)
                 + 2 * U * float(diag.max()) + r) + 1e-300
    return [s for s in (0.99 * est, 0.5 * est, least) if s < est]


def _ldl_pivots(Mb):
    """Pivots of M = L D L' (no pivoting) in ball arithmetic, stopping at the first pivot
    not proved positive: (pivots, index of that pivot or None)."""
    n = Mb.nrows()
    A = [[Mb[i, j] for j in range(n)] for i in range(n)]
    pivots = []
    for k in range(n):
        d = A[k][k]
        pivots.append(d)
        if not d > 0:
            return pivots, k
        for i in range(k + 1, n):
            lik = A[i][k] / d
            for j in range(k + 1, i + 1):
                A[i][j] = A[i][j] - lik * A[j][k]   # lower triangle only
    return pivots, None


def _exact_ldl(Mq):
    """Exact LDL' over Q: True definite, False not (a pivot <= 0 after positive ones)."""
    n = Mq.nrows()
    A = [[Mq[i, j] for j in range(n)] for i in range(n)]
    for k in range(n):
        d = A[k][k]
        if not d > 0:
            return False, k, d
        for i in range(k + 1, n):
            lik = A[i][k] / d
            for j in range(k + 1, i + 1):
                A[i][j] = A[i][j] - lik * A[j][k]
    return True, None, None


def positive_definite(M, cheap_first=True):
    """Prove the symmetric matrix M positive definite, or prove it is not, or say neither.

    Parameters
    ----------
    M : ndarray (float64, exact), flint.arb_mat (a ball matrix), a pair (mid, rad) of float
        arrays (the ball |M - mid| <= rad entrywise), or flint.fmpq_mat (exact)
        Square and taken as symmetric: the (i, j) entry for i <= j stands for both (for a
        ball, only its symmetric members are considered; a rational matrix must be
        symmetric).

    Returns
    -------
    Definiteness
        ``holds`` True with a rigorous lower bound on lambda_min, False with the witness, or
        None with the reason.

    Raises
    ------
    ValueError
        Not square, or not finite.
    """
    from flint import fmpq_mat

    if isinstance(M, fmpq_mat):
        return _positive_definite_exact(M)
    shape = (M.shape if isinstance(M, np.ndarray) else np.shape(M[0]) if isinstance(M, tuple)
             else (M.nrows(), M.ncols()))
    if len(shape) != 2 or shape[0] != shape[1]:
        raise ValueError("positive_definite needs a square matrix")
    n = shape[0]
    with working_precision():
        ball, mid, r = _center(M)
        if mid is None:
            return Definiteness(None, None, "rump", "the matrix is not finite")
        eigs, vecs = np.linalg.eigh(mid)
        est = float(eigs[0])
        if est > 0:
            for sigma in _shifts(mid, r, est):
                bound = rump_lower_bound(mid, r, sigma)
                if bound is not None and bound > 0:
                    return Definiteness(True, bound, "rump", (
                        f"Rump's criterion: float Cholesky of M - {sigma:.3g} I completes; "
                        f"lambda_min >= {bound:.4g} for every matrix in the ball"))
        if est <= 0:
            witness = _rayleigh_upper(ball(), vecs[:, 0])
            if witness is not None and witness <= 0:
                return Definiteness(False, witness, "rayleigh", (
                    f"not positive definite: a Rayleigh quotient is <= {witness:.4g} for every "
                    "matrix in the ball"))
        if n <= BALL_LDL_MAX:
            pivots, bad = _ldl_pivots(ball())
            if bad is None:
                return Definiteness(True, None, "ball-ldl", (
                    "every pivot of LDL' proved positive in ball arithmetic"))
            d = pivots[bad]
            if d <= 0:
                return Definiteness(False, None, "ball-ldl", (
                    f"not positive definite: pivot {bad + 1} of LDL' is <= 0 after "
                    f"{bad} positive ones (Sylvester)"))
    gap = r + _gamma(n) / (1 - _gamma(n)) * float(np.abs(np.trace(mid)))
    return Definiteness(None, None, "rump", (
        f"cannot be decided at this precision: lambda_min ~ {est:.3g} (float64), within the "
        f"rounding and radius of the test ({gap:.1e})"))


def _positive_definite_exact(Mq):
    n = Mq.nrows()
    if Mq.ncols() != n:
        raise ValueError("positive_definite needs a square matrix")
    if Mq.transpose() != Mq:
        raise ValueError("positive_definite needs a symmetric matrix")
    ok, k, d = _exact_ldl(Mq)
    if ok:
        return Definiteness(True, None, "exact-ldl", "every pivot of LDL' over Q is positive")
    return Definiteness(False, None, "exact-ldl", (
        f"not positive definite: pivot {k + 1} of LDL' over Q is {d} <= 0 after {k} "
        "positive ones (exact)"))


def negative_definite(M):
    """``positive_definite(-M)``: the same three-valued answer for -M."""
    from flint import fmpq_mat

    if isinstance(M, fmpq_mat):
        return _positive_definite_exact(-M)
    if isinstance(M, np.ndarray):
        return positive_definite(-np.asarray(M, float))
    with working_precision():
        return positive_definite(-_as_ball(M))


def _rayleigh_upper(Mb, v):
    """An upper bound on v'Mv / v'v for every matrix in the ball (v a float vector)."""
    from flint import arb_mat

    v = np.asarray(v, float)
    if not np.isfinite(v).all() or not v.any():
        return None
    vb = arb_mat([[float(x)] for x in v])
    num = (vb.transpose() * Mb * vb)[0, 0]
    den = (vb.transpose() * vb)[0, 0]
    return upper_float(num / den)


def lambda_max_enclosure(M):
    """[lo, hi] containing lambda_max of every symmetric matrix in the ball M, or None.

    hi: Rump's criterion on -M shifted a little below its float estimate (lambda_max(M) =
    -lambda_min(-M)); lo: the Rayleigh quotient of the float top eigenvector, enclosed.

    Returns
    -------
    list of two floats, or None when no upper bound could be proved
    """
    with working_precision():
        ball, mid, r = _center(M)
        if mid is None:
            return None
        eigs, vecs = np.linalg.eigh(mid)
        scale = max(float(np.abs(eigs).max()), 1e-300)
        lo = -_rayleigh_upper(-ball(), vecs[:, -1])
        for slack in (1e-14, 1e-13, 1e-12, 1e-9, 1e-6, 1e-3):
            bound = rump_lower_bound(-mid, r, -float(eigs[-1]) - slack * scale)
            if bound is not None:
                return [float(lo), -bound]
        return None


def lambda_min_enclosure(M):
    """[lo, hi] containing lambda_min of every symmetric matrix in the ball M, or None."""
    with working_precision():
        enc = lambda_max_enclosure(-_as_ball(M) if not isinstance(M, np.ndarray) else -M)
    return None if enc is None else [-enc[1], -enc[0]]


def ball_kron(Ab, Bb):
    """The Kronecker product of two ball matrices (entries multiplied in ball arithmetic)."""
    from flint import arb_mat

    n, m = Ab.nrows(), Bb.nrows()
    p, q = Ab.ncols(), Bb.ncols()
    out = arb_mat(n * m, p * q)
    for i in range(n):
        for j in range(p):
            a = Ab[i, j]
            if a == 0:
                continue
            for k in range(m):
                for l in range(q):
                    out[i * m + k, j * q + l] = a * Bb[k, l]
    return out


def _center(M):
    """(ball, symmetric float midpoint, ||radius||_2 upper) of M, ball a zero-argument
    function building the arb_mat when a route needs it (Rump's criterion does not);
    (ball, None, None) when not finite. A float array is its own exact midpoint; a pair of
    float arrays (mid, rad) is the ball |M - mid| <= rad entrywise."""
    if isinstance(M, np.ndarray):
        M = np.asarray(M, float)
        if not np.isfinite(M).all():
            return None, None, None
        sym = np.triu(M) + np.triu(M, 1).T
        return (lambda: ball_matrix(sym)), sym, 0.0
    if isinstance(M, tuple):
        mid, rad = (np.asarray(x, float) for x in M)
        mid = np.triu(mid) + np.triu(mid, 1).T
        rad = np.triu(rad) + np.triu(rad, 1).T
        if not (np.isfinite(mid).all() and np.isfinite(rad).all()):
            return None, None, None
        return (lambda: ball_matrix(mid, rad)), mid, frobenius_upper(rad)
    Mb = _symmetrized(_as_ball(M))
    mid, rad = mid_rad(Mb)
    if not (np.isfinite(mid).all() and np.isfinite(rad).all()):
        return (lambda: Mb), None, None
    return (lambda: Mb), mid, frobenius_upper(rad)
