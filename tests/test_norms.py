"""H2 and H-infinity norms, each against independent methods."""

import control
import numpy as np
import pytest
from scipy import integrate, linalg

from verify.numerics import norms
from verify.core.errors import UntrustworthyError

from conftest import random_stable


def frequency_integral_h2(A, B, C):
    """||G||_H2^2 = (1/pi) int_0^inf ||G(jw)||_F^2 dw, by adaptive quadrature."""
    def f(w):
        G = C @ np.linalg.solve(1j * w * np.eye(A.shape[0]) - A, B)
        return float(np.sum(np.abs(G) ** 2))
    val, _ = integrate.quad(f, 0, np.inf, limit=500, epsabs=1e-13, epsrel=1e-11)
    return np.sqrt(val / np.pi)


@pytest.mark.parametrize("seed", range(5))
def test_h2_three_ways(seed):
    rng = np.random.default_rng(seed)
    A, B, C = random_stable(rng, 6, 2, 3)
    res = norms.h2_norm(A, B, C)
    # observability Gramian
    Wo = linalg.solve_continuous_lyapunov(A.T, -C.T @ C)
    assert res.value == pytest.approx(np.sqrt(np.trace(B.T @ Wo @ B)), rel=1e-9)
    # python-control (slycot) and the frequency integral
    assert res.value == pytest.approx(control.norm(control.ss(A, B, C, 0), 2), rel=1e-8)
    assert res.value == pytest.approx(frequency_integral_h2(A, B, C), rel=1e-6)
    assert res.lower <= res.value <= res.upper


@pytest.mark.parametrize("seed", range(5))
def test_hinf_brackets_a_dense_sweep(seed):
    rng = np.random.default_rng(100 + seed)
    A, B, C = random_stable(rng, 5, 2, 2, shift=0.05)
    res = norms.hinf_norm(A, B, C)
    omegas = np.concatenate([[0.0], np.logspace(-3, 3, 4000)])
    sweep = max(np.linalg.svd(G, compute_uv=False)[0]
                for G in norms.frequency_response(A, B, C, omegas))
    assert res.lower <= res.upper <= res.lower * (1 + 1e-5)
    assert sweep <= res.upper * (1 + 1e-12)
    assert res.lower >= sweep * (1 - 1e-12)  # the iteration finds at least the grid's peak
    assert res.upper == pytest.approx(control.norm(control.ss(A, B, C, 0), "inf"), rel=1e-5)


def test_hinf_lightly_damped_peak():
    # A resonance of damping 1e-4: the peak 1 / (2 zeta) = 5000 sits on a narrow spike
    # that a frequency grid misses but the Hamiltonian iteration does not.
    zeta = 1e-4
    A = np.array([[0.0, 1.0], [-1.0, -2 * zeta]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[1.0, 0.0]])
    res = norms.hinf_norm(A, B, C)
    exact = 1 / (2 * zeta * np.sqrt(1 - zeta**2))
    assert res.lower <= exact * (1 + 1e-12) and res.upper >= exact * (1 - 1e-12)
    assert res.upper / res.lower - 1 < 1e-5


def test_h2_scalar_exact():
    # G = 1/(s + a): ||G||_H2^2 = 1 / (2a).
    res = norms.h2_norm(np.array([[-2.0]]), np.array([[1.0]]), np.array([[1.0]]))
    assert res.value == pytest.approx(0.5, rel=1e-15)


def test_marginal_system_is_refused():
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    with pytest.raises(UntrustworthyError):
        norms.h2_norm(A, np.eye(2), np.eye(2))
    with pytest.raises(UntrustworthyError):
        norms.hinf_norm(A, np.eye(2), np.eye(2))


def test_unstable_system_is_refused():
    with pytest.raises(UntrustworthyError, match="not certified Hurwitz"):
        norms.h2_norm(np.array([[1.0]]), np.array([[1.0]]), np.array([[1.0]]))


@pytest.mark.parametrize("rho", [2000.0, 5000.0])
def test_hinf_of_a_stiff_high_gain_loop(rho):
    """x-bar's agent in Protocol 1's cascade at large rho: A - rho BB'P has a pole at about
    -2.4 rho and two at -0.5 +- 0.4i, and the peak sits on the slow scale. Scaled by ||A||
    alone, the Hamiltonian's eigenvalues near the peak were within rounding of the axis and
    the iteration gave up ("no level within 1e-03 ..."); the slow poles' scaling decides it.
    Checked against a dense sweep and python-control (slycot's ab13dd)."""
    from verify.numerics import riccati
    from verify.systems.model import builtin_model

    model = builtin_model("paper")
    P = riccati.solve_P(model).X
    K = rho * model.B @ model.B.T @ P
    A, B, C = model.A - K, K, np.eye(3)
    res = norms.hinf_norm(A, B, C)
    omegas = np.concatenate([[0.0], np.logspace(-3, 4, 6000)])
    sweep = max(np.linalg.svd(G, compute_uv=False)[0]
                for G in norms.frequency_response(A, B, C, omegas))
    assert res.lower <= res.upper <= res.lower * (1 + 1e-3)
    assert sweep <= res.upper * (1 + 1e-12) and res.lower >= sweep * (1 - 1e-6)
    assert res.upper == pytest.approx(control.norm(control.ss(A, B, C, 0), "inf"), rel=1e-3)


def test_frequency_scales_start_with_the_norm_and_add_the_slow_poles():
    A = np.diag([-4096.0, -0.5, -0.25])
    scales = list(norms._frequency_scales(A))
    assert scales[0] == 4096.0 and 0.25 in scales and 1.0 in scales
    assert len(scales) == len(set(scales))


def test_a_loop_proved_unstable_is_reported_unstable_not_failed():
    # an unstable agent at a small rho: the sync-error loop is proved unstable (dense and
    # structured), which is a finding about the loop, not a failure of the computation
    from verify.claims.records import norms_record
    from verify.claims.workspace import CaseSpec, Selection, Workspace
    from verify.systems.graph_families import builtin_graph
    from verify.systems.model import AgentModel

    model = AgentModel("unstable", [[0.5, 1.0], [0.0, -1.0]], [[0.0], [1.0]], [[1.0, 0.0]],
                       [[0.0], [1.0]])
    for graph in ("ring:40", "ring:4"):
        g = builtin_graph(graph)
        ws = Workspace(Selection(model, [g], [CaseSpec(0.1, "auto", "user"),
                                              CaseSpec(10.0, "auto", "user")]))
        rec = norms_record(ws, "full", g, CaseSpec(0.1, "auto", "user"), what=("h2",))
        assert rec["status"] == "unstable", rec
        assert "proved unstable" in rec["reason"]
    # negative control: at a rho large enough the same loop on ring:4 is stable and computed
    rec = norms_record(ws, "full", builtin_graph("ring:4"), CaseSpec(10.0, "auto", "user"),
                       what=("h2",))
    assert rec["status"] == "ok" and rec["h2_xbar"] > 0


def test_the_worst_pair_of_a_networkx_graph_names_its_nodes():
    import networkx as nx

    import verify

    G = nx.DiGraph([("a", "b"), ("b", "c"), ("c", "d")])
    rec, = verify.compute_norms(graphs=[G], rho=[4.0], protocols=["full"]).records
    first, second = rec["h2_pairwise_argmax"]
    assert rec["h2_pairwise_argmax_nodes"] == ["abcd"[first - 1], "abcd"[second - 1]]
    # negative control: a graph without labels has positions only
    rec, = verify.compute_norms(graphs=["path:4"], rho=[4.0], protocols=["full"]).records
    assert "h2_pairwise_argmax_nodes" not in rec
