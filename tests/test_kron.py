"""The Kronecker-structured route (verify.structured.kron*) against the dense reference."""

import dataclasses

import numpy as np
import pytest
import scipy.linalg as sla

from verify.structured import kron, kron_check, kron_hinf, kron_norms, kron_solve
from verify.numerics import norms
from verify.systems.graph_families import builtin_graph
from verify.numerics.lyapunov import hurwitz_certificate
from verify.systems.model import builtin_model
from verify.claims.records import pairwise_h2
from verify.core.tolerances import DEFAULT
from verify.claims.workspace import Workspace, default_selection

GRAPHS = ["paper-N3", "paper-N20", "random:25:3", "path:12", "star:15", "ring:10",
          "complete:8"]


def _ws(spec, model=None):
    sel = dataclasses.replace(default_selection(), graphs=(builtin_graph(spec),),
                              model=model if model is not None else builtin_model("paper"))
    return Workspace(sel)


def _shifted_paper(shift):
    """The paper's agent with A + shift I (eigenvalues at +shift: outside the theorem)."""
    from verify.systems.model import AgentModel

    p = builtin_model("paper")
    return AgentModel.from_matrices(p.A + shift * np.eye(p.n), p.B, p.C, p.E,
                                    name=f"paper+{shift}I")


def _loops(ws, graph, protocol, rho, delta=None):
    P = ws.P().X
    if protocol == "full":
        kl = kron.kron_loop("full", ws.model.with_full_state(), graph, rho, P)
        dense = ws.loop("full", graph, rho)
    else:
        Q = ws.Q(rho, delta).X
        kl = kron.kron_loop("partial", ws.model, graph, rho, P, delta, Q)
        dense = ws.loop("partial", graph, rho, delta)
    return kl, dense


CASES = [(g, "full", rho, None) for g in GRAPHS for rho in (1.0, 4.0)] + \
        [(g, "partial", 4.0, 0.0004) for g in GRAPHS[:4]]


@pytest.mark.parametrize("spec,protocol,rho,delta", CASES)
def test_structured_h2_agrees_with_the_dense_gramian(spec, protocol, rho, delta):
    ws = _ws(spec)
    graph = ws.graphs[0]
    kl, dense_loop = _loops(ws, graph, protocol, rho, delta)
    s = kron_norms.structured_h2(kl)
    d = norms.h2_norm(dense_loop.proof.A, dense_loop.proof.B, dense_loop.proof.C)
    assert abs(s.value - d.value) <= 1e-8 * d.value
    # each method's enclosure holds the other's value (both are bounds, not estimates)
    assert s.lower <= d.value <= s.upper
    assert d.lower <= s.value <= d.upper
    # the pairwise norms from the block traces against the dense Gramian's
    scale = d.residual / (1 - d.certificate.residual)
    vals, lo, hi = pairwise_h2(d.gramian, d.certificate.Y, scale, graph.N, ws.model.n)
    arg = max(vals, key=vals.get)
    pair, value, plo, phi, _, _ = s.pairwise_max(graph.N)
    assert abs(value - vals[arg]) <= 1e-8 * vals[arg]
    assert vals[pair] == pytest.approx(vals[arg], rel=1e-9)
    assert plo <= vals[arg] <= phi


def test_kron_loop_is_the_proof_realization():
    # same transfer matrix at two frequencies as the dense (x-bar, e-bar, e) realization
    ws = _ws("random:25:3")
    graph = ws.graphs[0]
    kl, dense = _loops(ws, graph, "partial", 4.0, 0.0004)
    A, B, C = kl.dense()
    for s in (0.3j, 2.0 + 1.0j):
        G1 = C @ np.linalg.solve(s * np.eye(A.shape[0]) - A, B)
        G2 = dense.proof.transfer(s)
        assert np.abs(G1 - G2).max() <= 1e-9 * np.abs(G2).max()


