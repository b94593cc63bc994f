"""Kronecker-structured sync-error loops: Gramians that scale to thousands of agents.

In the proof's coordinates both protocols' sync-error loops are cascades of state *types*,
each an agent-sized state stacked over the N - 1 graph indices (graph-major: index a n_s + p):

    Protocol 1: x-bar <- e                (newsystem2, newsystem22)
    Protocol 2: x-bar <- e <- e-bar       (newsystem3)

with state matrix, input and output

    A_st = I kron F_st + [s = t] gamma_s (L-bar kron I),   F_st = 0 unless s <= t,
    B_s  = M_s kron E_s,   C = the x-bar type.

Only e is coupled through the graph (gamma = -rho); x-bar and e-bar are driven agent by agent.
With L-bar = U T U^T (real Schur, T quasi-triangular) and F_ss = V_s S_s V_s^H (real Schur
when F_ss has real eigenvalues only, complex otherwise), every block of the Lyapunov
equation A W + W A^H + B B^H = 0 becomes, entry pair (p, q) of the agent Schur bases at a
time, one graph-sized triangular equation (``verify.structured.kron_solve``). Work and memory:
O(N^3) and O(N^2) per entry pair, against O((k N)^3) and O((k N)^2) for a dense solve of the
k N-state loop; no eigen-decomposition of the (possibly defective) L-bar or agent blocks.

The computed Gramian lives in Schur coordinates; ``verify.structured.kron_check`` carries it back
and checks it in the original coordinates, and ``verify.structured.kron_norms`` builds the H2
bounds and the Hurwitz certificate on that.
"""

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
from scipy.linalg import blas

from verify.structured.kron_solve import elementary_solve

__all__ = ["KronLoop", "SchurForm", "kron_loop", "graph_schur", "schur_form", "gramian",
           "block_slice"]


@dataclass(frozen=True)
class KronLoop:
    """A cascade of state types (see module docstring).

    Attributes
    ----------
    F : dict
        (s, t) -> ndarray (n_s, n_t), s <= t: the agent blocks (diagonal always present).
    gamma : tuple of float
        Graph coupling of each type (0: not coupled).
    M : tuple of ndarray (N-1, N)
        Graph factor of each type's input.
    E : tuple of ndarray (n_s, m)
        Agent factor of each type's input.
    Lbar : ndarray (N-1, N-1)
    names : tuple of str
    """

    F: dict
    gamma: tuple
    M: tuple
    E: tuple
    Lbar: np.ndarray
    names: tuple

    @property
    def types(self):
        return len(self.gamma)

    @property
    def size(self):
        return self.Lbar.shape[0]

    def dims(self):
        return [self.F[(s, s)].shape[0] for s in range(self.types)]

    def tail(self):
        """The cascade without its first type (its output: the old type 1)."""
        F = {(s - 1, t - 1): X for (s, t), X in self.F.items() if s >= 1}
        return KronLoop(F, self.gamma[1:], self.M[1:], self.E[1:], self.Lbar, self.names[1:])

    def dense(self):
        """(A, B, C) of the same loop as dense arrays, type-major (for the tests)."""
        k, dims = self.size, self.dims()
        offsets = np.concatenate([[0], np.cumsum([k * d for d in dims])])
        A = np.zeros((offsets[-1],) * 2)
        for (s, t), F in self.F.items():
            block = np.kron(np.eye(k), F)
            if s == t and self.gamma[s] != 0:
                block = block + self.gamma[s] * np.kron(self.Lbar, np.eye(dims[s]))
            A[offsets[s]:offsets[s + 1], offsets[t]:offsets[t + 1]] = block
        B = np.vstack([np.kron(M, E) for M, E in zip(self.M, self.E)])
        C = np.eye(offsets[-1])[:offsets[1]]
        return A, B, C


