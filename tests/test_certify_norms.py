"""Norm enclosures (verify.certify.certify_norms, verify.certify.certify_w2): each must contain the
value of independent methods (closed forms, python-control, the float routines, a dense sweep), be
tight where the problem is well conditioned, and refuse what is false."""

import numpy as np
import pytest

from verify.certify import certify_norms as cn
from verify.certify import certify_w2
from verify.numerics import norms
from verify.systems.graph_families import builtin_graph
from verify.systems.model import builtin_model

pytest.importorskip("flint")


def _second_order(zeta):
    """1 / (s^2 + 2 zeta s + 1): H2 = 1 / (2 sqrt(zeta)); Hinf = 1 / (2 zeta sqrt(1 - zeta^2))
    for zeta < 1 / sqrt(2) (the resonance), 1 otherwise (at omega = 0)."""
    A = np.array([[0.0, 1.0], [-1.0, -2 * zeta]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[1.0, 0.0]])
    h2 = 1 / (2 * np.sqrt(zeta))
    hinf = 1 / (2 * zeta * np.sqrt(1 - zeta ** 2)) if zeta < 1 / np.sqrt(2) else 1.0
    return A, B, C, h2, hinf


#: Reference problems with known norms (closed forms): (A, B, C, H2, Hinf).
REFERENCE = {
    "first order 1/(s+1)": (np.array([[-1.0]]), np.array([[1.0]]), np.array([[1.0]]),
                            1 / np.sqrt(2), 1.0),
    "first order 3/(s+4)": (np.array([[-4.0]]), np.array([[1.0]]), np.array([[3.0]]),
                            3 / np.sqrt(8), 0.75),
    "resonant zeta = 0.05": _second_order(0.05),
    "resonant zeta = 0.3": _second_order(0.3),
    "overdamped zeta = 2": _second_order(2.0),
}


@pytest.mark.parametrize("name", sorted(REFERENCE))
def test_h2_enclosure_contains_the_closed_form_and_is_tight(name):
    A, B, C, h2, _ = REFERENCE[name]
    enc = cn.h2_enclosure(A, B, C)
    assert enc.proved, enc.reason
    assert enc.lower <= h2 <= enc.upper
    assert enc.upper - enc.lower < 1e-12 * h2


@pytest.mark.parametrize("name", sorted(REFERENCE))
def test_hinf_enclosure_contains_the_closed_form(name):
    A, B, C, _, hinf = REFERENCE[name]
    enc = cn.hinf_enclosure(A, B, C)
    assert enc.proved, enc.reason
    assert enc.lower <= hinf <= enc.upper
    assert enc.upper < hinf * (1 + 1e-4)
    assert enc.lower > hinf * (1 - 1e-6)


def test_enclosures_contain_python_control_on_random_systems():
    control = pytest.importorskip("control")
    rng = np.random.default_rng(7)
    for n, m, p in ((3, 1, 1), (6, 2, 3), (12, 3, 2)):
        A = rng.standard_normal((n, n))
        A -= (np.max(np.linalg.eigvals(A).real) + 0.5) * np.eye(n)
        B, C = rng.standard_normal((n, m)), rng.standard_normal((p, n))
        sys = control.ss(A, B, C, np.zeros((p, m)))
        h2 = float(control.norm(sys, 2))
        hinf = float(control.norm(sys, "inf", tol=1e-12))
        e2, einf = cn.h2_enclosure(A, B, C), cn.hinf_enclosure(A, B, C)
        assert e2.proved and e2.lower <= h2 * (1 + 1e-9) and h2 * (1 - 1e-9) <= e2.upper
        assert einf.proved and einf.lower <= hinf * (1 + 1e-9) <= einf.upper * (1 + 2e-9)
        assert norms.h2_norm(A, B, C).value == pytest.approx((e2.lower + e2.upper) / 2, rel=1e-9)


def test_negative_controls_unstable_and_a_perturbed_system():
    A, B, C, h2, hinf = REFERENCE["first order 1/(s+1)"]
    assert not cn.h2_enclosure(np.array([[0.5]]), B, C).proved
    # 1/(s + 1.001) has a smaller norm: its enclosures exclude 1/(s+1)'s values
    e2 = cn.h2_enclosure(np.array([[-1.001]]), B, C)
    einf = cn.hinf_enclosure(np.array([[-1.001]]), B, C)
    assert e2.proved and e2.upper < h2
    assert einf.proved and einf.upper < hinf


