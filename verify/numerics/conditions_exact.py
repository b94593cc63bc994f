"""Exact rational arithmetic for the exact fallbacks of :mod:`verify.numerics.conditions`.

When a floating-point decision of :mod:`verify.numerics.conditions` (a PBH rank, an invariant zero)
falls inside its rounding band, it is settled on the data as stored, whose float entries
are exact binary rationals. This module computes the exact objects that settle it: a matrix
as exact rationals (:func:`_exact_matrix`), the characteristic polynomial of the
uncontrollable part of (A, B) (python-flint), the invariant zero polynomial of (A, E, C, 0)
(the gcd of the maximal minors of the system matrix, sympy) and the Routh test
:func:`hurwitz_exact`, within the size limits ``EXACT_MAX_ORDER`` and ``EXACT_MAX_MINORS``.
The decisions, with their :class:`~verify.numerics.conditions.Condition` results and reasons,
stay in :mod:`verify.numerics.conditions` (which re-exports these names); where the roots of an
exact polynomial lie is decided by :mod:`verify.numerics.exact_spectrum`.
"""

from fractions import Fraction
from itertools import combinations
from math import comb

import numpy as np

from verify.numerics import exact_spectrum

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


#: The exact test of im E in im B (ranks over Q) only for at most this many rows.
EXACT_IMAGE_MAX_ROWS = 200


def exact_image(B, E):
    """Whether im E lies in im B for the data as stored, exactly: rank [B, E] = rank B over Q
    (python-flint), and the size of the part of E outside im B (the orthogonal residual
    E - V (V'V)^-1 V'E, V a basis of im B, exact, its Frobenius norm rounded to a float).

    Returns
    -------
    dict or None
        ``inside`` (bool), ``rank_B``, ``rank_BE``, ``outside_norm`` (float, relative to
        ||E||_F when E != 0), ``outside_norm_absolute``; None when B has more than
        ``EXACT_IMAGE_MAX_ROWS`` rows.
    """
    from flint import fmpq, fmpq_mat

    B, E = np.atleast_2d(np.asarray(B, float)), np.atleast_2d(np.asarray(E, float))
    n = B.shape[0]
    if n > EXACT_IMAGE_MAX_ROWS:
        return None
    Bq = exact_spectrum.rational_matrix(B)
    BEq = exact_spectrum.rational_matrix(np.hstack([B, E]))
    rank_B, rank_BE = Bq.rank(), BEq.rank()
    Eq = exact_spectrum.rational_matrix(E)
    if rank_B == 0:
        R = Eq
    else:
        echelon, r = Bq.transpose().rref()       # the first r rows span im B (as rows)
        V = fmpq_mat([[echelon[k, i] for k in range(r)] for i in range(n)])   # n x r
        Vt = V.transpose()
        R = Eq - V * (Vt * V).solve(Vt * Eq)
    outside = _sqrt_float(sum((x * x for x in R.entries()), fmpq(0)))
    e_norm = float(np.linalg.norm(E))
    return {"inside": rank_BE == rank_B, "rank_B": int(rank_B), "rank_BE": int(rank_BE),
            "outside_norm_absolute": outside,
            "outside_norm": outside / e_norm if e_norm else 0.0}


def _sqrt_float(q):
    """sqrt of a nonnegative rational as a float (no overflow or underflow of the square)."""
    from flint import arb, ctx

    if q == 0:
        return 0.0
    with ctx.workprec(64):
        return float((arb(q.p) / arb(q.q)).sqrt().mid())


# ------------------------------------------------------------------ the exact decisions
# Each returns (holds, reason, data) for the data as stored, or None when the system is too
# large for the exact test (or, for a root location, beyond its precision).
# verify.numerics.conditions lets them decide over the float64 tests and says both where the two
# differ.


def exact_closed_lhp(A, max_order):
    """(b) exactly: the roots of A's characteristic polynomial over Q, located."""
    A = np.asarray(A, float)
    if A.shape[0] > max_order:
        return None
    _, loc = exact_spectrum.eigenvalue_location(A)
    if loc is None:
        return None
    data = {"n_rhp": loc.rhp, "n_axis": loc.axis, "n_lhp": loc.lhp, "exact": loc.to_dict()}
    if loc.rhp:
        return (False, f"exactly, A as stored has {loc.rhp} eigenvalue(s) in the open right "
                       f"half plane ({exact_spectrum.roots_text(loc, 'rhp')})", data)
    axis = f" ({exact_spectrum.roots_text(loc, 'axis')})" if loc.axis else ""
    return (True, f"exactly, no eigenvalue of A as stored lies in the open right half plane: "
                  f"{loc.axis} on the imaginary axis{axis}, {loc.lhp} in the open left half "
                  "plane", data)


