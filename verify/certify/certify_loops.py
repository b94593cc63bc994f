"""The matrices of the proofs in ball arithmetic, built from the enclosed P and Q_rho.

Each function returns a flint.arb_mat that contains the exact matrix for the exact solution
(the data are exact floats; rho, delta and the graph's weights exact as given), so a
definiteness or Hurwitz proof on it (``verify.certify``, ``verify.certify.certify_lyapunov``) is a
proof about the paper's matrix. The float versions are in ``verify.systems.protocols`` and the
theorem modules; the tests compare the midpoints with them.
"""

import numpy as np

from verify import certify

__all__ = ["gain_matrix", "gain_lyapunov", "theta_matrix", "reduced_laplacian_ball",
           "network_block", "sync_matrix_full", "sync_matrix_full_scaled",
           "sync_matrix_partial", "sync_input",
           "identity_v0"]


def _eye(n):
    from flint import arb_mat

    return arb_mat(np.eye(n).tolist())


def _model(model):
    return {k: certify.ball_matrix(getattr(model, k)) for k in ("A", "B", "C", "E")}


def gain_matrix(model, P, rho):
    """A - rho BB'P."""
    from flint import arb

    m = _model(model)
    return m["A"] - m["B"] * m["B"].transpose() * P * arb(float(rho))


def gain_lyapunov(model, P, rho):
    """(A - rho BB'P)'P + P(A - rho BB'P), the left side of thm1.hurwitz_A_rhoBBP."""
    F = gain_matrix(model, P, rho)
    L = F.transpose() * P
    return L + L.transpose()


def theta_matrix(model, P, rho, scale=1.0):
    """Acl Theta + Theta Acl' + scale BB' with Theta = scale P^-1 / rho, Acl = A - rho BB'P
    (thm1.theta at scale 1, thm1.theta0's agent-size form at scale ||Pi||^2 ||X||^2)."""
    from flint import arb

    m = _model(model)
    c = arb(float(scale))
    Theta = P.inv() * (c / arb(float(rho)))
    L = gain_matrix(model, P, rho) * Theta
    return L + L.transpose() + m["B"] * m["B"].transpose() * c


def reduced_laplacian_ball(graph):
    """L-bar from the graph's exact weights: l_ij = -a_ij, l_ii = sum_j a_ij, and
    Lbar_ij = l_ij - l_Nj (i, j = 1..N-1)."""
    from flint import arb, arb_mat

    N = graph.N
    L = [[arb(0) for _ in range(N)] for _ in range(N)]
    for i, j, w in graph.edges():
        L[i - 1][j - 1] -= arb(w)
        L[i - 1][i - 1] += arb(w)
    return arb_mat([[L[i][j] - L[N - 1][j] for j in range(N - 1)] for i in range(N - 1)])


def network_block(model, graph, rho):
    """I kron A - rho L-bar kron I (thm1.hurwitz_T2, the network block of thm2.sync)."""
    from flint import arb

    n, k = model.n, graph.N - 1
    A = certify.ball_matrix(model.A)
    return (certify.ball_kron(_eye(k), A)
            - certify.ball_kron(reduced_laplacian_ball(graph), _eye(n)) * arb(float(rho)))


def _blocks(rows):
    """A block matrix from a list of rows of arb_mat (square blocks of one size)."""
    from flint import arb_mat

    size = rows[0][0].nrows()
    out = arb_mat(size * len(rows), size * len(rows))
    for bi, row in enumerate(rows):
        for bj, block in enumerate(row):
            if block is None:
                continue
            for i in range(size):
                for j in range(size):
                    out[bi * size + i, bj * size + j] = block[i, j]
    return out


def sync_matrix_full(model, graph, P, rho):
    """Protocol 1's sync-error matrix in the proof's coordinates (x-bar, e):
    [[I kron (A - F), I kron F], [0, I kron A - rho L-bar kron I]], F = rho BB'P
    (verify.systems.protocols.protocol1's ``proof`` realization)."""
    from flint import arb

    m = _model(model)
    k = graph.N - 1
    F = m["B"] * m["B"].transpose() * P * arb(float(rho))
    eye = _eye(k)
    return _blocks([[certify.ball_kron(eye, m["A"] - F), certify.ball_kron(eye, F)],
                    [None, network_block(model, graph, rho)]])


