"""Edge inputs a new user tried (issue 17's trial), each with the defect it showed: several
intervals of synchronization below rho*, a proof resting on a step the same run calls
undecided, a reason claiming uniqueness where there are two solutions, a claim gated by a
hypothesis it does not have, the Kronecker bound at N = 2, an undecided verdict with a
scope, are.P beyond the enumeration's size."""

import numpy as np
import scipy.linalg as sla

from verify import claims
from verify.claims import Rigor, Verdict
from verify.systems.graph import Graph
from verify.systems.graph_families import builtin_graph
from verify.systems.model import AgentModel, builtin_model
from verify.claims.workspace import Selection, Workspace, default_cases

claims.load_all()


def run(model, patterns, graph="paper-N3", rhos=(4.0,), delta=None):
    ws = Workspace(Selection(model, [builtin_graph(graph) if isinstance(graph, str) else graph],
                             default_cases(list(rhos), delta)))
    return {r.claim.id: r for r in claims.run_claims(claims.select(patterns), ws)}


def test_synchronization_on_two_intervals_is_stated_as_two():
    """A Jordan block at -0.01: A - rho BB'P is Hurwitz on (0, 8.63e-6] and beyond rho* =
    0.161028, not between. The corrected statement names both intervals, and the closed-form
    guess that lies outside the proved enclosure is not reported."""
    A = [[-0.01, 1, 0], [0, -0.01, 1], [0, 0, -0.01]]
    model = AgentModel("jordan", A, [[0], [0], [1]], [[1, 0, 0]], [[0], [0], [1]])
    res = run(model, ["thm1.rho_range"])["thm1.rho_range"]
    assert res.verdict is Verdict.VIOLATED and res.rigor is Rigor.CERTIFIED
    text = res.details["corrected_statement"]
    assert "(0, 8.63" in text and "(0.161027833" in text and "infinity)" in text
    lo, hi = res.details["certification"]["rho_star_enclosure"]
    guess = res.details.get("closed_form_guess")
    assert guess is None or lo <= guess["value"] <= hi
    # the witness is the proved one (A - rho BB'P not Hurwitz), not a float grid case
    assert res.witness["graph"] == "every graph" and res.witness["proof"]["proved"]
    # second way: the float eigenvalues on each side
    A, B = np.array(A, float), np.array([[0], [0], [1.0]])
    P = sla.solve_continuous_are(A, B, np.eye(3), np.eye(1))
    for rho, stable in ((1e-6, True), (0.01, False), (0.2, True)):
        assert bool(np.linalg.eigvals(A - rho * B @ B.T @ P).real.max() < 0) is stable


def test_a_proof_never_rests_on_a_step_the_run_calls_undecided():
    """E = 0: thm1.theta0's strict inequality degenerates (it is 0), so the corrected bound's
    argument is not proved in this run, and thm1.almost is numerical, not certified; no
    division by zero anywhere (exit code 4 before)."""
    model = AgentModel("zero-E", [[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    out = run(model, ["thm1", "thm1.corrected"])
    assert not any(claims.is_internal_error(r) for r in out.values())
    assert out["thm1.theta0"].verdict is not Verdict.HOLDS
    almost = out["thm1.almost"]
    assert almost.verdict is Verdict.HOLDS and almost.rigor is Rigor.NUMERICAL
    arg = almost.cases[0].extra["corrected_argument"]
    assert not arg["proved"] and any("thm1.theta0" in m for m in arg["missing"])


def test_several_positive_definite_solutions_are_not_called_unique():
    """A fast scalar agent at delta = auto: (arespecial3) has two positive definite solutions
    at the case's delta (15 Q^2 - 2e4 Q + 1 = 0 has two positive roots); the reason says so."""
    model = AgentModel("fast", [[-1e4]], [[1.0]], [[1.0]], [[1.0]])
    res = run(model, ["are.Q"])["are.Q"]
    several = [c for c in res.cases if c.extra.get("positive_definite_solutions", 1) > 1]
    if several:
        assert "exactly one" not in res.reason and "smaller delta" in res.reason
    else:
        assert "the only positive definite solution" in res.reason


def test_a_proof_using_a_numerical_step_is_numerical():
    """The blueprint rule: thm2.sync uses are.Q; where are.Q is numerical, thm2.sync is not
    certified even though its own cases are proved."""
    model = AgentModel("fast", [[-1e4]], [[1.0]], [[1.0]], [[1.0]])
    out = run(model, ["thm2.sync"])
    if out["are.Q"].rigor is Rigor.NUMERICAL:
        sync = out["thm2.sync"]
        assert sync.rigor is Rigor.NUMERICAL and "are.Q" in sync.reason
        assert "withdrawn" in sync.details["certification"]


def test_the_T3_B_bound_does_not_need_E_in_im_B():
    paper = builtin_model("paper")
    model = AgentModel("E-off", paper.A, paper.B, paper.C, [[1e-13], [0.0], [1.0]])
    out = run(model, ["thm1.h2_T3_B", "thm1.h2_T3_PiBX", "cond.imE_in_imB"])
    assert out["cond.imE_in_imB"].verdict is Verdict.NOT_APPLICABLE
    assert out["thm1.h2_T3_PiBX"].verdict is Verdict.NOT_APPLICABLE
    assert out["thm1.h2_T3_B"].verdict is Verdict.VIOLATED      # the paper's bound, as before


def test_the_kronecker_bound_holds_at_two_agents():
    """N = 2: N I - Pi Pi' = [0] (no eigenvalue N - 1): the structural proof must hold."""
    from proofs.theorem1 import _kronecker_bound_proof

    g = Graph.from_edges(2, [(2, 1, 1.0)], name="two")
    proof = _kronecker_bound_proof(g, np.array([[1.0]]))
    assert proof["holds"] and proof["Pi_Pi_T_equals_I_plus_11T_exact"] is True
    assert _kronecker_bound_proof(builtin_graph("paper-N3"), np.array([[1.0]]))["holds"]


def test_an_undecided_statement_has_no_scope():
    model = AgentModel("fast", [[-1e4]], [[1.0]], [[1.0]], [[1.0]])
    out = run(model, ["thm1"])
    assert out["thm1"].verdict is Verdict.INCONCLUSIVE and out["thm1"].proof_scope is None


def test_are_P_beyond_the_enumeration_size_is_unique_by_the_theorem():
    """n = 7 (a chain of integrators): the enumeration of every solution (n <= 6) is not run;
    uniqueness is the theorem's, and are.P holds."""
    n = 7
    A = np.diag(np.ones(n - 1), 1)
    B = np.zeros((n, 1))
    B[-1] = 1.0
    model = AgentModel("chain7", A, B, np.eye(n)[:1], B)
    res = run(model, ["are.P"])["are.P"]
    assert res.verdict is Verdict.HOLDS, res.reason
    assert "unique by the theorem" in res.reason
