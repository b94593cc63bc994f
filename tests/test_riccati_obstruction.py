"""The exact obstruction to (arespecial3) at a zero in the closed right half plane
(verify.numerics.riccati_obstruction) and the proof of nec.min_phase_left_invertible it gives.

Each ratio |u|^2 / |x|^2 is checked against a hand computation; the identity the argument rests
on is checked numerically on random X > 0; the negative controls are the minimum-phase agent
(no obstruction), an agent whose obstruction covers only rho > 1.79 (the claim not proved by
the argument) and the boundary rho^2 = |u|^2 / |x|^2 (not covered).
"""

from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from proofs import necessity_disturbance as necd
from verify import claims
from verify.claims import Rigor, Verdict
from verify.claims.workspace import Selection, Workspace, default_cases
from verify.numerics.riccati_obstruction import ZeroObstruction, riccati_zero_obstruction
from verify.systems.graph_families import builtin_graph
from verify.systems.model import AgentModel
from verify.systems.model_io import load_model

DATA = Path(__file__).parent / "data" / "models"
DI_A, DI_E = [[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]]


def double_integrator(a):
    """C = [-a, 1]: transfer (s - a)/s^2, zero at s = a, kernel x = (1, a), u = a^2."""
    return AgentModel(f"double-integrator, C = [{-a:g}, 1]", DI_A, DI_E, [[-a, 1.0]], DI_E)


def test_the_built_in_witness_is_excluded_for_every_rho_above_one_over_sqrt2():
    found = riccati_zero_obstruction(DI_A, DI_E, [[-1.0, 1.0]])
    assert found.zero == "1" and found.left_invertible
    # hand computation: x = (1, 1), u = 1, |u|^2 / |x|^2 = 1/2
    assert found.rho_squared_bound == Fraction(1, 2)
    assert found.covers(1.0) and found.covers(0.71) and not found.covers(0.7)


def test_a_zero_at_two_is_excluded_only_above_rho_1_79():
    # negative control: x = (1, 2), u = 4 (up to scale), |u|^2 / |x|^2 = 16 / 5 > 1
    found = riccati_zero_obstruction(DI_A, DI_E, [[-2.0, 1.0]])
    assert found.zero == "2" and found.rho_squared_bound == Fraction(16, 5)
    assert not found.covers(1.0) and not found.covers(1.78) and found.covers(1.79)


def test_complex_zeros_use_the_hermitian_norms():
    # (s^2 - 2 s + 2) / s^3 on the triple integrator: zeros 1 +- i; by hand at z = 1 + i,
    # x = (1, z, z^2) / z^3 scaled so u = 1: |x|^2 = (1 + 2 + 4) / |z|^6 = 7/8
    A = [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]]
    E = [[0.0], [0.0], [1.0]]
    found = riccati_zero_obstruction(A, E, [[2.0, -2.0, 1.0]])
    assert found.rho_squared_bound == Fraction(8, 7)
    assert "I" in found.zero


def test_minimum_phase_agents_have_no_obstruction():
    assert riccati_zero_obstruction(DI_A, DI_E, [[1.0, 1.0]]) is None  # zero at -1
    assert riccati_zero_obstruction(DI_A, DI_E, [[0.5, 1.0]]) is None  # zero at -0.5
    paper = load_model(DATA / "paper.toml")
    assert riccati_zero_obstruction(paper.A, paper.E, paper.C) is None  # no zeros


def test_not_left_invertible_agents_are_tried_at_zero():
    m = load_model(DATA / "cond_not_left_invertible.toml")
    found = riccati_zero_obstruction(m.A, m.E, m.C)
    assert not found.left_invertible and found.zero == "0"
    # x = (0, 1), u = (-1, 0) by hand: the bound is 1, so rho = 1 itself is not covered
    assert found.rho_squared_bound == 1 and not found.covers(1.0) and found.covers(1.0001)


def test_the_boundary_is_not_covered():
    at_one = ZeroObstruction("1", ("1",), ("1",), Fraction(1), True)
    assert not at_one.covers(1.0) and at_one.covers(np.nextafter(1.0, 2.0))
    assert at_one.rho_bound > 1.0


@pytest.mark.parametrize("seed", range(5))
def test_the_identity_behind_the_argument(seed):
    # x^*(A'X + XA + XEE'X - delta^-2 C'C + rho^2 I) x
    #   = 2 Re(z) x^*Xx + |E'Xx - u|^2 + rho^2 |x|^2 - |u|^2   for A x + E u = z x, C x = 0
    rng = np.random.default_rng(seed)
    A3 = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]])
    E3, C3 = np.array([[0.0], [0.0], [1.0]]), np.array([[2.0, -2.0, 1.0]])
    z = 1 + 1j
    x = np.array([1, z, z ** 2]) / z ** 3
    u = np.array([1.0 + 0j])
    assert np.allclose(A3 @ x + E3 @ u, z * x) and np.allclose(C3 @ x, 0)
    G = rng.standard_normal((3, 3))
    X = G @ G.T + 0.1 * np.eye(3)
    rho, delta = rng.uniform(0.5, 3.0), rng.uniform(1e-3, 1.0)
    R = A3.T @ X + X @ A3 + X @ E3 @ E3.T @ X - C3.T @ C3 / delta ** 2 + rho ** 2 * np.eye(3)
    lhs = np.vdot(x, R @ x).real
    v = E3.T @ X @ x
    rhs = (2 * z.real * np.vdot(x, X @ x).real + np.linalg.norm(v - u) ** 2
           + rho ** 2 * np.linalg.norm(x) ** 2 - np.linalg.norm(u) ** 2)
    assert lhs == pytest.approx(rhs, rel=1e-10, abs=1e-12)


