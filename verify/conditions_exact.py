"""Exact rational arithmetic for the exact fallbacks of :mod:`verify.conditions`.

When a floating-point decision of :mod:`verify.conditions` (a PBH rank, an invariant zero)
falls inside its rounding band, it is settled on the data as stored, whose float entries
are exact binary rationals. This module computes the exact objects that settle it: a matrix
as exact rationals (:func:`_exact_matrix`), the characteristic polynomial of the
uncontrollable part of (A, B) (python-flint), the invariant zero polynomial of (A, E, C, 0)
(the gcd of the maximal minors of the system matrix, sympy) and the Routh test
:func:`hurwitz_exact`, within the size limits ``EXACT_MAX_ORDER`` and ``EXACT_MAX_MINORS``.
The decisions, with their :class:`~verify.conditions.Condition` results and reasons, stay in
:mod:`verify.conditions` (which re-exports these names); where the roots of an exact
polynomial lie is decided by :mod:`verify.exact_spectrum`.
"""

from fractions import Fraction
from itertools import combinations
from math import comb

import numpy as np

from verify import exact_spectrum

__all__ = ["EXACT_MAX_MINORS", "EXACT_MAX_ORDER", "hurwitz_exact"]

#: Exact fallback of the PBH tests and of the zero test only for systems with at most this
#: many states plus columns (of B, of C' or of E); the cost of the exact Krylov bases and of
#: the determinants of the symbolic system matrix grows quickly with the size.
EXACT_MAX_ORDER = 10
#: Exact fallback for a non-square system matrix only when it has at most this many
#: maximal minors (their gcd is the zero polynomial).
EXACT_MAX_MINORS = 64


def _exact_matrix(M):
    """M as a sympy matrix of exact rationals (every float is a binary rational)."""
    import sympy

    M = np.asarray(M, float)
    return sympy.Matrix(M.shape[0], M.shape[1],
                        [sympy.Rational(float(x)) for x in M.ravel()])


def _fractions(poly):
    """The coefficients of a sympy Poly (highest degree first) as Fractions."""
    return [Fraction(int(c.p), int(c.q)) for c in poly.all_coeffs()]


def hurwitz_exact(coeffs):
    """Whether a real polynomial has all its roots in the open left half plane, exactly.

    The Routh array in rational arithmetic: with a positive leading coefficient the
    polynomial is Hurwitz iff every entry of the first column is positive; a zero entry
    means a root on the imaginary axis or in the right half plane.

    Parameters
    ----------
    coeffs : sequence of rationals
        Highest degree first (int, Fraction or sympy Rational).

    Returns
    -------
    bool
        True for a constant (no roots).

    References
    ----------
    E. J. Routh, "A Treatise on the Stability of a Given State of Motion", 1877.
    """
    c = [Fraction(x) if not hasattr(x, "q") else Fraction(int(x.p), int(x.q)) for x in coeffs]
    while c and c[0] == 0:
        c.pop(0)
    if len(c) <= 1:
        return True
    if c[0] < 0:
        c = [-x for x in c]
    if any(x <= 0 for x in c):  # necessary: all coefficients positive
        return False
    prev, cur = c[0::2], c[1::2]
    for _ in range(len(c) - 2):
        if cur[0] <= 0:
            return False
        width = max(len(prev) - 1, 1)
        nxt = [(cur[0] * _at(prev, i + 1) - prev[0] * _at(cur, i + 1)) / cur[0]
               for i in range(width)]
        prev, cur = cur, nxt
    return cur[0] > 0


def _at(row, i):
    return row[i] if i < len(row) else Fraction(0)


def _exact_uncontrollable_poly(A, B):
    """The characteristic polynomial of the uncontrollable part of (A, B), exactly.

    charpoly(A) divided by the characteristic polynomial of A restricted to the exact
    controllable subspace im [B, AB, ..., A^(n-1) B] (a basis from the reduced row echelon
    form of the Krylov matrix, the restriction R from A V = V R), in rational arithmetic
    (python-flint).

    Returns
    -------
    list of Fraction
        Coefficients, highest degree first ([1] when (A, B) is controllable).
    """
    from flint import fmpq_mat

    Ae, Be = exact_spectrum.rational_matrix(A), exact_spectrum.rational_matrix(B)
    n, m = Ae.nrows(), Be.ncols()
    blocks, power = [], Be
    for _ in range(n):
        blocks.append(power)
        power = Ae * power
    krylov_t = fmpq_mat([[blk[i, j] for i in range(n)] for blk in blocks for j in range(m)])
    echelon, rank = krylov_t.rref()
    full = Ae.charpoly()
    if rank == 0:
        return exact_spectrum._fractions_of(full)
    V = fmpq_mat([[echelon[k, i] for k in range(rank)] for i in range(n)])  # n x rank
    Vt = V.transpose()
    restricted = (Vt * V).solve(Vt * Ae * V)
    if Ae * V != V * restricted:  # cannot happen: the Krylov space is A-invariant
        raise ArithmeticError("exact controllable subspace is not invariant under A")
    quotient, remainder = divmod(full, restricted.charpoly())
    if not remainder.is_zero():  # cannot happen: the restriction's polynomial divides it
        raise ArithmeticError("exact controllable-subspace division left a remainder")
    return exact_spectrum._fractions_of(quotient)


def _exact_zero_poly(A, E, C):
    """The invariant zero polynomial of (A, E, C, 0), exactly, or None when too large.

    For a system matrix R(s) = [[A - sI, E], [C, 0]] of full column normal rank n + w, the
    invariant zeros are the roots of the gcd of its maximal (n + w)-minors (the product of
    the invariant factors of its Smith form).

    Returns
    -------
    list of Fraction or None
        Highest degree first; [] when the normal rank is deficient (every minor vanishes).
    """
    import sympy

    n, w, p = A.shape[0], E.shape[1], C.shape[0]
    if n + w > EXACT_MAX_ORDER or p < w or comb(n + p, n + w) > EXACT_MAX_MINORS:
        return None
    s = sympy.Symbol("s")
    R = sympy.Matrix.vstack(
        sympy.Matrix.hstack(_exact_matrix(A) - s * sympy.eye(n), _exact_matrix(E)),
        sympy.Matrix.hstack(_exact_matrix(C), sympy.zeros(p, w)))
    g = sympy.Poly(0, s)
    for rows in combinations(range(n + p), n + w):
        minor = sympy.Poly(R.extract(list(rows), list(range(n + w))).det(method="berkowitz"),
                           s)
        g = minor if g.is_zero else sympy.gcd(g, minor)
    if g.is_zero:
        return []
    return _fractions(g)