def kron_loop(protocol, model, graph, rho, P, delta=None, Q=None):
    """The cascade of Protocol 1 (``"full"``) or 2 (``"partial"``) in the proof's coordinates,
    built without the dense (k N)-state matrices of ``verify.systems.protocols``.

    Protocol 2's proof realization orders (x-bar, e-bar, e); here the types run (x-bar, e,
    e-bar) so that the cascade is upper triangular. Protocol 1 uses only A, B, E (C := I).
    """
    A, B, E = model.A, model.B, model.E
    Lbar = np.asarray(graph.reduced_laplacian(), float)
    Pi = np.asarray(graph.pi(), float)
    Fb = rho * B @ B.T @ P
    F = {(0, 0): A - Fb, (0, 1): Fb, (1, 1): A}
    if protocol == "full":
        return KronLoop(F, (0.0, -rho), (Pi, Pi), (E, E), Lbar, ("x-bar", "e"))
    K = Q @ model.C.T @ model.C / delta**2
    F[(1, 2)] = rho * np.eye(A.shape[0])
    F[(2, 2)] = A - K
    return KronLoop(F, (0.0, -rho, 0.0), (Pi, Pi, Lbar @ Pi), (E, E, E), Lbar,
                    ("x-bar", "e", "e-bar"))


@dataclass(frozen=True)
class SchurForm:
    """Schur coordinates of a KronLoop: L-bar ~ U T U^T, F_ss ~ V_s S_s V_s^H.

    Attributes
    ----------
    U, T : ndarray (k, k) float (T upper quasi-triangular, real Schur form)
    V, S : tuple of ndarray (n_s, n_s), float when F_ss has real eigenvalues, else complex
    F : dict (s, t) -> V_s^H F_st V_t for s < t
    G : tuple of ndarray (k, N): U^T M_s
    H : tuple of ndarray (n_s, m): V_s^H E_s
    """

    U: np.ndarray
    T: np.ndarray
    V: tuple
    S: tuple
    F: dict
    G: tuple
    H: tuple
    _products: dict = field(default_factory=dict, repr=False, compare=False)

    def tail(self):
        """The Schur coordinates of ``KronLoop.tail``."""
        F = {(s - 1, t - 1): X for (s, t), X in self.F.items() if s >= 1}
        return SchurForm(self.U, self.T, self.V[1:], self.S[1:], F, self.G[1:], self.H[1:])

    def graph_rhs(self, s, t):
        """G_s G_t^T (k x k), computed once per pair of types."""
        if (s, t) not in self._products:
            self._products[(s, t)] = self.G[s] @ self.G[t].T
        return self._products[(s, t)]


def _agent_schur(X):
    """(S, V): real Schur when it is triangular (real eigenvalues), else complex."""
    T, Z = sla.schur(np.asarray(X, float), output="real")
    if not np.any(np.diag(T, -1)):
        return T, Z
    return sla.rsf2csf(T, Z)


def graph_schur(Lbar):
    """(T, U): the real Schur form L-bar = U T U^T (shared by every loop on one graph)."""
    return sla.schur(np.asarray(Lbar, float), output="real")


def schur_form(kl, graph=None):
    """The Schur coordinates of ``kl``; ``graph`` is a ``graph_schur`` already computed."""
    T, U = graph if graph is not None else graph_schur(kl.Lbar)
    V, S = [], []
    for s in range(kl.types):
        Ss, Vs = _agent_schur(kl.F[(s, s)])
        V.append(Vs)
        S.append(Ss)
    F = {(s, t): V[s].conj().T @ X @ V[t] for (s, t), X in kl.F.items() if s < t}
    G = tuple(U.T @ M for M in kl.M)
    H = tuple(V[s].conj().T @ kl.E[s] for s in range(kl.types))
    return SchurForm(U, T, tuple(V), tuple(S), F, G, H)


def _rhs_slice(sf, s, t, p, q, identity, rhs=None):
    """Entry pair (p, q) of block (s, t) of the right-hand side (B~ B~^H, I, or the given
    Schur-coordinate blocks ``rhs``), k x k."""
    if rhs is not None:
        return rhs[(s, t)][p, q]
    if identity:
        return np.eye(sf.T.shape[0]) if s == t and p == q else None
    return (sf.H[s][p] @ sf.H[t][q].conj()) * sf.graph_rhs(s, t)


def block_slice(X, s, t, p, q):
    """Entry pair (p, q) of W_st from the stored upper blocks (W_ts = W_st^H), in Schur or
    original coordinates alike."""
    if s <= t:
        return X[(s, t)][p, q]
    return X[(t, s)][q, p].conj().T


