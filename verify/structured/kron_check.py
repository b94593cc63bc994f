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
from verify.core.tolerances import EPS, EPS_EXTENDED

__all__ = ["GraphMatrix", "ExtendedGraphMatrix", "to_original", "to_schur",
           "original_residual", "block_traces", "inner_length"]

#: L-bar is multiplied as a sparse matrix below this fill.
SPARSE_FILL = 0.1


def inner_length(Lbar):
    """The longest inner product of L-bar's products from either side: the most nonzeros in
    a row or a column (the rounding bounds' inner dimension)."""
    return int(max(np.count_nonzero(Lbar, axis=1).max(), np.count_nonzero(Lbar, axis=0).max()))


class GraphMatrix:
    """L-bar for products from the left and right, sparse when it pays, with |L-bar|."""

    def __init__(self, Lbar):
        k = Lbar.shape[0]
        nnz_rows = np.count_nonzero(Lbar, axis=1)
        self.inner = inner_length(Lbar)
        self.sparse = nnz_rows.sum() < SPARSE_FILL * k * k
        self.L = sp.csr_array(Lbar) if self.sparse else Lbar
        self.absL = np.abs(Lbar)

    def left(self, Z):
        """L-bar Z."""
        return self.L @ Z

    def right(self, Z):
        """Z L-bar^T."""
        return (self.L @ Z.T).T if self.sparse else Z @ self.L.T


class ExtendedGraphMatrix:
    """L-bar's products in numpy longdouble (which neither BLAS nor scipy.sparse has), as
    gathers of each row's nonzeros: O(m k^2) for m the most nonzeros in a row."""

    def __init__(self, Lbar):
        k = Lbar.shape[0]
        m = max(1, int(np.count_nonzero(Lbar, axis=1).max()))
        self.cols = np.zeros((k, m), int)
        self.vals = np.zeros((k, m), np.longdouble)
        for i in range(k):
            c = np.flatnonzero(Lbar[i])
            self.cols[i, :len(c)] = c
            self.vals[i, :len(c)] = Lbar[i, c]
        self.inner = inner_length(Lbar)
        self.absL = np.abs(Lbar)

    def left(self, Z):
        """L-bar Z."""
        out = np.zeros(Z.shape, np.longdouble)
        for j in range(self.cols.shape[1]):
            out += self.vals[:, j, None] * Z[self.cols[:, j]]
        return out

    def right(self, Z):
        """Z L-bar^T."""
        out = np.zeros(Z.shape, np.longdouble)
        for j in range(self.cols.shape[1]):
            out += Z[:, self.cols[:, j]] * self.vals[None, :, j]
        return out


def to_schur(kl, sf, R):
    """Original-coordinate blocks carried into Schur coordinates, the inverse direction of
    ``to_original``: R~_st[p, q] = U^T (sum_{p', q'} conj(V_s[p', p]) R_st[p', q']
    V_t[q', q]) U, with the computed factors (an approximate inverse suffices: it only
    shapes a correction, whose effect the next residual measures).

    Returns
    -------
    dict (s, t) -> ndarray (n_s, n_t, k, k), s <= t, complex where a V_s is
    """
    U = sf.U
    out = {}
    for (s, t), Z in R.items():
        ns, nt, k = Z.shape[0], Z.shape[1], Z.shape[2]
        mix = np.kron(sf.V[s].conj().T, sf.V[t].T)
        mixed = (mix @ Z.reshape(ns * nt, k * k)).reshape(ns, nt, k, k)
        X = np.empty_like(mixed)
        with wide_blas():
            for p in range(ns):
                for q in range(nt):
                    X[p, q] = U.T @ mixed[p, q] @ U
        out[(s, t)] = X
    return out


