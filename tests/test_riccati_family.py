"""(arespecial3) for every rho >= 1 at once (verify.certify.certify_riccati_family).

The scaling Q = D Qs D is checked against the float solver at several (rho, delta) (the
solution of the unscaled equation, mapped back, lies in the proved enclosure); each of the
three steps (Krawczyk's enclosure, Qs > 0, the observer Hurwitz) has a negative control that
only it rejects; and a model that is not an integrator chain is never proved.
"""

import numpy as np
import pytest
from flint import arb_mat

from verify import certify
from verify.certify import certify_riccati_family as family
from verify.numerics import riccati
from verify.systems.model import AgentModel, builtin_model


def chain(n, C=None):
    e_n = np.eye(n)[:, -1:]
    return AgentModel(f"{n}-chain", np.eye(n, k=1), e_n,
                      np.eye(n)[:1, :] if C is None else C, e_n)


@pytest.fixture(scope="module")
def paper_proof():
    return family.prove_existence_for_every_rho(builtin_model("paper"))


def test_the_paper_model_is_proved_for_every_rho(paper_proof):
    assert paper_proof.proved and paper_proof.n == 3 and paper_proof.eta in family.ETAS
    assert paper_proof.to_dict()["delta_bound"].startswith("(eta / rho^2)^(n/2)")
    # a wider box is tried first and fails: the widest that proves is the one reported
    assert family.ETAS.index(paper_proof.eta) > 0
    assert len(paper_proof.tried) == family.ETAS.index(paper_proof.eta) + 1


A3, C3, E3 = np.eye(3, k=1), np.eye(3)[:1, :], np.eye(3)[:, -1:]


def scaled_solution(rho, delta):
    """The float stabilizing solution of the scaled equation at this (rho, delta)'s Delta."""
    eps = delta ** (1 / 3)
    Delta = rho ** 2 * np.diag([eps ** 6, eps ** 4, eps ** 2])
    return riccati._stable_subspace_solution(A3.T, C3.T @ C3 - Delta, E3 @ E3.T)


@pytest.mark.parametrize("rho", [1.0, 3.0, 40.0])
def test_the_scaled_solution_at_a_proved_delta_lies_in_the_enclosure(paper_proof, rho):
    delta = 0.5 * paper_proof.delta_bound(rho)
    Qs = scaled_solution(rho, delta)
    mid, rad = certify.mid_rad(paper_proof.enclosure.X)
    assert np.all(np.abs(Qs - mid) <= rad + 1e-12 * np.abs(mid).max())


@pytest.mark.parametrize("rho, delta", [(1.0, 1e-3), (2.0, 1e-2), (1.5, 4e-4)])
def test_the_scaling_maps_the_unscaled_solution(rho, delta):
    """Second way, independent of the scaling's algebra: D Qs D against the float solver of
    (arespecial3) itself, where float64 can still solve it (delta not tiny)."""
    _, D = family.scaling(3, delta)
    Q = riccati.solve_Q(builtin_model("paper"), rho, delta).X
    assert np.allclose(D @ scaled_solution(rho, delta) @ D, Q, rtol=1e-7,
                       atol=1e-9 * np.abs(Q).max())


@pytest.mark.parametrize("rho", [1.0, 30.0])
def test_the_scaled_back_solution_solves_arespecial3_at_a_tiny_delta(paper_proof, rho):
    """At the proved range's tiny delta, where float64 cannot solve (arespecial3): Q = D Qs D
    in 50 digits puts the residual of (arespecial3) itself below 1e-12 of its terms."""
    import mpmath

    delta = 0.5 * paper_proof.delta_bound(rho)
    Qs = scaled_solution(rho, delta)
    with mpmath.workdps(50):
        d = mpmath.mpf(delta)
        eps = mpmath.cbrt(d)
        Dm = mpmath.diag([eps ** mpmath.mpf(2.5) * eps ** -i for i in range(3)])
        Q = Dm * mpmath.matrix(Qs.tolist()) * Dm
        A, C, E = (mpmath.matrix(M.tolist()) for M in (A3, C3, E3))
        terms = [Q * A.T + A * Q, E * E.T, -(Q * C.T * C * Q) / d ** 2, rho ** 2 * Q * Q]
        F = terms[0] + terms[1] + terms[2] + terms[3]
        size = max(mpmath.mnorm(T, 1) for T in terms)
        assert mpmath.mnorm(F, 1) < 1e-12 * size


