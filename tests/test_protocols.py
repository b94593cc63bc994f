"""The closed loops: the reduction, equal transfer matrices, and the headline H2 norms
computed by a construction independent of verify.systems.protocols."""

import control
import numpy as np
import pytest
from scipy import integrate

from verify.numerics import norms, riccati
from verify.systems import protocols
from verify.systems.graph_families import builtin_graph
from verify.systems.model import builtin_model
from verify.claims.records import pairwise_h2

GRAPHS = ["paper-N3", "ring:4", "path:5", "star:4", "random:6:3"]


def loops(model_name, graph_name, rho=4.0):
    model, graph = builtin_model(model_name), builtin_graph(graph_name)
    P = riccati.solve_P_checked(model).X
    full = protocols.protocol1(model.with_full_state(), graph, rho, P)
    out = [full]
    if model_name == "paper":
        Q = riccati.solve_Q_checked(model, rho, 0.0004).X
        out.append(protocols.protocol2(model, graph, rho, 0.0004, P, Q))
    elif model_name in ("double-integrator", "mimo4"):
        delta = riccati.choose_delta(model, rho, "auto")[0]
        Q = riccati.solve_Q_checked(model, rho, delta).X
        out.append(protocols.protocol2(model, graph, rho, delta, P, Q))
    return out


@pytest.mark.parametrize("graph", GRAPHS)
@pytest.mark.parametrize("model", ["paper", "double-integrator", "mimo4"])
def test_reduction_and_transfer(model, graph):
    for loop in loops(model, graph):
        net, red, R = loop.network, loop.sync_error, loop.reduction
        scale = np.linalg.norm(net.A, 1)
        assert np.abs(R @ net.A - red.A @ R).max() <= 1e-13 * scale
        assert np.abs(R @ net.B - red.B).max() == 0
        assert np.allclose(net.C, red.C @ R)
        for s in [0.3 + 0.7j, 2.0j, 5.0 + 0.0j]:
            assert np.allclose(net.transfer(s), red.transfer(s), rtol=1e-9, atol=1e-12)
        # the proof's coordinates (newsystem2/22, newsystem3): T A_red = A_proof T
        proof, T = loop.proof, loop.to_proof
        assert np.abs(T @ red.A - proof.A @ T).max() <= 1e-12 * np.abs(red.A).max()
        assert np.allclose(T @ red.B, proof.B) and np.allclose(red.C, proof.C @ T)
        for s in [0.3 + 0.7j, 2.0j]:
            assert np.allclose(proof.transfer(s), red.transfer(s), rtol=1e-8, atol=1e-12)


def test_full_state_ignores_the_model_C():
    model = builtin_model("paper")
    P = riccati.solve_P_checked(model).X
    a = protocols.protocol1(model.with_full_state(), builtin_graph("paper-N3"), 4.0, P)
    assert a.model.C.shape == (3, 3) and np.allclose(a.model.C, np.eye(3))


def agent_level_network(model, graph, rho, P, delta=None, Q=None):
    """The N-agent closed loop written agent by agent from (pscp1)/(pscp3), with loops over
    i and j instead of Kronecker products: an independent construction."""
    A, B, E = model.A, model.B, model.E
    C = np.eye(A.shape[0]) if Q is None else model.C
    n, N, w = A.shape[0], graph.N, E.shape[1]
    a = np.asarray(graph.adjacency())
    k = 2 if Q is None else 3
    size = k * N * n
    Acl, Bcl = np.zeros((size, size)), np.zeros((size, N * w))
    x = lambda i: slice(i * n, (i + 1) * n)
    xh = lambda i: slice((N + i) * n, (N + i + 1) * n)
    ch = lambda i: slice(((k - 1) * N + i) * n, ((k - 1) * N + i + 1) * n)
    F = rho * B @ B.T @ P
    for i in range(N):
        Acl[x(i), x(i)] += A
        Acl[x(i), ch(i)] += -F                       # u_i = -rho B'P chi_i
        Bcl[x(i), i * w:(i + 1) * w] = E
        Acl[ch(i), ch(i)] += A - F                   # A chi_i + B u_i
        for j in range(N):
            if a[i, j] == 0:
                continue
            # zeta-hat_i = sum_j a_ij (chi_i - chi_j), entering chi_i with -rho
            Acl[ch(i), ch(i)] += -rho * a[i, j] * np.eye(n)
            Acl[ch(i), ch(j)] += rho * a[i, j] * np.eye(n)
            if Q is None:
                # zeta_i = sum_j a_ij (x_i - x_j) with C = I, entering with +rho
                Acl[ch(i), x(i)] += rho * a[i, j] * np.eye(n)
                Acl[ch(i), x(j)] -= rho * a[i, j] * np.eye(n)
            else:
                K = Q @ C.T / delta**2
                Acl[xh(i), x(i)] += a[i, j] * K @ C
                Acl[xh(i), x(j)] -= a[i, j] * K @ C
                Acl[xh(i), ch(i)] += -a[i, j] * F
                Acl[xh(i), ch(j)] += a[i, j] * F
        if Q is not None:
            Acl[xh(i), xh(i)] += A - Q @ C.T @ C / delta**2
            Acl[ch(i), xh(i)] += rho * np.eye(n)
    # output x_i - x_N, i < N
    Cout = np.zeros(((N - 1) * n, size))
    for i in range(N - 1):
        Cout[i * n:(i + 1) * n, x(i)] = np.eye(n)
        Cout[i * n:(i + 1) * n, x(N - 1)] = -np.eye(n)
    return Acl, Bcl, Cout


