"""The are.P / are.Q claims and the solvers behind them: casadi, mpmath, enumeration."""

import numpy as np
import pytest

from verify import claims
from verify.numerics import riccati, riccati_casadi, riccati_mp
from verify.claims import Case, Verdict
from verify.systems.graph_families import builtin_graph
from verify.systems.model import builtin_model
from verify.claims.workspace import Selection, Workspace, default_cases

from conftest import make_model


claims.load_all()


def workspace(model, rhos=(4.0,), delta=0.0004):
    return Workspace(Selection(model, [builtin_graph("paper-N3")],
                               default_cases(list(rhos), delta)))


def test_are_P_holds_on_the_paper_model(paper):
    result = claims.REGISTRY["are.P"].check(workspace(paper))
    assert result.verdict is Verdict.HOLDS
    (case,) = result.cases
    assert case.extra["symmetric_solutions"] == 4
    assert case.extra["positive_definite_solutions"] == 1
    assert case.extra["casadi"]["agreement"] < 1e-10


def test_are_P_not_applicable_without_stabilizability():
    model = make_model([[1.0, 0.0], [0.0, -1.0]], [[0.0], [1.0]])
    assert claims.REGISTRY["are.P"].check(workspace(model)).verdict is Verdict.NOT_APPLICABLE


@pytest.mark.parametrize("rho", [4.0, 6.0, 10.0])
def test_are_Q_paper_cases(paper, rho):
    result = claims.REGISTRY["are.Q"].check(workspace(paper, [rho]))
    assert result.verdict is Verdict.HOLDS
    (case,) = result.cases
    assert case.extra["precision"] == "float64"
    assert case.extra["symmetric_solutions"] == 4
    assert case.extra["positive_definite_solutions"] == 1
    assert case.extra["casadi"]["agreement"] < 1e-6
    assert case.extra["delta_over_delta_max"] < 1


def test_are_Q_beyond_delta_max_is_not_applicable(paper):
    # Negative control: delta = 0.01 exceeds delta_max(4) ~ 0.0062.
    result = claims.REGISTRY["are.Q"].check(workspace(paper, [4.0], 0.01))
    assert result.verdict is Verdict.NOT_APPLICABLE
    assert "hypothesis fails" in result.reason


def test_are_Q_two_positive_definite_solutions_then_unique_for_smaller_delta():
    # A = -1, C = 1, E = 1/2 at rho = 2 and delta = 1/sqrt(3) gives G = delta^-2 - rho^2 = -1,
    # and 2(-1)x + x^2 + 1/4 = 0 has the two positive roots 1 +- sqrt(3)/2: not unique at this
    # delta; the paper's claim is existential ("delta small enough"), and a smaller delta
    # (G > 0) makes it unique, so the claim holds with the note.
    model = make_model([[-1.0]], [[1.0]], [[1.0]], [[0.5]])
    result = claims.REGISTRY["are.Q"].check(workspace(model, [2.0], 1 / np.sqrt(3)))
    (case,) = result.cases
    assert case.extra["positive_definite_solutions"] == 2
    assert case.extra["unique_below_delta"] < 1 / np.sqrt(3)
    assert result.verdict is Verdict.HOLDS
    roots = sorted(np.linalg.eigvalsh(s)[0] for s in riccati.all_symmetric_solutions(
        *riccati.care_data_Q(model, 2.0, 1 / np.sqrt(3)))[0])
    assert roots == pytest.approx([1 - np.sqrt(3) / 2, 1 + np.sqrt(3) / 2], rel=1e-10)


def test_are_Q_uniqueness_never_restored_is_inconclusive(monkeypatch):
    # Negative control of the machinery: if no delta of the search made Q_rho > 0 unique, the
    # existential claim ("there exists delta small enough") would not hold; a finite search
    # cannot refute it either, so the verdict is inconclusive (never holds).
    from proofs import riccati as proof

    model = make_model([[-1.0]], [[1.0]], [[1.0]], [[0.5]])
    monkeypatch.setattr(proof, "_unique_below", lambda *args: None)
    result = claims.REGISTRY["are.Q"].check(workspace(model, [2.0], 1 / np.sqrt(3)))
    assert result.verdict is Verdict.INCONCLUSIVE
    assert "cannot turn into a refutation" in result.reason


def test_are_P_two_positive_definite_solutions_would_be_violated():
    # are.P is not existential: a second positive definite solution refutes "the unique P"
    from proofs import riccati as proof

    case = Case(None, None, None, 0.0, 1.0, Verdict.HOLDS, extra={"reason": "P > 0"})
    out = proof._apply_extra_checks(case, 4, 2, True, None)
    assert out.verdict is Verdict.VIOLATED


def test_are_Q_mimo4_two_positive_definite_solutions_at_every_searched_delta():
    # mimo4 (invariant zero at -1): two positive definite solutions at delta_max/2 (the second
    # mirrors the zero to +1), and, in high precision, at every delta / 10^k of the search.
    # float64 alone loses solutions at delta = 3e-5 and would call Q_rho unique there (an
    # earlier version did): the search confirms a count of one in mpmath before believing it.
    result = claims.REGISTRY["are.Q"].check(workspace(builtin_model("mimo4"), [4.0], "auto"))
    (case,) = result.cases
    assert case.extra["positive_definite_solutions"] == 2
    assert result.verdict is Verdict.INCONCLUSIVE
    assert case.extra["unique_below_delta"] is None
    assert "at every delta / 10^k" in case.extra["reason"]