def to_original(kl, sf, X):
    """The real candidate in the original coordinates from the Schur-coordinate blocks.

    W_st[p, q] = U Re(sum_{p', q'} V_s[p, p'] X_st[p', q'] conj(V_t[q, q'])) U^T, the
    diagonal slices W_ss[p, p] symmetrized. The blocks of ``X`` are released as they are
    carried over.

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
        # the agent change of basis (V_s kron conj(V_t)) on the (p, q) index, one entry
        # pair at a time (a k x k accumulator, not a second copy of the whole block: at
        # N = 5000 a complex block is 3.6 GB)
        mix = np.kron(sf.V[s], np.conj(sf.V[t]))
        W = np.empty((ns, nt, k, k))
        with wide_blas():
            for p in range(ns):
                for q in range(p if s == t else 0, nt):
                    W[p, q] = U @ _mixed(mix[p * nt + q], Z) @ U.T
                    if s == t and q != p:
                        W[q, p] = W[p, q].T
                    elif s == t:
                        # exactly symmetric (fl(a + b) = fl(b + a)): the residual's norm
                        # bound below reads only the upper slices of a symmetric candidate
                        W[p, p] = (W[p, p] + W[p, p].T) / 2
        X[key] = None
        del Z
        out[key] = W
    return out


def _mixed(row, Z):
    """Re(sum_{p', q'} row[p' n_t + q'] Z[p', q']), k x k."""
    nt, k = Z.shape[1], Z.shape[2]
    acc = np.zeros((k, k))
    for idx, c in enumerate(row):
        if c == 0:
            continue
        block = Z[idx // nt, idx % nt]
        if np.iscomplexobj(block):
            acc += np.real(c) * block.real
            if np.imag(c) != 0:
                acc -= np.imag(c) * block.imag
        else:
            acc += np.real(c) * block
    return acc


def _rhs(kl, s, t, p, q, identity, cache, dtype):
    if identity:
        return np.eye(kl.size, dtype=dtype) if s == t and p == q else None
    if (s, t) not in cache:
        cache[(s, t)] = _graph_product(kl.M[s], kl.M[t], dtype)
    return (np.asarray(kl.E[s][p], dtype) @ np.asarray(kl.E[t][q], dtype)) * cache[(s, t)]


def _graph_product(Ms, Mt, dtype):
    """Ms Mt^T in ``dtype``. Integer factors (the unweighted graphs' Pi and L-bar Pi) whose
    products and sums stay below 2^53 multiply exactly in float64, with BLAS; only other
    factors pay for numpy's longdouble product (no BLAS: about 3 s at k = 1000)."""
    if dtype == np.float64:
        return Ms @ Mt.T
    integers = all(np.array_equal(M, np.round(M)) for M in (Ms, Mt))
    if integers and Ms.shape[1] * np.abs(Ms).max() * np.abs(Mt).max() < 2.0**53:
        return np.asarray(Ms @ Mt.T, dtype)
    return np.asarray(Ms, dtype) @ np.asarray(Mt, dtype).T


def _residual_slice(kl, G, W, s, t, p, q, identity, cache, dtype=np.float64):
    k = kl.size
    R = np.zeros((k, k), dtype)
    rhs = _rhs(kl, s, t, p, q, identity, cache, dtype)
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
        # one k x k slice at a time (|Z| of a whole block would be a second copy of it)
        for p in range(Z.shape[0]):
            for q in range(Z.shape[1]):
                absZ = np.abs(Z[p, q])
                out[s][p] += absZ @ v[t][q]
                if s != t:
                    out[t][q] += v[s][p] @ absZ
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


def original_residual(kl, W, identity=False, extended=False, keep=False):
    """An upper bound on ||A W + W A^T + RHS||_2 (RHS = B B^T, or I), rounding included.

    Parameters
    ----------
    kl : KronLoop
    W : dict from ``to_original`` (float64), or of longdouble blocks
    identity : bool
    extended : bool
        Compute the residual in numpy longdouble (unit roundoff ``EPS_EXTENDED``) instead of
        float64: the step that lets iterative refinement go below float64's floor
        (``verify.structured.kron_refine``).
    keep : bool
        Also return the residual's blocks (float64), every entry pair (p, q) of each upper
        block (s, t): the right-hand side of a correction.

    Returns
    -------
    residual : float
    w_norm : float
        An upper bound on ||W||_2 (largest absolute row sum).
    blocks : dict, only with ``keep``
    """
    G = ExtendedGraphMatrix(kl.Lbar) if extended else GraphMatrix(kl.Lbar)
    dtype, unit = (np.longdouble, EPS_EXTENDED) if extended else (np.float64, EPS)
    # every product in the residual's precision (a float64 block times a coefficient would
    # round at eps, outside the rounding bound below)
    W = {key: np.asarray(Z, dtype) for key, Z in W.items()}
    k, dims = kl.size, kl.dims()
    rows = [np.zeros((d, k)) for d in dims]
    cache, kept = {}, {}
    for (s, t), Z in W.items():
        if keep:
            kept[(s, t)] = np.zeros(Z.shape)
        for p in range(Z.shape[0]):
            for q in range(p if s == t else 0, Z.shape[1]):
                R = _residual_slice(kl, G, W, s, t, p, q, identity, cache, dtype)
                absR = np.asarray(np.abs(R), float)
                rows[s][p] += absR.sum(axis=1)
                if s != t or q != p:
                    rows[t][q] += absR.sum(axis=0)
                if keep:
                    kept[(s, t)][p, q] = R
                    if s == t and q != p:
                        kept[(s, t)][q, p] = kept[(s, t)][p, q].T
    ones = [np.ones((d, k)) for d in dims]
    W = {key: np.asarray(Z, float) for key, Z in W.items()}
    w_rows = _abs_times(kl, W, ones)
    rhs_rows, rhs_inner = _rhs_rows(kl, identity)
    inner = G.inner + sum(dims) + 2
    spread = [a + b + c for a, b, c in zip(_abs_A_times(kl, G, w_rows),
                                           _abs_times(kl, W, _abs_AT_ones(kl, G)), rhs_rows)]
    rounding = 1.01 * inner * unit * max(x.max() for x in spread)
    if rhs_inner:
        rounding += 1.01 * (rhs_inner + 2) * unit * max(x.max() for x in rhs_rows)
    # the row sums, accumulated in float64, carry their own rounding (relative k eps)
    r = max(x.max() for x in rows) * (1 + 2 * (k * sum(dims) + 2) * EPS)
    w_norm = float(max(x.max() for x in w_rows))
    return (float(r + rounding), w_norm) + ((kept,) if keep else ())


def block_traces(W):
    """K_ij = tr(W_ij) of the x-bar block: the pairwise and stacked norms' raw material."""
    Z = W[(0, 0)]
    return sum(Z[p, p] for p in range(Z.shape[0]))