def sync_matrix_full_scaled(model, graph, P, rho):
    """The time-scaled Protocol 1 matrix A_eps = A_rho / rho, eps = 1/rho enclosed
    (``verify.claims.asymptotics.protocol1_scaled``): [[I kron (eps A - G), I kron G], [0,
    I kron eps A - L-bar kron I]], G = BB'P. With the same B and C, ||T||_H2 at rho is
    ||G_eps||_H2 / sqrt(rho) exactly (s = rho sigma)."""
    from flint import arb

    m = _model(model)
    k = graph.N - 1
    eps = 1 / arb(float(rho))
    G = m["B"] * m["B"].transpose() * P
    eye = _eye(k)
    L = certify.ball_kron(reduced_laplacian_ball(graph), _eye(model.n))
    return _blocks([[certify.ball_kron(eye, m["A"] * eps - G), certify.ball_kron(eye, G)],
                    [None, certify.ball_kron(eye, m["A"] * eps) - L]])


def sync_matrix_partial(model, graph, P, Q, rho, delta):
    """Protocol 2's sync-error matrix in the proof's coordinates (x-bar, e-bar, e):
    [[I kron (A - F), 0, I kron F], [0, I kron (A - K), 0], [0, rho I, I kron A - rho L-bar
    kron I]], F = rho BB'P, K = delta^-2 Q C'C (verify.systems.protocols.protocol2's ``proof``)."""
    from flint import arb

    m = _model(model)
    k, n = graph.N - 1, model.n
    d = arb(float(delta))
    F = m["B"] * m["B"].transpose() * P * arb(float(rho))
    K = Q * m["C"].transpose() * m["C"] * (1 / (d * d))
    eye = _eye(k)
    return _blocks([[certify.ball_kron(eye, m["A"] - F), None, certify.ball_kron(eye, F)],
                    [None, certify.ball_kron(eye, m["A"] - K), None],
                    [None, _eye(k * n) * arb(float(rho)), network_block(model, graph, rho)]])


def sync_input(model, graph, protocol):
    """The disturbance input of the proof's coordinates: [Pi kron E; Pi kron E] (Protocol 1)
    or [Pi kron E; (L-bar Pi) kron E; Pi kron E] (Protocol 2), from the exact weights."""
    from flint import arb_mat

    E = certify.ball_matrix(model.E)
    PiE = certify.ball_kron(certify.ball_matrix(np.asarray(graph.pi(), float)), E)
    blocks = [PiE, PiE]
    if protocol == "partial":
        LPi = reduced_laplacian_ball(graph) * certify.ball_matrix(np.asarray(graph.pi(), float))
        blocks.insert(1, certify.ball_kron(LPi, E))
    rows, cols = PiE.nrows(), PiE.ncols()
    out = arb_mat(rows * len(blocks), cols)
    for b, block in enumerate(blocks):
        for i in range(rows):
            for j in range(cols):
                out[b * rows + i, j] = block[i, j]
    return out


def identity_v0(model, Q, rho, delta):
    """(1) of thm2.V0, its two sides' difference: Q^-1 A + A'Q^-1 - 2 delta^-2 C'C -
    (-rho^2 I - Q^-1 EE'Q^-1 - delta^-2 C'C), which is Q^-1 Res(Q) Q^-1 and so zero at the
    exact solution of (arespecial3)."""
    from flint import arb

    m = _model(model)
    d, r = arb(float(delta)), arb(float(rho))
    Qi = Q.inv()
    CC = m["C"].transpose() * m["C"] * (1 / (d * d))
    QiE = Qi * m["E"]
    lhs = Qi * m["A"] + m["A"].transpose() * Qi - CC * 2
    rhs = -_eye(model.n) * (r * r) - QiE * QiE.transpose() - CC
    return lhs - rhs
