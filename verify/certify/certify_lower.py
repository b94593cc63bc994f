"""A lower bound on ||T_{w x-bar}||_H2 that holds for every rho and every protocol, proved.

When im E is not in im B, part of the disturbance enters directions that no input moves
directly. Split the state orthogonally, x = V eta + W z with im W = im B and im V its
orthogonal complement (rational bases of the stored B): then |x|^2 = eta'M eta + z'N z with
M = V'V, N = W'W, and every trajectory of x' = A x + B u, whatever u does, gives a
trajectory of

    eta' = F eta + G z,   F = M^-1 V'A V,   G = M^-1 V'A W,

with z(t) a free input (u acts on z only). For any symmetric X with
R(X) = F'X + XF - X G N^-1 G'X + M >= 0, completing the square gives
eta'M eta + z'N z + d/dt (eta'X eta) >= |N^-1/2 (N z + G'X eta)|^2 >= 0, so every
trajectory with x(t) -> 0 has integral of |x|^2 >= eta(0)' X eta(0).

Each x-bar_i = x_i - x_N of the network obeys the agent's equation with the input
u_i - u_N, whatever the protocol; an impulse on w_i (i < N) starts x-bar_i at E e_k, one on
w_N starts every x-bar_i at -E e_k. Summing over the impulses:

    ||T_{w x-bar}||_H2^2 >= 2 (N - 1) q,   ||T_{w (x_i - x_j)}||_H2^2 >= 2 q,
    q = tr(E'V M^-1 X M^-1 V'E),

for every rho, every delta, every protocol of the form (protoco1): the H2 norm cannot tend
to 0. X is (1 - eta) times the stabilizing solution of the LQ Riccati equation R(X) = 0
(then R(X) = eta M + eta (1 - eta) X G N^-1 G'X > 0), or a small multiple of M^-1 where that
equation has none; R(X) >= 0 and q > 0 are proved in ball arithmetic on the exact data.

References
----------
.. [1] A. Saberi, Z. Lin, A. A. Stoorvogel, "H2 and H-infinity almost disturbance decoupling
   problem with internal stability", Int. J. Robust Nonlinear Control 6 (1996) 789-803 (the
   necessity of im E in im B, which this bound makes quantitative).
"""

import numpy as np
import scipy.linalg as sla

from verify import certify
from verify.numerics import exact_spectrum

__all__ = ["h2_lower_bound", "SHRINK"]

#: X = (1 - SHRINK) X_+: strictly inside the Riccati inequality's set.
SHRINK = 1e-3


def _rational_bases(B):
    """(V, W) as fmpq_mat: columns spanning (im B)-perp and im B, or None when im B is the
    whole space or 0."""
    from flint import fmpq_mat

    Bq = exact_spectrum.rational_matrix(B)
    n = Bq.nrows()
    echelon, r = Bq.transpose().rref()
    if r in (0, n):
        return None
    W = fmpq_mat([[echelon[k, i] for k in range(r)] for i in range(n)])
    # (im B)-perp = null(B'): from the rref of B' (r x n), free columns give the basis
    pivots, row = [], 0
    for j in range(n):
        if row < r and echelon[row, j] != 0:
            pivots.append(j)
            row += 1
    free = [j for j in range(n) if j not in pivots]
    cols = []
    for f in free:
        v = [0] * n
        v[f] = 1
        for k, p in enumerate(pivots):
            v[p] = -echelon[k, f]
        cols.append(v)
    V = fmpq_mat([[cols[c][i] for c in range(len(cols))] for i in range(n)])
    return V, W


def _to_float(Mq):
    return np.array([[float(Mq[i, j].p) / float(Mq[i, j].q) for j in range(Mq.ncols())]
                     for i in range(Mq.nrows())])


def h2_lower_bound(model, N, shrink=SHRINK):
    """The proved lower bound of the module docstring, or None when im E is in im B as stored
    (or B is 0 or of full row rank: nothing to bound).

    Parameters
    ----------
    model : AgentModel
    N : int
        The number of agents.
    shrink : float
        X = (1 - shrink) X_+ (a negative shrink, X beyond X_+, is a negative control: R(X) is
        then indefinite and nothing is proved).

    Returns
    -------
    dict or None
        ``value`` (a float <= the bound on ||T_{w x-bar}||_H2), ``pair`` (for x_i - x_j),
        ``proved`` (bool), ``reason``, ``q``.
    """
    from flint import arb, arb_mat

    bases = _rational_bases(model.B)
    if bases is None:
        return None
    V, W = bases
    Aq, Eq = exact_spectrum.rational_matrix(model.A), exact_spectrum.rational_matrix(model.E)
    M, Nw = V.transpose() * V, W.transpose() * W
    Minv = M.inv()
    F = Minv * V.transpose() * Aq * V
    G = Minv * V.transpose() * Aq * W
    eta0 = Minv * V.transpose() * Eq               # eta(0) of the impulses (columns)
    if all(x == 0 for x in eta0.entries()):
        return None                                 # E in im B: no bound from here
    X = _candidate(_to_float(F), _to_float(G), _to_float(M), _to_float(Nw), shrink)
    with certify.working_precision():
        Fb, Gb, Mb = arb_mat(F), arb_mat(G), arb_mat(M)
        Nib = arb_mat(Nw.inv())
        Xb = certify.ball_matrix(X)
        R = Fb.transpose() * Xb + Xb * Fb - Xb * Gb * Nib * Gb.transpose() * Xb + Mb
        riccati = certify.positive_definite(R)
        E0 = arb_mat(eta0)
        Qm = E0.transpose() * Xb * E0
        q = arb(0)
        for i in range(Qm.nrows()):
            q += Qm[i, i]
        proved = bool(riccati.holds) and q > 0
        value = certify.lower_float((2 * (N - 1) * q).sqrt()) if q > 0 else 0.0
        pair = certify.lower_float((2 * q).sqrt()) if q > 0 else 0.0
    reason = (f"E has a part outside im B; with x = V eta + W z (im W = im B, exact bases), "
              f"every trajectory has int |x|^2 >= eta(0)'X eta(0) for X with R(X) >= 0 "
              f"({'proved: ' if riccati.holds else 'not proved: '}{riccati.reason}"
              f"), so ||T_{{w x-bar}}||_H2 >= sqrt(2 (N - 1) q) = {value:.6g} and every pair "
              f">= sqrt(2 q) = {pair:.6g} (q = tr(E'V M^-1 X M^-1 V'E)), whatever rho and the "
              "protocol")
    return {"value": value, "pair": pair, "proved": proved, "reason": reason,
            "q_lower": certify.lower_float(q) if q > 0 else 0.0}


def _candidate(F, G, M, Nw, shrink):
    """(1 - SHRINK) X_+ for the LQ equation F'X + XF - X G Nw^-1 G'X + M = 0, or, where scipy
    finds no stabilizing solution, eps M-ish: eps I with eps small enough for R > 0."""
    try:
        Xp = sla.solve_continuous_are(F, G, M, Nw)
        if np.isfinite(Xp).all():
            return (1 - shrink) * (Xp + Xp.T) / 2
    except (np.linalg.LinAlgError, ValueError):
        pass   # no stabilizing solution in float: the trivial certificate below
    lam = float(np.linalg.eigvalsh(M)[0])
    size = (float(np.linalg.norm(F + F.T, 2))
            + float(np.linalg.norm(G @ np.linalg.solve(Nw, G.T), 2)))
    eps = 0.5 * lam / max(size, 1.0)
    return eps * np.eye(F.shape[0])
