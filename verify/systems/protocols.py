"""The paper's two protocols in closed loop, as N-agent and as sync-error realizations.

Protocol 1 (pscp1, full-state coupling, C := I whatever the model's C):
    chi_i' = A chi_i + B u_i + rho zeta_i - rho zeta-hat_i,   u_i = -rho B'P chi_i,
    zeta_i = sum_j l_ij x_j,  zeta-hat_i = sum_j l_ij chi_j.
Protocol 2 (pscp3, partial-state coupling):
    xhat_i' = A xhat_i - rho BB'P zeta-hat_i + delta^-2 Q C'(zeta_i - C xhat_i),
    chi_i'  = A chi_i + B u_i + rho xhat_i - rho zeta-hat_i,   u_i = -rho B'P chi_i,
    zeta_i = sum_j l_ij C x_j.

The N-agent realization stacks agent-major blocks (x_1, ..., x_N), then the protocol states.
The sync-error realization is the image under R = I_k kron (Pi kron I_n), where
Pi = [I, -1]: since L 1 = 0, Pi L = L-bar Pi, so R A_net = A_red R and R B_net = B_red. Its
output is the stacked x-bar = (x_i - x_N), i < N; the pairwise x_i - x_j are rows of it.
The N-agent loop is marginally stable (the sync subspace), so norms are computed on the
sync-error realization only.
"""

from dataclasses import dataclass

import numpy as np

from verify.core.errors import InputError

__all__ = ["Realization", "ClosedLoop", "protocol1", "protocol2", "closed_loop",
           "pairwise_selector", "pairs"]


