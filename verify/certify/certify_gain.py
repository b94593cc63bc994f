"""The gain boundary rho* of Protocol 1 proved: where A - rho BB'P is Hurwitz, for rho in (0, 1].

The closing Remark of the paper says that without disturbance rho may be chosen arbitrarily.
Protocol 1's sync-error loop is block triangular with the blocks I kron (A - rho BB'P) and
I kron A - rho L-bar kron I; the second is Hurwitz for every rho > 0 when eig(A) lies in the
closed left half plane (the graph-free argument), so the loop synchronizes exactly when
A - rho BB'P is Hurwitz. For rho >= 1 the Lyapunov identity with P covers it
(thm1.hurwitz_A_rhoBBP); this module decides rho in (0, 1].

The characteristic polynomial p(s, rho) = det(sI - A + rho G), G = BB'P, has coefficients that
are polynomials in rho. By the Routh-Hurwitz criterion (leading coefficient 1) A - rho G is
Hurwitz exactly when every Hurwitz determinant Delta_k(rho), k = 1..n, is positive. Each
Delta_k is computed as a polynomial in rho with ball coefficients, division-free (Berkowitz's
algorithm over polynomials), from the exact A and the enclosed P; its constant term, which
depends on A alone, is replaced by the exact rational value (python-flint over Q), so that a
structural zero at rho = 0 is known to be zero. Writing Delta_k = rho^j q_k with q_k(0) != 0,
positivity on (0, 1] is positivity of q_k on [0, 1], proved by interval evaluation on a
subdivision; a point where some Delta_k < 0 is proved is a rho at which A - rho G is not
Hurwitz (a witness that the loop does not synchronize, for every graph).

rho* = inf{r : A - rho G is Hurwitz for every rho > r} is then enclosed in [lo, hi]: lo the
right end of the rightmost piece proved not Hurwitz, hi the right end of the rightmost piece
not proved Hurwitz (0 and 0 when every piece is proved Hurwitz: the Remark holds for
rho in (0, 1]).

References
----------
.. [1] A. Hurwitz, "Ueber die Bedingungen, unter welchen eine Gleichung nur Wurzeln mit
   negativen reellen Theilen besitzt", Math. Ann. 46 (1895) 273-284.
.. [2] S. J. Berkowitz, "On computing the determinant in small parallel time using a small
   number of processors", Inform. Process. Lett. 18 (1984) 147-150.
"""

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from verify import certify
from verify.numerics import exact_spectrum

__all__ = ["GainBoundary", "berkowitz", "hurwitz_matrix", "gain_hurwitz_determinants",
           "prove_gain_boundary", "float_crossings", "RHO_HI", "MAX_PIECES", "REL_WIDTH"]

#: The interval (0, RHO_HI] decided here; rho >= 1 is thm1.hurwitz_A_rhoBBP's.
RHO_HI = 1.0
#: Pieces of the subdivision at most (the proof gives up, undecided, beyond).
MAX_PIECES = 4000
#: A piece narrower than this (relative to its right end) is not split further.
REL_WIDTH = 1e-12
#: Bits of the ball arithmetic (Hurwitz determinants multiply up to n coefficients).
GAIN_PRECISION = 256


def berkowitz(M, one, zero):
    """The coefficients of det(xI - M), highest degree first, over any commutative ring.

    Division-free (Berkowitz 1984): exact zeros of the entries stay exact zeros, which ball
    arithmetic needs to know a structural zero coefficient.

    Parameters
    ----------
    M : list of lists
        A square matrix of ring elements (arb_poly, fmpq, ...).
    one, zero : ring elements

    Returns
    -------
    list
        n + 1 coefficients, the first ``one``.
    """
    n = len(M)
    vect = [one]
    for r in range(n):
        a = M[r][r]
        row = [M[r][j] for j in range(r)]
        col = [M[i][r] for i in range(r)]
        toeplitz = [one, zero - a]
        v = col
        for _ in range(r):
            toeplitz.append(zero - _dot(row, v, zero))
            v = [_dot(M[i][:r], v, zero) for i in range(r)]
        vect = [_dot([toeplitz[i - j] for j in range(min(i, r) + 1) if i - j < len(toeplitz)],
                     [vect[j] for j in range(min(i, r) + 1) if i - j < len(toeplitz)], zero)
                for i in range(r + 2)]
    return vect