def test_a_level_below_the_true_hinf_norm_is_never_proved():
    A, B, C, _, hinf = REFERENCE["resonant zeta = 0.05"]
    gamma, X, why = cn.hinf_upper(A, B, C, hinf * (1 - 1e-3), slacks=(1e-9, 1e-6))
    assert gamma is None and X is None
    # nor by any X: the LMI at that level is infeasible, so the proof must fail
    for X in (np.eye(2), np.diag([5.0, 1.0]), np.array([[2.0, 0.5], [0.5, 1.0]])):
        assert cn.prove_brl(A, B, C, X, hinf * (1 - 1e-3))[0] is False


def test_hinf_lower_never_exceeds_the_norm():
    A, B, C, _, hinf = REFERENCE["resonant zeta = 0.3"]
    for omega in (0.0, 0.5, 0.9, np.sqrt(1 - 2 * 0.09), 2.0, 50.0):
        assert cn.hinf_lower(A, B, C, omega) <= hinf


def test_spectral_norm_enclosure_against_the_exact_value():
    M = np.array([[1.0, 2.0], [3.0, 4.0]])
    exact = np.sqrt(15 + np.sqrt(221.0))          # lambda_max(M'M) = 15 + sqrt(221)
    enc = cn.spectral_norm_enclosure(M)
    assert enc.proved and enc.lower <= exact <= enc.upper
    assert enc.upper - enc.lower < 1e-12
    wide = cn.spectral_norm_enclosure(np.array([[1.0, 0.0], [0.0, 1.0 - 1e-3]]))
    assert wide.lower <= 1.0 <= wide.upper and wide.upper < 1 + 1e-9


# ---------------------------------------------------------------------------------------------
# W2 for every rho >= 1


def _h_dense(A, graph, eps_values):
    Lb = np.asarray(graph.reduced_laplacian(), float)
    k, n = Lb.shape[0], A.shape[0]
    K, L, I = np.kron(np.eye(k), A), np.kron(Lb, np.eye(n)), np.eye(n * k)
    return [norms.hinf_norm(e * K - L, I, I).lower for e in eps_values]


def test_certified_w2_contains_a_dense_sweep_within_one_percent():
    A = builtin_model("paper").A
    graph = builtin_graph("paper-N3")
    w = certify_w2.certify_W2(A, graph)
    assert w.proved, w.reason
    sweep = _h_dense(A, graph, np.linspace(0, 1, 201))
    assert max(sweep) <= w.upper
    assert w.lower <= max(sweep) * (1 + 1e-9)
    assert w.gap < certify_w2.TARGET_GAP
    # the partition covers [0, 1] without a hole
    ends = [p["eps"] for p in w.pieces]
    assert ends[0][0] == 0.0 and ends[-1][1] == 1.0
    assert all(a[1] == b[0] for a, b in zip(ends, ends[1:]))


def test_certified_w2_on_a_graph_that_needs_several_pieces():
    A = builtin_model("paper").A
    graph = builtin_graph("path:4")
    w = certify_w2.certify_W2(A, graph)
    assert w.proved, w.reason
    assert max(_h_dense(A, graph, np.linspace(0, 1, 101))) <= w.upper
    assert w.gap < certify_w2.TARGET_GAP


def test_w2_negative_controls():
    graph = builtin_graph("paper-N3")
    fam = certify_w2.Family.network(builtin_model("paper").A, graph)
    h1 = _h_dense(builtin_model("paper").A, graph, [1.0])[0]
    # a level below the value at eps = 1 is never proved on a piece containing it
    assert certify_w2._piece(fam, 0.9, 1.0, 0.999 * h1)[0] is False
    # an agent with an eigenvalue in the open right half plane: A_eps is not Hurwitz at
    # eps = 1 (2 - 1 > 0), so W2 is not finite and no certificate exists
    w = certify_w2.certify_W2(np.array([[2.0]]), builtin_graph("path:2"))
    assert not w.proved and not np.isfinite(w.upper)