@dataclass(frozen=True)
class Realization:
    """x' = A x + B w, y = C x (D = 0), with named state blocks."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    blocks: tuple

    @property
    def order(self):
        return self.A.shape[0]

    def transfer(self, s):
        """G(s) = C (sI - A)^-1 B at one complex s."""
        return self.C @ np.linalg.solve(s * np.eye(self.order) - self.A, self.B)


@dataclass(frozen=True)
class ClosedLoop:
    """One protocol, model, graph, rho (and delta) in closed loop.

    Attributes
    ----------
    protocol : {"full", "partial"}
    network : Realization
        States (x, chi) or (x, xhat, chi), each N n; input w (N w); output x-bar.
    sync_error : Realization
        States (x-bar, chi-bar) or (x-bar, x-tilde, chi-bar), each (N-1) n; output x-bar.
    reduction : ndarray
        R with R A_net = A_red R.
    n, N : int
        Agent order and number of agents.
    proof : Realization
        The proof's coordinates, block triangular: (x-bar, e) with e = x-bar - chi-bar
        (newsystem2, newsystem22) or (x-bar, e-bar, e) with e-bar = (L-bar kron I) x-bar -
        x-tilde (newsystem3). Same transfer matrix, and far better conditioned for Protocol 2
        (the observer's delta^-2 gain sits in one diagonal block).
    to_proof : ndarray
        T with T A_red = A_proof T (integer blocks and L-bar).
    """

    protocol: str
    model: object
    graph: object
    rho: float
    delta: float | None
    P: np.ndarray
    Q: np.ndarray | None
    network: Realization
    sync_error: Realization
    reduction: np.ndarray
    n: int
    N: int
    proof: Realization = None
    to_proof: np.ndarray = None

    @property
    def X(self):
        """X = B^+ E, the minimum-norm X with E = B X when im E is in im B."""
        return np.linalg.pinv(self.model.B) @ self.model.E


def _check_rho(rho):
    if not (isinstance(rho, (int, float)) and np.isfinite(rho) and rho > 0):
        raise InputError("rho", f"expected a finite number > 0, got {rho!r}")


def _common(model, graph):
    L = graph.laplacian()
    Lbar = graph.reduced_laplacian()
    Pi = graph.pi()
    return np.asarray(L, float), np.asarray(Lbar, float), np.asarray(Pi, float)


def _output_xbar(k, N, n):
    """C selecting the x-bar block (the first of k blocks of size (N-1) n)."""
    size = (N - 1) * n
    return np.hstack([np.eye(size)] + [np.zeros((size, size))] * (k - 1))


def protocol1(model, graph, rho, P):
    """Protocol 1 in closed loop with C := I.

    Parameters
    ----------
    model : AgentModel
    graph : Graph
    rho : float
    P : ndarray, shape (n, n)
        The solution of (arespecial).

    Returns
    -------
    ClosedLoop
    """
    _check_rho(rho)
    A, B, E = model.A, model.B, model.E
    n, N = A.shape[0], graph.N
    L, Lbar, Pi = _common(model, graph)
    F = rho * B @ B.T @ P
    In, IN, Ir = np.eye(n), np.eye(N), np.eye(N - 1)

    def loop(Lap, I_k, Bw):
        Ax = np.block([[np.kron(I_k, A), -np.kron(I_k, F)],
                       [rho * np.kron(Lap, In), np.kron(I_k, A - F) - rho * np.kron(Lap, In)]])
        Bx = np.vstack([Bw, np.zeros_like(Bw)])
        return Ax, Bx

    A_net, B_net = loop(L, IN, np.kron(IN, E))
    A_red, B_red = loop(Lbar, Ir, np.kron(Pi, E))
    R = np.kron(np.eye(2), np.kron(Pi, In))
    C_red = _output_xbar(2, N, n)
    C_net = C_red @ R
    # (newsystem2), (newsystem22): x-bar and e = x-bar - chi-bar
    Ik = np.eye((N - 1) * n)
    Zk = np.zeros_like(Ik)
    T = np.block([[Ik, Zk], [Ik, -Ik]])
    A_proof = np.block([[np.kron(Ir, A - F), np.kron(Ir, F)],
                        [Zk, np.kron(Ir, A) - rho * np.kron(Lbar, In)]])
    B_proof = np.vstack([np.kron(Pi, E), np.kron(Pi, E)])
    return ClosedLoop("full", model, graph, float(rho), None, P, None,
                      Realization(A_net, B_net, C_net, ("x", "chi")),
                      Realization(A_red, B_red, C_red, ("x-bar", "chi-bar")), R, n, N,
                      Realization(A_proof, B_proof, C_red, ("x-bar", "e")), T)


def protocol2(model, graph, rho, delta, P, Q):
    """Protocol 2 in closed loop (the model's C, Q_rho of (arespecial3) and delta).

    Parameters
    ----------
    model : AgentModel
    graph : Graph
    rho, delta : float
    P : ndarray, shape (n, n)
        The solution of (arespecial).
    Q : ndarray, shape (n, n)
        Q_rho, the solution of (arespecial3) at this rho and delta.

    Returns
    -------
    ClosedLoop
    """
    _check_rho(rho)
    A, B, C, E = model.A, model.B, model.C, model.E
    n, N = A.shape[0], graph.N
    L, Lbar, Pi = _common(model, graph)
    F = rho * B @ B.T @ P
    K = Q @ C.T @ C / delta**2
    In, IN, Ir = np.eye(n), np.eye(N), np.eye(N - 1)

    def loop(Lap, I_k, Bw):
        Z = np.zeros((I_k.shape[0] * n,) * 2)
        Ax = np.block([
            [np.kron(I_k, A), Z, -np.kron(I_k, F)],
            [np.kron(Lap, K), np.kron(I_k, A - K), -np.kron(Lap, F)],
            [Z, rho * np.kron(I_k, In), np.kron(I_k, A - F) - rho * np.kron(Lap, In)]])
        Bx = np.vstack([Bw, np.zeros_like(Bw), np.zeros_like(Bw)])
        return Ax, Bx

    A_net, B_net = loop(L, IN, np.kron(IN, E))
    A_red, B_red = loop(Lbar, Ir, np.kron(Pi, E))
    R = np.kron(np.eye(3), np.kron(Pi, In))
    C_red = _output_xbar(3, N, n)
    C_net = C_red @ R
    # (newsystem3): x-bar, e-bar = (L-bar kron I) x-bar - x-tilde, e = x-bar - chi-bar
    Ik = np.eye((N - 1) * n)
    Zk = np.zeros_like(Ik)
    LI = np.kron(Lbar, In)
    T = np.block([[Ik, Zk, Zk], [LI, -Ik, Zk], [Ik, Zk, -Ik]])
    A_proof = np.block([[np.kron(Ir, A - F), Zk, np.kron(Ir, F)],
                        [Zk, np.kron(Ir, A - K), Zk],
                        [Zk, rho * Ik, np.kron(Ir, A) - rho * LI]])
    B_proof = np.vstack([np.kron(Pi, E), np.kron(Lbar @ Pi, E), np.kron(Pi, E)])
    return ClosedLoop("partial", model, graph, float(rho), float(delta), P, Q,
                      Realization(A_net, B_net, C_net, ("x", "x-hat", "chi")),
                      Realization(A_red, B_red, C_red, ("x-bar", "x-tilde", "chi-bar")),
                      R, n, N,
                      Realization(A_proof, B_proof, C_red, ("x-bar", "e-bar", "e")), T)


def closed_loop(protocol, model, graph, rho, P, delta=None, Q=None):
    """Protocol 1 (``"full"``) or 2 (``"partial"``) by name."""
    if protocol == "full":
        return protocol1(model.with_full_state() if hasattr(model, "with_full_state") else model,
                         graph, rho, P)
    if protocol == "partial":
        return protocol2(model, graph, rho, delta, P, Q)
    raise InputError("protocol", f"expected 'full' or 'partial', got {protocol!r}")


def pairs(N):
    """All pairs (i, j), 1 <= i < j <= N."""
    return [(i, j) for i in range(1, N + 1) for j in range(i + 1, N + 1)]


def pairwise_selector(i, j, N, n):
    """The (n, (N-1) n) matrix mapping x-bar to x_i - x_j (x-bar_N = 0), 1-based i, j."""
    S = np.zeros((n, (N - 1) * n))
    if i < N:
        S[:, (i - 1) * n:i * n] += np.eye(n)
    if j < N:
        S[:, (j - 1) * n:j * n] -= np.eye(n)
    return S