def _dot(u, v, zero):
    total = zero
    for a, b in zip(u, v):
        total = total + a * b
    return total


def _determinant(M, one, zero):
    """det(M) = (-1)^k times the last coefficient of det(xI - M)."""
    k = len(M)
    if k == 0:
        return one
    c = berkowitz(M, one, zero)[-1]
    return c if k % 2 == 0 else zero - c


def hurwitz_matrix(a, zero):
    """The n x n Hurwitz matrix of a_0 s^n + a_1 s^(n-1) + ... + a_n: H_ij = a_(2j - i + 1)
    (0-based), zero outside 0..n."""
    n = len(a) - 1

    def coeff(k):
        return a[k] if 0 <= k <= n else zero
    return [[coeff(2 * j - i + 1) for j in range(n)] for i in range(n)]


def _hurwitz_determinants(a, one, zero):
    H = hurwitz_matrix(a, zero)
    return [_determinant([row[:k] for row in H[:k]], one, zero) for k in range(1, len(a))]


def gain_hurwitz_determinants(A, G):
    """Delta_1..Delta_n of det(sI - A + rho G) as arb_poly in rho.

    Parameters
    ----------
    A : ndarray, shape (n, n)
        Exact float data.
    G : flint.arb_mat, shape (n, n)
        BB'P from the enclosed P.

    Returns
    -------
    list of flint.arb_poly
        Each with its constant coefficient exact (the Hurwitz determinant of A's exact
        characteristic polynomial over Q).
    """
    from flint import arb, arb_poly, fmpq

    A = np.asarray(A, float)
    n = A.shape[0]
    M = [[arb_poly([arb(float(A[i, j])), -G[i, j]]) for j in range(n)] for i in range(n)]
    one, zero = arb_poly([1]), arb_poly([])
    deltas = _hurwitz_determinants(berkowitz(M, one, zero), one, zero)
    Aq = exact_spectrum.rational_matrix(A)
    exact = _hurwitz_determinants(
        berkowitz([[Aq[i, j] for j in range(n)] for i in range(n)], fmpq(1), fmpq(0)),
        fmpq(1), fmpq(0))
    out = []
    for d, e in zip(deltas, exact):
        coeffs = d.coeffs() or [arb(0)]
        c0 = _exact_arb(e)
        if not coeffs[0].overlaps(c0):  # cannot happen: the same determinant at rho = 0
            raise ArithmeticError("the ball Hurwitz determinant at rho = 0 excludes its exact "
                                  "value")
        out.append(arb_poly([c0] + list(coeffs[1:])))
    return out


def _exact_arb(q):
    """An arb equal to the rational q (exact when q is dyadic, as float data give)."""
    from flint import arb

    if q == 0:
        return arb(0)
    return arb(q.p) / arb(q.q)


