"""The structured Gramian checked where the data live: in the original coordinates.

``verify.structured.kron`` solves the Lyapunov equation in Schur coordinates. The candidate it
gives is carried back, W = Re[(U kron V_s) W~ (U kron V_t)^H] block by block (any matrix is a valid
candidate: the transformation needs no error analysis), and its residual
A W + W A^T + B B^T is computed in the original coordinates, where A = I kron F + gamma
L-bar kron I has agent-sized F and a sparse L-bar (a row of L-bar has the in-neighbours of its
node and of node N). The inner products are short, so the rounding bound
gamma_K (|A| |W| + |W| |A|^T + |B B^T|) is tight; its row sums come from matrix-vector
products. The residual is symmetric, so its 2-norm is at most its largest absolute row sum.
Nothing of the Schur forms' own errors enters: they only make the candidate less accurate,
which the residual shows.
"""

import numpy as np
import scipy.sparse as sp

from verify.structured.kron import block_slice
from verify.core.threads import wide_blas
from verify.core.tolerances import EPS

__all__ = ["GraphMatrix", "to_original", "original_residual", "block_traces"]

#: L-bar is multiplied as a sparse matrix below this fill.
SPARSE_FILL = 0.1


class GraphMatrix:
    """L-bar for products from the left and right, sparse when it pays, with |L-bar|."""

    def __init__(self, Lbar):
        k = Lbar.shape[0]
        nnz_rows = np.count_nonzero(Lbar, axis=1)
        self.inner = int(max(nnz_rows.max(), np.count_nonzero(Lbar, axis=0).max()))
        self.sparse = nnz_rows.sum() < SPARSE_FILL * k * k
        self.L = sp.csr_array(Lbar) if self.sparse else Lbar
        self.absL = np.abs(Lbar)

    def left(self, Z):
        """L-bar Z."""
        return self.L @ Z

    def right(self, Z):
        """Z L-bar^T."""
        return (self.L @ Z.T).T if self.sparse else Z @ self.L.T


def to_original(kl, sf, X):
    """The real candidate in the original coordinates from the Schur-coordinate blocks.

    W_st[p, q] = U Re(sum_{p', q'} V_s[p, p'] X_st[p', q'] conj(V_t[q, q'])) U^T. The blocks
    of ``X`` are released as they are carried over.

    Returns
    -------
    dict (s, t) -> ndarray (n_s, n_t, k, k) float, s <= t
    """
    U = sf.U
    out = {}
    for key in sorted(X):
        s, t = key
        Z = X[key]
        ns, nt, k = Z.shape[0], Z.shape[1], Z.shape[2]
        # the agent change of basis for every entry pair at once: (V_s kron conj(V_t)) on
        # the (p, q) index, one product over the flattened graph blocks
        mix = np.kron(sf.V[s], np.conj(sf.V[t]))
        flat = Z.reshape(ns * nt, k * k)
        mixed = (mix @ flat).real if np.iscomplexobj(mix) or np.iscomplexobj(flat) \
            else mix @ flat
        mixed = mixed.reshape(ns, nt, k, k)
        X[key] = None
        del Z, flat
        W = np.empty((ns, nt, k, k))
        with wide_blas():
            for p in range(ns):
                for q in range(p if s == t else 0, nt):
                    W[p, q] = U @ mixed[p, q] @ U.T
                    if s == t and q != p:
                        W[q, p] = W[p, q].T
        out[key] = W
    return out


def _rhs(kl, s, t, p, q, identity, cache):
    if identity:
        return np.eye(kl.size) if s == t and p == q else None
    if (s, t) not in cache:
        cache[(s, t)] = kl.M[s] @ kl.M[t].T
    return (kl.E[s][p] @ kl.E[t][q]) * cache[(s, t)]


def _residual_slice(kl, G, W, s, t, p, q, identity, cache):
    k = kl.size
    R = np.zeros((k, k))
    rhs = _rhs(kl, s, t, p, q, identity, cache)
    if rhs is not None:
        R += rhs
    for (a, b), F in kl.F.items():
        # (A W)_st = sum_b A_sb W_bt and (W A^T)_st = sum_b W_sb A_tb^T, agent parts
        if a == s:
            for pp in range(F.shape[1]):
                if F[p, pp] != 0:
                    R += F[p, pp] * block_slice(W, b, t, pp, q)
        if a == t:
            for qq in range(F.shape[1]):
                if F[q, qq] != 0:
                    R += F[q, qq] * block_slice(W, s, b, p, qq)
    if kl.gamma[s] != 0:
        R += kl.gamma[s] * G.left(W[(s, t)][p, q])
    if kl.gamma[t] != 0:
        R += kl.gamma[t] * G.right(W[(s, t)][p, q])
    return R


