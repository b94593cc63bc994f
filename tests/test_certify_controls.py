"""Negative controls that only one proof step can reject (issue 17): each passes every float
screen and every earlier step, so that removing or weakening the step under test makes the
test fail (the mutants that survived before: the ball proof at W2's piece ends, the Gramian
residual term of the H2 enclosure, the backward-error terms of Rump's bound at n > 40), and
the chain's exactness (C'C formed from the exact C, balancing scales that are powers of two)."""

import numpy as np
import pytest
import scipy.linalg as sla

from verify import certify
from verify.certify import certify_norms, certify_w2
from verify.numerics import norms
from verify.core.errors import ProofLimit
from verify.systems.graph_families import builtin_graph
from verify.numerics.lyapunov import hurwitz_certificate
from verify.systems.model import builtin_model

pytest.importorskip("flint")


def test_w2_piece_refuses_a_level_the_float_screen_would_accept(monkeypatch):
    """A level 0.1 % below the norm at eps = 1, with the float screen fooled into accepting
    every candidate: only the ball proof at the piece's ends can refuse it."""
    graph = builtin_graph("paper-N3")
    A = builtin_model("paper").A
    fam = certify_w2.Family.network(A, graph)
    h1 = norms.hinf_norm(fam.float(1.0), fam.I, fam.I).lower
    monkeypatch.setattr(certify_w2, "_float_lmi_negative", lambda *args: True)
    ok, why = certify_w2._piece(fam, 0.9, 1.0, 0.999 * h1)
    assert ok is False, why
    # control: the same fooled screen at a level above the norm is proved
    assert certify_w2._piece(fam, 0.9, 1.0, 1.01 * h1)[0] is True


def test_h2_enclosure_widens_by_the_residual_of_a_wrong_gramian():
    """A float Gramian 1e-6 off (relative): the enclosure must still contain the closed form,
    which only the residual term's width can do (with it set to 0 the interval would sit on
    the wrong value, 5e-7 away)."""
    A = np.array([[0.0, 1.0], [-1.0, -0.6]])        # 1 / (s^2 + 0.6 s + 1)
    B = np.array([[0.0], [1.0]])
    C = np.array([[1.0, 0.0]])
    exact = 1 / (2 * np.sqrt(0.3))
    cert = hurwitz_certificate(A)
    W = sla.solve_continuous_lyapunov(A, -B @ B.T) * (1 + 1e-6)
    enc = certify_norms.gramian_enclosure(A, B, candidate=(cert, W))
    h = enc.h2(C)
    assert h.proved and h.lower <= exact <= h.upper
    assert h.upper - h.lower > 4e-7 * exact        # the residual term is what makes it wide
    # control: the exact Gramian gives a tight enclosure
    tight = certify_norms.gramian_enclosure(A, B).h2(C)
    assert tight.upper - tight.lower < 1e-12


def _singular_60(seed):
    """A 60 x 60 float matrix Q diag(1, ..., 1, 0) Q' whose float Cholesky succeeds: its exact
    smallest eigenvalue is of the size of the rounding (|lambda_min| < 1e-14), far below what
    Rump's criterion can prove at this size (~4e-13)."""
    rng = np.random.default_rng(seed)
    Q, _ = np.linalg.qr(rng.standard_normal((60, 60)))
    d = np.ones(60)
    d[-1] = 0.0
    M = (Q * d) @ Q.T
    return (M + M.T) / 2


def test_rump_does_not_prove_a_matrix_definite_only_by_the_rounding():
    """n = 60 > BALL_LDL_MAX: Rump's criterion alone decides, and only its backward-error and
    rounding terms keep it from proving a matrix whose float Cholesky succeeds although it is
    singular up to rounding."""
    found = 0
    for seed in range(20):
        M = _singular_60(seed)
        try:
            sla.cholesky(M - 1e-30 * np.eye(60))
        except np.linalg.LinAlgError:
            continue                                # a seed where float64 sees it: skip
        found += 1
        result = certify.positive_definite(M)
        assert result.holds is not True, result.reason
    assert found, "no seed made the float Cholesky succeed"
    # control: a clearly definite matrix of the same size is proved by Rump's criterion
    assert certify.positive_definite(_singular_60(0) + 1e-6 * np.eye(60)).holds is True


def test_tweinf_observer_matrix_uses_the_exact_C():
    """C'C of the proofs comes from the exact C in ball arithmetic: for C = [0.1, 0.3] the
    float product C'C is off the exact one, and the ball of C'C formed from C contains the
    exact value while the float product (taken as exact) does not."""
    from flint import arb, fmpq

    C = np.array([[0.1, 0.3]])
    Cb = certify.ball_matrix(C)
    exact = fmpq(*float(0.1).as_integer_ratio()) * fmpq(*float(0.3).as_integer_ratio())
    float_product = (C.T @ C)[0, 1]
    with certify.working_precision():
        ball = Cb.transpose() * Cb
        assert ball[0, 1].overlaps(arb(exact.p) / arb(exact.q))
        assert not ball[0, 1].contains(arb(float(float_product)))
    assert fmpq(*float(float_product).as_integer_ratio()) != exact


def test_balancing_scales_must_be_powers_of_two():
    assert np.array_equal(certify.powers_of_two([1.0, 0.5, 1024.0]), [1.0, 0.5, 1024.0])
    with pytest.raises(ProofLimit):
        certify.powers_of_two([1.0, 3.0])
    with pytest.raises(ProofLimit):
        certify.powers_of_two([0.0])