def test_float64_enumeration_loses_mimo4_solutions_that_mpmath_finds():
    from proofs import riccati as proof
    from verify.numerics import riccati_mp

    model, rho, d = builtin_model("mimo4"), 4.0, 3.02494e-05
    sols, mp_complete = riccati_mp.all_symmetric_solutions_mp(model, rho, d)
    positive = [s for s in sols if np.linalg.eigvalsh(np.asarray(s, float))[0] > 0]
    assert mp_complete and len(sols) == 8 and len(positive) == 2
    assert not proof._confirmed_unique(model, rho, d)
    # the float64 count there is not trusted either way: the search no longer depends on it
    assert proof._unique_below(model, rho, d * 10) is None


def test_are_Q_high_precision_beyond_float64(paper):
    # At rho = 1000, delta_max ~ (sqrt(2) - 1) rho^-3: float64 cannot decide, mpmath does.
    ws = workspace(paper, [1000.0], "auto")
    result = claims.REGISTRY["are.Q"].check(ws)
    (case,) = result.cases
    assert result.verdict is Verdict.HOLDS
    assert case.extra["precision"].startswith("mpmath")
    assert case.extra["delta_max"] == pytest.approx((np.sqrt(2) - 1) / 1000**3, rel=1e-4)


def test_enumeration_counts_match_casadi_multistart(paper):
    a, G, q = riccati.care_data_Q(paper, 4.0, 0.0004)
    sols, complete = riccati.all_symmetric_solutions(a, G, q)
    ref = riccati.solve_Q_checked(paper, 4.0, 0.0004).X
    roots = riccati_casadi.multistart_roots(a, G, q, np.sqrt(np.diag(ref)), starts=40)
    assert complete and len(sols) == 4
    # every casadi root is one of the enumerated solutions
    for r in roots:
        assert min(np.linalg.norm(r - s, 2) / np.linalg.norm(s, 2) for s in sols) < 1e-6
    # and each enumerated solution solves the equation
    for s in sols:
        F = a.T @ s + s @ a - s @ G @ s + q
        assert np.linalg.norm(F, 2) <= 1e-8 * (np.linalg.norm(s @ G @ s, 2) + 1)


def test_casadi_newton_residual_and_refusal(paper):
    a, G, q = riccati.care_data_P(paper)
    # From a stabilizing start (B'X0 = [1, 3, 3]: A - BB'X0 has (s + 1)^3) Newton is
    # Kleinman's iteration and converges to the stabilizing solution.
    X0 = np.array([[10.0, 1.0, 1.0], [1.0, 10.0, 3.0], [1.0, 3.0, 3.0]])
    sol = riccati_casadi.newton(a, G, q, X0)
    assert sol.converged and sol.relative_residual < 1e-12
    assert np.allclose(sol.X, riccati.solve_P(paper).X, rtol=1e-10)
    # From X0 = 0 the Jacobian (the Lyapunov operator of A) is singular: refused, not returned
    # as an answer.
    bad = riccati_casadi.newton(a, G, q, np.zeros((3, 3)))
    assert not bad.converged


def test_mpmath_solution_matches_float64_and_certifies(paper):
    mp_sol = riccati_mp.solve_Q_mp(paper, 6.0, 0.0004)
    f64 = riccati.solve_Q_checked(paper, 6.0, 0.0004)
    assert np.linalg.norm(mp_sol.X - f64.X, 2) / np.linalg.norm(f64.X, 2) < 1e-7
    assert mp_sol.agreement_digits > 40 and mp_sol.decay_bound > 0
    # the second precision confirms: residual at 60 digits is tiny
    assert mp_sol.relative_residual < 1e-50


def test_delta_max_mp_agrees_with_float64(paper):
    assert riccati_mp.delta_max_mp(paper, 4.0, rel_precision=1e-5) == pytest.approx(
        riccati.delta_max(paper, 4.0), rel=1e-4)


def test_the_flint_eigenproblem_gives_mpmaths_stable_subspace(paper, monkeypatch):
    """riccati_mp._eig (flint's acb_mat.eig, in C) against mpmath's own eig: the same
    stabilizing solution to the working precision; and the fallback to mpmath where flint
    fails is taken (the same solution again)."""
    import flint
    import mpmath as mp

    with mp.workdps(60):
        a, G, q = riccati_mp._data(paper, 10.0, 0.0004)
        fast = riccati_mp._stable_subspace(a, G, q)
        monkeypatch.setattr(riccati_mp, "_eig", lambda H: mp.eig(H))
        slow = riccati_mp._stable_subspace(a, G, q)
        assert mp.mnorm(fast - slow, 1) / mp.mnorm(slow, 1) < mp.mpf(10) ** -40
        monkeypatch.undo()

        class Refusing:
            def __init__(self, entries):
                pass

            def eig(self, **kw):
                raise ValueError("failed to converge")

        monkeypatch.setattr(flint, "acb_mat", Refusing)
        fallback = riccati_mp._stable_subspace(a, G, q)
        assert mp.mnorm(fallback - slow, 1) / mp.mnorm(slow, 1) < mp.mpf(10) ** -40
