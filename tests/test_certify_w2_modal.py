"""W2 at network scale from agent-size certificates (verify.certify.certify_w2_modal).

The modal enclosure is checked against the dense proof (certify_W2) where both run: the two
enclosures must overlap and the modal one contain the dense one's values; its lower end is an
eigenvector argument, checked by hand on a mode; each step has a negative control that only
it rejects: a mode whose family is not Hurwitz (the bounded-real step), the Neumann condition
(a perturbation F too large), the spectral-norm bound (against numpy's SVD); and the final
bound's range: a case holds only below the bound at W2's lower end.
"""

import numpy as np
import pytest
from flint import acb_mat

from proofs.cases import final_bound_cases
from verify import certify
from verify.certify import certify_w2, certify_w2_modal as modal
from verify.claims import Verdict
from verify.systems.graph_families import builtin_graph
from verify.systems.model import builtin_model

A_PAPER = builtin_model("paper").A


@pytest.fixture(scope="module")
def random20():
    graph = builtin_graph("random:20:1")
    return (graph, modal.certify_W2_modal(A_PAPER, graph),
            certify_w2.certify_W2(A_PAPER, graph))


def test_the_modal_enclosure_contains_the_dense_one(random20):
    _, m, d = random20
    assert m.proved and d.proved
    assert m.lower <= d.upper and d.lower <= m.upper
    # its gap is at most kappa(V) / (1 - w ||F||), recorded
    assert m.upper / m.at["mode_sup_upper"] <= m.at["gap_factor_bound"] * (1 + 1e-12)
    assert m.at["kappa"] >= 1 and m.at["norm_F"] < 1e-10


def test_the_lower_end_is_a_mode_norm_by_hand(random20):
    """W2 >= ||(sI - eps A + lambda I)^-1||_Hinf at an eigenvalue: recompute it in float at
    the recorded (eps, omega, lambda)."""
    _, m, _ = random20
    lam = complex(*m.at["lower_eigenvalue"])
    eps, omega = m.at["lower_eps"], m.at["lower_omega"]
    # the real form at omega carries both lambda at omega and its conjugate (lambda at -omega)
    values = [np.linalg.svd(np.linalg.inv(1j * w * np.eye(3) - eps * A_PAPER + lam * np.eye(3)),
                            compute_uv=False)[0] for w in (omega, -omega)]
    assert m.lower == pytest.approx(max(values), rel=1e-6)


def test_a_graph_beyond_the_dense_cap_is_proved():
    graph = builtin_graph("random:40:2")
    m = modal.certify_W2_modal(A_PAPER, graph)
    assert m.proved and 0 < m.lower < m.upper < np.inf
    # the sup over eps includes eps = 0: at least 1 / min Re(lambda) of L-bar
    lam = np.linalg.eigvals(np.asarray(graph.reduced_laplacian(), float))
    assert m.upper >= 1 / lam.real.min() * (1 - 1e-9)


def test_a_mode_that_is_not_hurwitz_is_not_proved():
    # A = I: eps A - lambda is unstable at eps = 1 for every lambda with Re < 1
    graph = builtin_graph("path:4")
    m = modal.certify_W2_modal(np.eye(2), graph)
    assert not m.proved and "a mode is not proved" in m.reason and m.upper == np.inf


def test_the_neumann_condition_rejects_a_large_perturbation(monkeypatch):
    kappa, f, d = modal.modal_split(np.asarray(builtin_graph("random:20:1").reduced_laplacian(),
                                               float))
    monkeypatch.setattr(modal, "modal_split", lambda L: (kappa, 10.0, d))
    m = modal.certify_W2_modal(A_PAPER, builtin_graph("random:20:1"))
    assert not m.proved and "Neumann" in m.reason


@pytest.mark.parametrize("seed", range(4))
def test_the_spectral_norm_bound_is_an_upper_bound_and_tight(seed):
    rng = np.random.default_rng(seed)
    M = rng.standard_normal((12, 12)) + 1j * rng.standard_normal((12, 12))
    with certify.working_precision():
        bound = modal._norm2_upper(acb_mat([[complex(z) for z in row] for row in M]))
    true = np.linalg.svd(M, compute_uv=False)[0]
    assert true <= bound <= true * 12 ** (1 / 64) * (1 + 1e-12)
    # the Frobenius fallback alone is looser: the power bound is what makes kappa tight
    assert bound < np.linalg.norm(M, "fro")


@pytest.mark.parametrize("h2, verdict", [(0.5, Verdict.HOLDS), (1.5, Verdict.INCONCLUSIVE),
                                         (2.5, Verdict.VIOLATED)])
def test_a_bound_known_up_to_a_gap_holds_only_below_its_lower_end(h2, verdict):
    class H2:
        value = lower = upper = h2
        blocks = None

    graph = builtin_graph("paper-N3")
    from unittest import mock
    with mock.patch("verify.claims.records.pairwise_max",
                    lambda h, N, n: ((1, 2), h.value, h.lower, h.upper, None, None)):
        case, _ = final_bound_cases(graph, 4.0, H2, 3, 2.0, 10.0, "M", 8.0, rhs_low=1.0)
    assert case.verdict is verdict and case.extra["bound_range"] == [1.0, 2.0]