def test_a_delta_outside_the_proved_range_is_not_claimed(paper_proof):
    # the bound is (eta / rho^2)^(3/2): it shrinks like rho^-3, never grows
    assert paper_proof.delta_bound(10.0) == pytest.approx(paper_proof.delta_bound(1.0) / 1e3)


def test_models_other_than_an_integrator_chain_are_not_proved():
    for model in (chain(2, C=np.array([[1.0, 1.0]])),          # another output
                  AgentModel("damped", [[0.0, 1.0], [0.0, -1.0]], [[0.0], [1.0]],
                             [[1.0, 0.0]], [[0.0], [1.0]]),
                  chain(3, C=np.eye(3)[1:2, :])):
        proof = family.prove_existence_for_every_rho(model)
        assert not proof.proved and "integrator chain" in proof.reason
    assert family.prove_existence_for_every_rho(chain(1)).proved
    assert family.prove_existence_for_every_rho(chain(2)).proved


def test_krawczyk_rejects_a_box_too_wide():
    # Delta = 1 in the box at n = 1 makes C'C - Delta = 0: no solution for that member
    enc, why = family.prove_box(1, 1.0)
    assert enc is None and "Krawczyk" in why


def test_definiteness_rejects_an_enclosed_solution_that_is_not_positive_definite():
    # Krawczyk encloses the anti-stabilizing solution started from it; only Qs > 0 fails
    n, eta = 3, 1e-4
    A = np.eye(n, k=1)
    G = np.eye(n)[:, :1] @ np.eye(n)[:1, :] - np.eye(n) * eta / 2
    q = np.eye(n)[:, -1:] @ np.eye(n)[-1:, :]
    solutions, _ = riccati.all_symmetric_solutions(A.T, G, q)
    indefinite = [X for X in solutions if np.linalg.eigvalsh(X).min() < 0]
    assert indefinite
    for X in indefinite:
        enc, why = family.prove_box(n, eta, X)
        assert enc is None and "Qs > 0 not proved" in why
    assert family.prove_box(n, eta)[0] is not None


def test_the_observer_step_rejects_a_positive_definite_matrix_that_does_not_stabilize():
    # A - X e1 e1' has characteristic polynomial s^2 + x11 s + x12: X > 0 with x12 < 0
    X = arb_mat([[1.0, -0.5], [-0.5, 1.0]])
    assert certify.positive_definite(X).holds
    assert not family.observer_stable(X).proved
    assert family.observer_stable(arb_mat([[1.0, 0.5], [0.5, 1.0]])).proved


@pytest.mark.parametrize("n", [1, 3])
def test_the_family_data_are_exactly_the_box_of_delta(n):
    """G's members are C'C - diag(Delta) for Delta in [0, eta]^n and no other: the corners
    and the center inside, a Delta just outside (either side) not; a = A', q = e_n e_n'."""
    from flint import arb

    eta = 1e-3
    a, G, q = family._family_data(n, eta)
    assert np.array_equal(certify.mid_rad(a)[0], np.eye(n, k=1).T)
    assert np.array_equal(certify.mid_rad(q)[0], np.eye(n)[:, -1:] @ np.eye(n)[-1:, :])
    cc = np.eye(n)[:, :1] @ np.eye(n)[:1, :]
    for i in range(n):
        for j in range(n):
            if i != j:
                assert G[i, j] == 0
        for delta in (0.0, eta / 2, eta):
            assert G[i, i].contains(arb(cc[i, i] - delta))
        for delta in (-eta / 10, 1.1 * eta):
            assert not G[i, i].contains(arb(cc[i, i] - delta))