def test_the_schur_coordinate_gramian_solves_its_equation():
    # residual test: the candidate carried back satisfies A W + W A^T + B B^T = 0 to rounding
    ws = _ws("random:25:3")
    kl, _ = _loops(ws, ws.graphs[0], "full", 4.0)
    sf = kron.schur_form(kl)
    W = kron_check.to_original(kl, sf, kron.gramian(kl, sf))
    r, w_norm = kron_check.original_residual(kl, W)
    assert r <= 1e-12 * w_norm
    A, B, C = kl.dense()
    k = kl.size
    # the dense matrix of the blocks, type-major (s, a, p), from the tensors [p, q, a, b]
    offsets = np.cumsum([0] + [k * d for d in kl.dims()])
    Wd = np.zeros((offsets[-1],) * 2)
    for (s, t), Z in W.items():
        block = Z.transpose(2, 0, 3, 1).reshape(k * Z.shape[0], k * Z.shape[1])
        Wd[offsets[s]:offsets[s + 1], offsets[t]:offsets[t + 1]] = block
        Wd[offsets[t]:offsets[t + 1], offsets[s]:offsets[s + 1]] = block.T
    res = A @ Wd + Wd @ A.T + B @ B.T
    assert np.abs(res).max() <= r
    assert np.trace(C @ Wd @ C.T) == pytest.approx(np.trace(kron_check.block_traces(W)))


@pytest.mark.parametrize("m,n", [(5, 5), (130, 70), (70, 130), (200, 200)])
def test_quasi_triangular_solves_put_back(m, n):
    rng = np.random.default_rng(m + n)
    A, _ = sla.schur(rng.standard_normal((m, m)), output="real")
    B, _ = sla.schur(rng.standard_normal((n, n)), output="real")
    shift_a, shift_b = 3.0 + np.abs(np.diag(A)).max(), 3.0 + np.abs(np.diag(B)).max()
    R = rng.standard_normal((m, n))
    Z = kron_solve.quasi_sylvester(A, shift_a, B, shift_b, R)
    res = (A + shift_a * np.eye(m)) @ Z + Z @ (B + shift_b * np.eye(n)).T - R
    assert np.abs(res).max() <= 1e-10 * np.abs(R).max()
    Rc = R + 1j * rng.standard_normal((m, n))
    Zc = kron_solve.quasi_sylvester(A, shift_a + 0.5j, B, shift_b - 0.25j, Rc)
    res = (A + (shift_a + 0.5j) * np.eye(m)) @ Zc + Zc @ (B + (shift_b - 0.25j) * np.eye(n)).T
    assert np.abs(res - Rc).max() <= 1e-10 * np.abs(Rc).max()
    Y = kron_solve.left_solve(A, shift_a + 1j, Rc)
    assert np.abs((A + (shift_a + 1j) * np.eye(m)) @ Y - Rc).max() <= 1e-10 * np.abs(Rc).max()
    # a real operator on a complex right-hand side (real and imaginary parts apart)
    Zr = kron_solve.quasi_sylvester(A, shift_a, B, shift_b, Rc)
    res = (A + shift_a * np.eye(m)) @ Zr + Zr @ (B + shift_b * np.eye(n)).T
    assert np.abs(res - Rc).max() <= 1e-10 * np.abs(Rc).max()


def test_complex_schur_cache_is_keyed_by_content():
    # negative control for the cache: two blocks of one shape, solved in turn, each with its
    # own Schur form (a cache keyed by shape or position would hand the first to the second)
    rng = np.random.default_rng(7)
    blocks = [sla.schur(rng.standard_normal((40, 40)), output="real")[0] for _ in range(2)]
    R = rng.standard_normal((40, 40)) + 1j * rng.standard_normal((40, 40))
    kron_solve._CSF_CACHE.clear()
    for A in blocks + blocks:
        shift = 3.0 + np.abs(np.diag(A)).max() + 0.5j
        Z = kron_solve.quasi_sylvester(A, shift, A, shift, R)
        res = (A + shift * np.eye(40)) @ Z + Z @ (A + shift * np.eye(40)).T - R
        assert np.abs(res).max() <= 1e-10 * np.abs(R).max()
    assert len(kron_solve._CSF_CACHE) == 2


def test_structured_certificate_matches_the_dense_decision():
    for spec in ("random:25:3", "path:12"):
        ws = _ws(spec)
        for rho in (0.1, 1.0, 4.0):
            kl, dense = _loops(ws, ws.graphs[0], "full", rho)
            s = kron_norms.structured_certificate(kl, kron.schur_form(kl))
            d = hurwitz_certificate(dense.proof.A)
            assert s.status == d.status, (spec, rho, s.reason, d.reason)
            if s.certified:
                # a proved decay rate never beyond the computed spectral abscissa
                abscissa = kron_norms.spectral_abscissa(kl, kron.schur_form(kl))
                assert abscissa <= -s.decay_bound + 1e-9
                assert abscissa == pytest.approx(
                    np.max(np.linalg.eigvals(dense.proof.A).real), abs=1e-6)