@dataclass
class GainBoundary:
    """What is proved about rho in (0, RHO_HI].

    Attributes
    ----------
    decided : bool
        rho* enclosed (``rho_star`` [lo, hi]) or proved 0 (``[0, 0]``).
    rho_star : list or None
        [lo, hi] with lo <= rho* <= hi.
    witness_rho : float or None
        A rho (exact float) at which A - rho BB'P is proved not Hurwitz (Delta_k < 0).
    witness_delta : dict or None
        ``k`` and the enclosure of Delta_k(witness_rho).
    reason : str
    pieces : int
    undecided : list
        The pieces [a, b] that neither bound decided (at most a few are kept).
    """

    decided: bool
    rho_star: list | None
    witness_rho: float | None
    witness_delta: dict | None
    reason: str
    pieces: int = 0
    undecided: list = field(default_factory=list)
    orders: list = field(default_factory=list)
    regions: list = field(default_factory=list)

    def hurwitz_set(self):
        """The rho in (0, RHO_HI] proved Hurwitz, as text: '(a, b] U (c, d]'."""
        parts = [f"({a:.10g}, {b:.10g}]" for a, b, kind in self.regions if kind == "hurwitz"]
        return " U ".join(parts) if parts else "no interval"

    def summary(self):
        return {"decided": self.decided, "rho_star_enclosure": self.rho_star,
                "witness_rho": self.witness_rho, "witness_delta": self.witness_delta,
                "reason": self.reason, "pieces": self.pieces,
                "regions": [{"rho": [a, b], "kind": k} for a, b, k in self.regions],
                "undecided_pieces": self.undecided[:5],
                "vanishing_orders_at_0": self.orders,
                "method": "Routh-Hurwitz determinants of det(sI - A + rho BB'P) as "
                          "polynomials in rho with ball coefficients (Berkowitz), exact at "
                          "rho = 0, positivity by interval evaluation on a subdivision of "
                          f"(0, {RHO_HI:g}]"}


def _reduced(poly):
    """(j, q) with poly = rho^j q and q(0) not exactly 0 (j = None for the zero polynomial)."""
    from flint import arb_poly

    coeffs = poly.coeffs()
    j = 0
    while j < len(coeffs) and coeffs[j].is_exact() and coeffs[j].is_zero():
        j += 1
    if j == len(coeffs):
        return None, None
    return j, arb_poly(coeffs[j:])


def _classify(qs, a, b):
    """"hurwitz" when every q_k > 0 on [a, b]; "unstable" when some q_k < 0 on all of it;
    else "split"."""
    from flint import arb

    x = arb((a + b) / 2, (b - a) / 2) if b > a else arb(a)
    x = x.union(arb(a)).union(arb(b))
    values = [q(x) for q in qs]
    if all(v > 0 for v in values):
        return "hurwitz"
    if any(v < 0 for v in values):
        return "unstable"
    return "split"


def _witness(deltas, rho):
    """(k, enclosure) of a Delta_k proved negative at the exact float rho, or None."""
    from flint import arb

    for k, d in enumerate(deltas, start=1):
        v = d(arb(float(rho)))
        if v < 0:
            return {"k": k, "enclosure": [certify.lower_float(v), certify.upper_float(v)]}
    return None


def prove_gain_boundary(A, B, P, rho_hi=RHO_HI, max_pieces=MAX_PIECES, rel_width=REL_WIDTH):
    """Where A - rho BB'P is Hurwitz for rho in (0, rho_hi], proved (module docstring).

    Parameters
    ----------
    A, B : ndarray
        The model (exact floats).
    P : flint.arb_mat
        The enclosure of the stabilizing solution of (arespecial).
    rho_hi : float

    Returns
    -------
    GainBoundary
    """
    with certify.working_precision(GAIN_PRECISION):
        G = certify.ball_matrix(B) * certify.ball_matrix(B).transpose() * P
        deltas = gain_hurwitz_determinants(A, G)
        reduced = [_reduced(d) for d in deltas]
        if any(j is None for j, _ in reduced):
            k = next(i for i, (j, _) in enumerate(reduced, start=1) if j is None)
            return GainBoundary(True, [rho_hi, rho_hi], rho_hi / 2, {"k": k, "enclosure": [0, 0]},
                                f"Delta_{k} vanishes identically in rho: A - rho BB'P is "
                                "never Hurwitz")
        qs = [q for _, q in reduced]
        orders = [j for j, _ in reduced]
        pieces, stack, count = [], [(0.0, float(rho_hi))], 0
        while stack:
            a, b = stack.pop()
            count += 1
            kind = _classify(qs, a, b)
            if kind == "split" and b - a > rel_width * b and count < max_pieces:
                m = (a + b) / 2
                stack.extend([(a, m), (m, b)])
                continue
            pieces.append((a, b, "undecided" if kind == "split" else kind))
        pieces.sort()
        result = _conclude(deltas, pieces, count, orders, rho_hi)
        result.regions = _regions(pieces)
        return result