def test_the_real_form_of_a_mode_has_the_modes_eigenvalues():
    from flint import acb

    d = acb(2.0, 0.75)
    fam = modal.mode_family(A_PAPER, d)
    for eps in (0.0, 0.5, 1.0):
        # characteristic polynomials (the eigenvalues of a Jordan block scatter in float)
        mode = eps * A_PAPER - complex(2.0, 0.75) * np.eye(3)
        expected = np.polymul(np.poly(mode), np.poly(mode.conj()))
        assert np.allclose(np.poly(fam.float(eps)), expected.real, atol=1e-10)


def test_kappa_is_the_condition_number_of_the_unit_eigenvectors():
    L = np.asarray(builtin_graph("random:20:1").reduced_laplacian(), float)
    with certify.working_precision():
        kappa, f, d = modal.modal_split(L)
    _, V = np.linalg.eig(L)
    cond = np.linalg.cond(V / np.linalg.norm(V, axis=0))
    assert cond * (1 - 1e-9) <= kappa <= cond * 20 ** (1 / 32)
    assert sorted(round(float(x.real.mid()), 8) for x in d) == sorted(
        round(float(x), 8) for x in np.linalg.eigvals(L).real)


@pytest.mark.parametrize("f", [0.05, 0.5])
def test_the_neumann_factor_enters_the_upper_end(monkeypatch, f, random20):
    graph, base, _ = random20
    L = np.asarray(graph.reduced_laplacian(), float)
    with certify.working_precision():
        kappa, _, d = modal.modal_split(L)
    monkeypatch.setattr(modal, "modal_split", lambda L: (kappa, f, d))
    m = modal.certify_W2_modal(A_PAPER, graph)
    w = base.at["mode_sup_upper"]
    assert m.proved and m.at["mode_sup_upper"] == w
    assert m.upper >= kappa * w / (1 - w * f) and m.upper == pytest.approx(
        kappa * w / (1 - w * f), rel=1e-14)


def test_the_mode_sup_is_the_largest_of_the_modes(random20):
    graph, m, _ = random20
    L = np.asarray(graph.reduced_laplacian(), float)
    with certify.working_precision():
        _, _, d = modal.modal_split(L)
        sups = [certify_w2.certify_family(modal.mode_family(A_PAPER, b)).upper
                for b in modal._merged(d)]
    assert m.at["mode_sup_upper"] == max(sups) and m.at["modes"] == len(sups)


@pytest.mark.parametrize("wf", [1.0, 1.5])
def test_the_neumann_condition_fails_at_and_above_one(monkeypatch, wf, random20):
    graph, base, _ = random20
    w = base.at["mode_sup_upper"]
    kappa, _, d = base.at["kappa"], None, None
    L = np.asarray(graph.reduced_laplacian(), float)
    with certify.working_precision():
        _, _, d = modal.modal_split(L)
    monkeypatch.setattr(modal, "modal_split", lambda L: (kappa, wf / w, d))
    m = modal.certify_W2_modal(A_PAPER, graph)
    assert m.proved is False and m.upper == np.inf and "Neumann" in m.reason
    assert m.lower == base.lower and m.at["kappa"] == kappa


def test_a_singular_eigenvector_matrix_is_refused(monkeypatch):
    def singular(L):
        raise ZeroDivisionError("singular matrix")

    monkeypatch.setattr(modal, "modal_split", singular)
    m = modal.certify_W2_modal(A_PAPER, builtin_graph("random:20:1"))
    assert m.proved is False and m.upper == np.inf and m.lower == 0.0
    assert "not invertible" in m.reason


@pytest.mark.parametrize("A, spec", [
    (np.array([[0.0, 1e8], [-1e8, 0.0]]), "ring:5"),     # within the theorem: float64 H-inf
                                                          # fails on some modes' estimates
    (np.array([[1.0]]), "ring:4"),                        # A unstable: outside it
    (np.array([[0.0, 1.0], [0.0, 0.0]]), "nospan:5:1")])  # no spanning tree: outside it
def test_a_failing_float_estimate_never_escapes(A, spec):
    # found by fuzzing: _lower's float H-infinity estimates raised UntrustworthyError
    m = modal.certify_W2_modal(A, builtin_graph(spec))
    assert isinstance(m, certify_w2.CertifiedW2)
    assert m.proved is False or m.upper >= m.lower


def test_repeated_eigenvalues_still_give_a_lower_end():
    # star:5's L-bar is I: acb_mat.eig cannot isolate the fourfold eigenvalue 1; the cluster
    # enclosure (multiple=True) still contains it, and the mode's norm is a lower bound
    m = modal.certify_W2_modal(A_PAPER, builtin_graph("star:5"))
    d = certify_w2.certify_W2(A_PAPER, builtin_graph("star:5"))
    assert m.proved and 0 < m.lower <= d.upper and d.lower <= m.upper