def test_structured_certificate_negative_controls():
    # rho = 0.1: A - rho BB'P is not Hurwitz, the x-bar blocks are certified unstable
    ws = _ws("random:40:2")
    kl, _ = _loops(ws, ws.graphs[0], "full", 0.1)
    cert = kron_norms.structured_certificate(kl, kron.schur_form(kl))
    assert cert.status == "unstable" and not cert.certified
    # no spanning tree: L-bar singular, the graph part cannot be certified
    ws = _ws("nospan:40:1")
    kl, _ = _loops(ws, ws.graphs[0], "full", 4.0)
    cert = kron_norms.structured_certificate(kl, kron.schur_form(kl))
    assert not cert.certified
    # an agent with an eigenvalue at +0.5 (outside the theorem): never certified Hurwitz
    # where the loop is unstable (small rho)
    ws = _ws("random:40:2", model=_shifted_paper(0.5))
    kl, _ = _loops(ws, ws.graphs[0], "full", 0.2)
    cert = kron_norms.structured_certificate(kl, kron.schur_form(kl))
    assert not cert.certified
    with pytest.raises(Exception, match="not certified Hurwitz"):
        kron_norms.structured_h2(kl)


def test_rump_criterion_never_proves_what_is_not_definite():
    rng = np.random.default_rng(0)
    Q, _ = np.linalg.qr(rng.standard_normal((50, 50)))
    for smallest, expected in ((1e-3, True), (0.0, False), (-1e-12, False), (1e-16, False)):
        Y = Q @ np.diag(np.r_[smallest, np.linspace(1, 2, 49)]) @ Q.T
        assert kron_norms.rump_positive_definite((Y + Y.T) / 2) is expected, smallest


def test_hinf_lower_bound_against_the_dense_norm():
    ws = _ws("random:25:3")
    kl, dense = _loops(ws, ws.graphs[0], "full", 4.0)
    low = kron_hinf.hinf_lower_bound(kl, kron.schur_form(kl))
    ref = norms.hinf_norm(dense.proof.A, dense.proof.B, dense.proof.C)
    assert low.lower <= ref.upper * (1 + 1e-9)
    assert low.lower >= 0.999 * ref.lower
    # the same frequency evaluated densely gives the same gain
    assert kron_hinf.frequency_gain(kl, kron.schur_form(kl), low.peak_frequency) == \
        pytest.approx(norms.sigma_max(dense.proof.A, dense.proof.B, dense.proof.C,
                                      low.peak_frequency), rel=1e-9)


def test_workspace_takes_the_structured_route_above_the_dense_size():
    ws = _ws("random:40:1")
    graph = ws.graphs[0]
    assert ws.structured(graph)
    h = ws.h2("full", graph, 4.0)
    assert isinstance(h, kron_norms.StructuredH2)
    assert ws.certificate("full", graph, 4.0).certified
    small = _ws("random:30:1")
    assert not small.structured(small.graphs[0])


def test_coupled_type_with_a_tiny_graph_decay_falls_back_to_the_closed_lhp_decision():
    # alpha = 1e-6 (a long ring): F - beta I for a 10 x 10 Jordan block at 0 and beta ~ 1e-6 is
    # too ill-conditioned to certify in float64; Re lambda(F) <= 0, decided exactly, still
    # proves the coupled type Hurwitz with decay |gamma| alpha. An eigenvalue at +1e-3 does not.
    F = 3.0 * np.diag(np.ones(9), 1)
    decay, reason = kron_norms._coupled_type(F, -1.0, 1e-6, DEFAULT)
    assert decay == pytest.approx(1e-6) and "every eigenvalue of F has Re <= 0" in reason
    decay, reason = kron_norms._coupled_type(F + 1e-3 * np.eye(10), -1.0, 1e-6, DEFAULT)
    assert decay is None and "Re lambda(F) <= 0 is false" in reason


def test_sequential_and_concurrent_solves_agree(monkeypatch):
    # the two structured solves on two threads, or one after the other when memory is
    # short (available_memory patched): the same numbers either way
    ws = _ws("random:40:2")
    kl, _ = _loops(ws, ws.graphs[0], "partial", 4.0, 0.0004)
    both = kron_norms.structured_h2(kl)
    monkeypatch.setattr(kron_norms, "available_memory", lambda: 1)
    one_by_one = kron_norms.structured_h2(kl)
    assert one_by_one.value == both.value and one_by_one.upper == both.upper
    # the footprint counts every stored block: 3 types of 3 states, 6 upper pairs of 9
    assert kron_norms.footprint(kl) == 6 * 9 * 39**2 * 24