def orthogonal_reduction(A, B, C, N, n):
    """Restrict the N-agent loop to the orthogonal complement of the sync subspace: with U an
    orthonormal basis of 1-perp, V = I_k kron U kron I_n; x-bar = Pi x = Pi U U' x."""
    k = A.shape[0] // (N * n)
    U = np.linalg.svd(np.ones((1, N)))[2][1:].T          # N x (N-1), orthonormal, U'1 = 0
    V = np.kron(np.eye(k), np.kron(U, np.eye(n)))
    return V.T @ A @ V, V.T @ B, C @ V


def h2_by_frequency_integral(A, B, C):
    """(1/pi) int_0^inf ||G(jw)||_F^2 dw on a realization that may be marginally stable
    with the marginal modes unobservable (the N-agent loop)."""
    def f(w):
        G = C @ np.linalg.solve(1j * w * np.eye(A.shape[0]) - A, B)
        return float(np.sum(np.abs(G) ** 2))
    total = 0.0
    edges = [0, 1e-3, 1e-1, 1, 10, 100, 1e3, 1e4, np.inf]
    for lo, hi in zip(edges[:-1], edges[1:]):
        total += integrate.quad(f, lo, hi, limit=400, epsrel=1e-10, epsabs=1e-14)[0]
    return np.sqrt(total / np.pi)


@pytest.mark.parametrize("protocol", ["full", "partial"])
def test_headline_h2_paper_N3_rho4(protocol):
    """h2_xbar of the paper's example at rho = 4, delta = 0.0004, three independent ways:
    the sync-error Gramian (verify.numerics.norms), python-control/slycot on the agent-level
    network projected by Pi, and a frequency integral on the agent-level network."""
    model, graph, rho, delta = builtin_model("paper"), builtin_graph("paper-N3"), 4.0, 0.0004
    P = riccati.solve_P_checked(model).X
    if protocol == "full":
        loop = protocols.protocol1(model.with_full_state(), graph, rho, P)
        Anet, Bnet, Cnet = agent_level_network(model.with_full_state(), graph, rho, P)
    else:
        Q = riccati.solve_Q_checked(model, rho, delta).X
        loop = protocols.protocol2(model, graph, rho, delta, P, Q)
        Anet, Bnet, Cnet = agent_level_network(model, graph, rho, P, delta, Q)
    red = loop.sync_error
    value = norms.h2_norm(red.A, red.B, red.C).value
    # the proof's coordinates give the same norm
    proof = loop.proof
    assert norms.h2_norm(proof.A, proof.B, proof.C).value == pytest.approx(value, rel=1e-9)
    Aort, Bort, Cort = orthogonal_reduction(Anet, Bnet, Cnet, graph.N, 3)
    # The agent-level network agrees with the Kronecker-built one entry for entry.
    assert np.allclose(Anet, loop.network.A, atol=1e-12 * np.abs(Anet).max())
    assert np.allclose(Cnet, loop.network.C)
    # python-control on the reduced realization
    assert value == pytest.approx(control.norm(control.ss(red.A, red.B, red.C, 0), 2), rel=1e-7)
    # python-control on a different reduction: the orthonormal complement of the sync
    # subspace instead of Pi (node N as reference)
    assert value == pytest.approx(control.norm(control.ss(Aort, Bort, Cort, 0), 2), rel=1e-7)
    # a frequency integral: on the agent-level network itself for Protocol 1; for Protocol 2
    # the unobservable marginal modes cancel at low frequency only to ~ eps ||A|| / w^3,
    # which the badly scaled observer (delta^-2 = 6e6) makes too large, so the integral runs
    # on the orthonormal reduction
    integrand = (Anet, Bnet, Cnet) if protocol == "full" else (Aort, Bort, Cort)
    assert value == pytest.approx(h2_by_frequency_integral(*integrand), rel=1e-5)


def test_pairwise_matches_direct_outputs():
    model, graph = builtin_model("paper"), builtin_graph("ring:4")
    P = riccati.solve_P_checked(model).X
    red = protocols.protocol1(model.with_full_state(), graph, 6.0, P).sync_error
    h2 = norms.h2_norm(red.A, red.B, red.C)
    vals, lo, hi = pairwise_h2(h2.gramian, h2.certificate.Y, 0.0, graph.N, 3)
    for (i, j), v in vals.items():
        S = protocols.pairwise_selector(i, j, graph.N, 3) @ red.C
        direct = norms.h2_norm(red.A, red.B, S).value
        assert v == pytest.approx(direct, rel=1e-9)
        assert lo[(i, j)] == pytest.approx(v) and hi[(i, j)] == pytest.approx(v)


def test_bad_protocol_and_rho():
    from verify.core.errors import InputError
    model, graph = builtin_model("paper"), builtin_graph("paper-N3")
    with pytest.raises(InputError, match="rho"):
        protocols.protocol1(model, graph, -1.0, np.eye(3))
    with pytest.raises(InputError, match="protocol"):
        protocols.closed_loop("half", model, graph, 4.0, np.eye(3))