def _regions(pieces):
    """Consecutive pieces of one kind merged: [(a, b, kind)], in order."""
    out = []
    for a, b, kind in pieces:
        if out and out[-1][2] == kind and out[-1][1] == a:
            out[-1] = (out[-1][0], b, kind)
        else:
            out.append((a, b, kind))
    return out


def _conclude(deltas, pieces, count, orders, rho_hi):
    not_hurwitz = [p for p in pieces if p[2] != "hurwitz"]
    unstable = [p for p in pieces if p[2] == "unstable"]
    undecided = [[a, b] for a, b, k in pieces if k == "undecided"]
    if not not_hurwitz:
        return GainBoundary(True, [0.0, 0.0], None, None,
                            f"every Hurwitz determinant is proved positive on (0, {rho_hi:g}] "
                            f"({count} pieces): A - rho BB'P is Hurwitz for every rho in (0, "
                            f"{rho_hi:g}]", count, [], orders)
    hi = max(b for _, b, _ in not_hurwitz)
    if not unstable:
        return GainBoundary(False, None, None, None,
                            f"{len(undecided)} piece(s) of (0, {rho_hi:g}] are neither proved "
                            f"Hurwitz nor proved unstable (first {undecided[0]}): a Hurwitz "
                            "determinant whose sign the balls cannot decide (near 0 its "
                            "lowest coefficient may be a ball around 0)", count, undecided,
                            orders)
    a, b, _ = max(unstable, key=lambda p: p[1])
    # a witness well inside the unstable range where there is one (half the boundary), else
    # inside the rightmost piece proved unstable
    rho_w, witness = b / 2, _witness(deltas, b / 2)
    if witness is None:
        rho_w = (a + b) / 2 if a > 0 else b / 2
        witness = _witness(deltas, rho_w)
    if witness is None:  # cannot happen: the whole piece is proved negative for some q_k
        return GainBoundary(False, None, None, None, "the witness point was not proved "
                            "unstable", count, undecided, orders)
    return GainBoundary(True, [b, hi], float(rho_w), witness,
                        f"A - rho BB'P is proved not Hurwitz at rho = {rho_w:.6g} (Delta_"
                        f"{witness['k']} in [{witness['enclosure'][0]:.4g}, "
                        f"{witness['enclosure'][1]:.4g}] < 0) and proved Hurwitz on "
                        f"({hi:.10g}, {rho_hi:g}]: rho* in [{b:.10g}, {hi:.10g}]", count,
                        undecided, orders)


def float_crossings(A, B, P):
    """The rho > 0 at which an eigenvalue of A - rho BB'P may cross the imaginary axis, in
    floating point: the finite real positive generalized eigenvalues of the Kronecker-sum
    pencil (A (+) A) - rho (G (+) G), G = BB'P (lambda_i + lambda_j = 0 at a crossing: a pair
    i w, -i w, or a real eigenvalue at 0). A cross-check of the proof, and its fallback."""
    A = np.asarray(A, float)
    n = A.shape[0]
    G = B @ B.T @ P
    eye = np.eye(n)
    ev = sla.eigvals(np.kron(A, eye) + np.kron(eye, A), np.kron(G, eye) + np.kron(eye, G))
    out = sorted({float(e.real) for e in ev if np.isfinite(e) and e.real > 0
                  and abs(e.imag) <= 1e-8 * abs(e)})
    return out