def _abs_A_times(kl, G, v):
    """|A| v, v per type (n_s, k) nonnegative, |A| <= I kron |F| + |gamma| |L-bar| kron I."""
    out = []
    for s in range(kl.types):
        o = np.zeros_like(v[s])
        for (a, b), F in kl.F.items():
            if a == s:
                o += np.abs(F) @ v[b]
        o += abs(kl.gamma[s]) * v[s] @ G.absL.T
        out.append(o)
    return out


def _abs_AT_ones(kl, G):
    """|A|^T 1 per type (the column sums of the same bound)."""
    col = G.absL.sum(axis=0)
    out = []
    for s in range(kl.types):
        c = abs(kl.gamma[s]) * np.tile(col, (kl.dims()[s], 1))
        for (a, b), F in kl.F.items():
            if b == s:
                c += np.abs(F).sum(axis=0)[:, None]
        out.append(c)
    return out


def _abs_times(kl, blocks, v):
    """|W| v for the symmetric W with upper blocks ``blocks``, v per type (n_t, k)."""
    out = [np.zeros((d, kl.size)) for d in kl.dims()]
    for (s, t), Z in blocks.items():
        absZ = np.abs(Z)
        out[s] += np.einsum("pqab,qb->pa", absZ, v[t])
        if s != t:
            out[t] += np.einsum("pqab,pa->qb", absZ, v[s])
    return out


def _rhs_rows(kl, identity):
    """Row sums of |M_s| |M_t|^T kron |E_s| |E_t|^T over t (they bound |B B^T| 1 and, times
    gamma_(N+m), the rounding of computing B B^T), and that inner dimension N + m."""
    k, dims = kl.size, kl.dims()
    if identity:
        return [np.ones((d, k)) for d in dims], 0
    out = [np.zeros((d, k)) for d in dims]
    absM = [np.abs(M) for M in kl.M]
    for s in range(kl.types):
        for t in range(kl.types):
            rows = absM[s] @ (absM[t].T @ np.ones(k))
            e = np.abs(kl.E[s]) @ (np.abs(kl.E[t]).T @ np.ones(dims[t]))
            out[s] += np.outer(e, rows)
    return out, kl.M[0].shape[1] + kl.E[0].shape[1]


def original_residual(kl, W, identity=False):
    """An upper bound on ||A W + W A^T + RHS||_2 (RHS = B B^T, or I), rounding included.

    Parameters
    ----------
    kl : KronLoop
    W : dict from ``to_original``
    identity : bool

    Returns
    -------
    residual : float
    w_norm : float
        An upper bound on ||W||_2 (largest absolute row sum).
    """
    G = GraphMatrix(kl.Lbar)
    k, dims = kl.size, kl.dims()
    rows = [np.zeros((d, k)) for d in dims]
    cache = {}
    for (s, t), Z in W.items():
        for p in range(Z.shape[0]):
            for q in range(p if s == t else 0, Z.shape[1]):
                absR = np.abs(_residual_slice(kl, G, W, s, t, p, q, identity, cache))
                rows[s][p] += absR.sum(axis=1)
                if s != t or q != p:
                    rows[t][q] += absR.sum(axis=0)
    ones = [np.ones((d, k)) for d in dims]
    w_rows = _abs_times(kl, W, ones)
    rhs_rows, rhs_inner = _rhs_rows(kl, identity)
    inner = G.inner + sum(dims) + 2
    spread = [a + b + c for a, b, c in zip(_abs_A_times(kl, G, w_rows),
                                           _abs_times(kl, W, _abs_AT_ones(kl, G)), rhs_rows)]
    rounding = 1.01 * inner * EPS * max(x.max() for x in spread)
    if rhs_inner:
        rounding += 1.01 * (rhs_inner + 2) * EPS * max(x.max() for x in rhs_rows)
    r = max(x.max() for x in rows)
    return float(r + rounding), float(max(x.max() for x in w_rows))


def block_traces(W):
    """K_ij = tr(W_ij) of the x-bar block: the pairwise and stacked norms' raw material."""
    Z = W[(0, 0)]
    return sum(Z[p, p] for p in range(Z.shape[0]))