def _axpy(out, coefficient, Z):
    """out += coefficient Z in place (BLAS axpy when the layouts allow, no temporary)."""
    if coefficient == 0:
        return
    if Z.dtype == out.dtype and Z.flags.c_contiguous and (
            out.dtype == np.complex128 or np.isreal(coefficient)):
        axpy = blas.zaxpy if out.dtype == np.complex128 else blas.daxpy
        coefficient = coefficient if out.dtype == np.complex128 else float(np.real(coefficient))
        axpy(Z.ravel(), out.ravel(), a=coefficient)
    else:
        out += coefficient * Z


def _coupling_slice(sf, X, s, t, p, q, out):
    """out += entry (p, q) of sum_{s' > s} F_ss' W_s't + sum_{t' > t} W_st' F_tt'^H."""
    for (a, b), Fh in sf.F.items():
        if a == s:
            for pp in range(Fh.shape[1]):
                _axpy(out, Fh[p, pp], block_slice(X, b, t, pp, q))
        if a == t:
            for qq in range(Fh.shape[1]):
                _axpy(out, np.conj(Fh[q, qq]), block_slice(X, s, b, p, qq))


def _known_terms(sf, X, Z, s, t, p, q, identity, rhs=None):
    """Everything of entry (p, q) of block (s, t) of the equation but the elementary operator:
    the right-hand side, the couplings to other types and the agent Schur factors'
    off-diagonal entries (the entries solved before (p, q))."""
    Ss, St = sf.S[s], sf.S[t]
    k = sf.T.shape[0]
    given = _rhs_slice(sf, s, t, p, q, identity, rhs)
    out = np.zeros((k, k), Z.dtype)
    if given is not None:
        out += given
    _coupling_slice(sf, X, s, t, p, q, out)
    for pp in range(p + 1, Ss.shape[0]):
        _axpy(out, Ss[p, pp], Z[pp, q])
    for qq in range(q + 1, St.shape[0]):
        _axpy(out, np.conj(St[q, qq]), Z[p, qq])
    return out


def _block_dtype(sf, X, s, t, rhs=None):
    """Real unless a complex agent Schur form, right-hand side or coupled block enters (s, t)."""
    parts = [sf.S[s], sf.S[t], sf.H[s], sf.H[t]]
    if rhs is not None:
        parts.append(rhs[(s, t)])
    for (a, b), Fh in sf.F.items():
        if a == s:
            parts += [Fh, X[(min(b, t), max(b, t))]]
        if a == t:
            parts += [Fh, X[(s, b)]]
    return np.result_type(*parts)


def gramian(kl, sf, identity=False, rhs=None):
    """The Gramian in Schur coordinates, block by block.

    Solves A~ W + W A~^H + B~ B~^H = 0 (or ... + I = 0 with ``identity``, or ... + R~ = 0
    with ``rhs`` = R~, Hermitian, in the layout returned here: the correction step of
    ``verify.structured.kron_refine``), A~ the loop in the Schur coordinates of ``sf``.

    Returns
    -------
    dict
        (s, t) -> ndarray (n_s, n_t, k, k) for s <= t (complex when an agent Schur form is):
        entry [p, q] is the k x k graph block of agent Schur entries p, q.
    """
    X = {}
    T = sf.T
    k = T.shape[0]
    for s in reversed(range(kl.types)):
        for t in reversed(range(s, kl.types)):
            Ss, St = sf.S[s], sf.S[t]
            ns, nt = Ss.shape[0], St.shape[0]
            dtype = _block_dtype(sf, X, s, t, rhs)
            Z = np.zeros((ns, nt, k, k), dtype)
            for p in reversed(range(ns)):
                for q in reversed(range(p if s == t else 0, nt)):
                    R = _known_terms(sf, X, Z, s, t, p, q, identity, rhs)
                    np.negative(R, out=R)
                    Z[p, q] = elementary_solve(T, Ss[p, p], kl.gamma[s], St[q, q],
                                               kl.gamma[t], R)
                    if s == t and q != p:
                        Z[q, p] = Z[p, q].conj().T
            X[(s, t)] = Z
    return X