def exact_pbh(A, G, side, words):
    """Stabilizable (side "left", G = B) or detectable (side "right", G = C) exactly: the
    characteristic polynomial of the uncontrollable (unobservable) part over Q, located."""
    A, G = np.asarray(A, float), np.asarray(G, float)
    n = A.shape[0]
    cols = G.shape[1 if side == "left" else 0]
    if n + cols > EXACT_MAX_ORDER:
        return None
    poly = (_exact_uncontrollable_poly(A, G) if side == "left"
            else _exact_uncontrollable_poly(A.T, G.T))
    data = {"exact_lost_poly": [str(c) for c in poly]}
    degree = len(poly) - 1
    if degree == 0:
        return (True, f"exactly, {words['pair']} is {words['kept']} for the data as stored (no "
                      f"{words['mode']} part)", data)
    loc = exact_spectrum.root_location(poly)
    if loc is None:
        return None
    if loc.hurwitz != hurwitz_exact(poly):  # two exact methods; cannot disagree
        raise ArithmeticError(f"root location and Routh array disagree on the {words['mode']} "
                              "part")
    data.update({"n_rhp": loc.rhp, "n_axis": loc.axis, "n_lhp": loc.lhp,
                 "exact": loc.to_dict()})
    if loc.hurwitz:
        return (True, f"exactly, the {degree} {words['mode']} mode(s) of the data as stored all "
                      f"lie in the open left half plane ({exact_spectrum.roots_text(loc, 'lhp')})",
                data)
    listed = "; ".join(f"{k}: {exact_spectrum.roots_text(loc, key)}" for k, key in
                       (("Re > 0", "rhp"), ("on the axis", "axis")) if loc.on_side(key))
    return (False, f"exactly, the {words['mode']} part of the data as stored (degree {degree}) "
                   f"has {loc.rhp} root(s) with Re > 0 and {loc.axis} on the imaginary axis "
                   f"({listed})", data)


def exact_min_phase(A, E, C):
    """(c) of Theorem 2 exactly: the invariant zero polynomial over Q and its roots."""
    A, E, C = (np.asarray(X, float) for X in (A, E, C))
    poly = _exact_zero_poly(A, E, C)
    if poly is None:
        return None
    data = {"exact_zero_poly": [str(c) for c in poly]}
    if not poly:
        return (False, "exactly, every maximal minor of the system matrix vanishes: (A, E, C, 0) "
                       "is not left invertible for the data as stored", data)
    loc = exact_spectrum.root_location(poly)
    if loc is None:
        return None
    if loc.hurwitz != hurwitz_exact(poly):  # two exact methods; cannot disagree
        raise ArithmeticError("root location and Routh array disagree on the zero polynomial")
    data.update({"n_rhp": loc.rhp, "n_axis": loc.axis, "n_lhp": loc.lhp,
                 "exact": loc.to_dict()})
    if loc.degree == 0:
        return (True, "exactly, (A, E, C, 0) as stored is left invertible with no finite "
                      "invariant zeros", data)
    if loc.hurwitz:
        return (True, f"exactly, (A, E, C, 0) as stored is left invertible and all "
                      f"{loc.degree} invariant zero(s) lie in the open left half plane "
                      f"({exact_spectrum.roots_text(loc, 'lhp')})", data)
    listed = "; ".join(f"{k}: {exact_spectrum.roots_text(loc, key)}" for k, key in
                       (("Re > 0", "rhp"), ("on the axis", "axis")) if loc.on_side(key))
    return (False, f"exactly, the zero polynomial of the data as stored has {loc.rhp} root(s) "
                   f"with Re > 0 and {loc.axis} on the imaginary axis ({listed}): not minimum "
                   "phase", data)


def exact_image_decision(B, E):
    """(d)/(e) exactly: rank [B, E] = rank B over Q (:func:`exact_image`)."""
    out = exact_image(B, E)
    if out is None:
        return None
    data = {"exact_image": out}
    if out["inside"]:
        return (True, f"exactly, rank [B, E] = rank B = {out['rank_B']} over Q: E = B X for the "
                      "data as stored", data)
    return (False, f"E is outside im B by {out['outside_norm']:.1e} (relative to ||E||) on the "
                   f"stored values: rank [B, E] = {out['rank_BE']} > rank B = {out['rank_B']} "
                   "over Q", data)