def workspace(model):
    return Workspace(Selection(model, [builtin_graph("paper-N3")], default_cases([4.0], 0.0004)))


def test_the_claim_is_proved_for_every_rho_by_the_argument():
    result = claims.REGISTRY["nec.min_phase_left_invertible"].check(
        workspace(load_model(DATA / "paper.toml")))
    assert result.verdict is Verdict.HOLDS and result.rigor is Rigor.SYMBOLIC
    assert result.proof_scope == claims.STATEMENT
    assert result.details["obstruction"]["rho_squared_bound"] == "1/2"
    assert result.details["control_obstruction"] is None
    assert "for every rho >= 1 and every delta > 0" in result.reason


def test_an_obstruction_from_a_bound_above_one_proves_the_claim_from_there():
    # the user's agent fails (c) with the zero at 2, whose obstruction covers rho > 1.79: the
    # statement (no Q_rho > 0 for large rho, from a bound the zero sets) is proved from there
    result = claims.REGISTRY["nec.min_phase_left_invertible"].check(
        workspace(double_integrator(2.0)))
    assert result.verdict is Verdict.HOLDS and result.rigor is Rigor.SYMBOLIC
    assert result.proof_scope == claims.STATEMENT
    assert result.details["obstruction"]["rho_squared_bound"] == "16/5"
    assert "for every rho > 1.78885 and every delta > 0 by the argument" in result.reason
    # the float grid agrees with the bound: Q_rho > 0 exists for some delta at rho = 1, which
    # the statement does not speak of, and for none at the rho the argument covers
    answers = {case.rho: case.extra["answers"] for case in result.cases}
    assert "yes" in answers[1.0]
    assert all("yes" not in answers[rho] for rho in answers if rho > 1.79)
    by_rho = {case.rho: case.extra["reason"] for case in result.cases}
    assert "only for rho > 1.78885, not at rho = 1 (Q_rho > 0 found here)" in by_rho[1.0]
    assert "below it (where the statement says nothing), Q_rho > 0 for some delta at rho = 1" \
        in result.reason


def test_a_zero_far_out_adds_a_rho_the_argument_covers():
    # the zero at 200: bound ~ 200, beyond MINPHASE_RHOS; the grid gains rho = 1000 so that
    # the cross-check reaches the range the statement speaks of
    result = claims.REGISTRY["nec.min_phase_left_invertible"].check(
        workspace(double_integrator(200.0)))
    rhos = [case.rho for case in result.cases]
    assert rhos[-1] == 1000.0 and max(necd.MINPHASE_RHOS) < 200.0
    assert result.verdict is Verdict.HOLDS and result.proof_scope == claims.STATEMENT
    assert "yes" not in result.cases[-1].extra["answers"]


def test_without_an_obstruction_a_grid_decides_nothing(monkeypatch):
    # negative control of the argument: with no exact obstruction (a zero with irrational
    # parts), "no Q_rho > 0 on the grid" is not "for large rho": inconclusive
    monkeypatch.setattr(necd, "riccati_zero_obstruction", lambda A, E, C: None)
    result = claims.REGISTRY["nec.min_phase_left_invertible"].check(
        workspace(load_model(DATA / "paper.toml")))
    assert result.verdict is Verdict.INCONCLUSIVE and result.rigor is Rigor.NUMERICAL
    assert necd.NO_GRID_PROOF in result.reason


def test_a_float_yes_against_the_argument_is_not_a_proof(monkeypatch):
    # fail closed: were the grid to find Q > 0 where the argument excludes it, the case is
    # undecided rather than held
    real = necd.decided_admissibility_table

    def with_a_yes(model, rhos, deltas, tol):
        answers, precisions = real(model, rhos, deltas, tol)
        answers[rhos[0]][0] = "yes"
        return answers, precisions

    monkeypatch.setattr(necd, "decided_admissibility_table", with_a_yes)
    result = claims.REGISTRY["nec.min_phase_left_invertible"].check(
        workspace(load_model(DATA / "paper.toml")))
    assert result.verdict is Verdict.INCONCLUSIVE


def chain(n, c):
    """The n-chain with E = e_n and output c: transfer (c_1 + c_2 s + ... + c_n s^(n-1)) / s^n."""
    return np.eye(n, k=1), np.eye(n)[:, -1:], np.array([c], float)


@pytest.mark.parametrize("c, zero, bound", [
    ([-0.5, 1.0], "1/2", Fraction(1, 20)),          # a non-integer zero: x = (4, 2), u = 1
    ([0.0, 1.0], "0", Fraction(0)),                 # on the axis: x = (1, 0), u = 0
    ([2.0, -3.0, 1.0], "1", Fraction(1, 3)),        # zeros 1 and 2: the smaller bound (1/3
                                                    # against 64/21 at 2) is the one kept
    ([2.0, -2.0, 0.0, -1.0, 1.0], "1", Fraction(1, 5))])  # (s - 1)(s^3 - 2): past a cubic
def test_the_obstruction_by_hand(c, zero, bound):
    found = riccati_zero_obstruction(*chain(len(c), c))
    assert found.zero == zero and found.rho_squared_bound == bound


def test_the_exact_size_limit_is_where_the_zero_polynomial_stops():
    from verify.numerics.conditions_exact import EXACT_MAX_ORDER

    at = EXACT_MAX_ORDER - 1                       # n + w = EXACT_MAX_ORDER: computed
    c = [0.0] * at
    c[0], c[1] = -1.0, 1.0                         # zero at 1
    assert riccati_zero_obstruction(*chain(at, c)) is not None
    c = c + [0.0]                                  # n + w = EXACT_MAX_ORDER + 1: not computed
    assert riccati_zero_obstruction(*chain(at + 1, c)) is None
