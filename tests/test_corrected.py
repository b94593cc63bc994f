"""The corrected Theorems 1 and 2 (proofs.corrected), the limits decided by argument
(proofs.almost) and the lower bound that refutes a limit (verify.certify.certify_lower): each
headline number two ways, with negative controls only these steps reject."""

import numpy as np
import pytest
import scipy.linalg as sla

from proofs import corrected
from verify.certify import certify_lower
from verify import claims
from verify.numerics import norms
from verify.claims import Rigor, Verdict
from verify.systems.graph_families import builtin_graph
from verify.systems.model import AgentModel, builtin_model
from verify.claims.workspace import Selection, Workspace, default_cases

from conftest import make_model

claims.load_all()


@pytest.fixture(scope="module")
def ws():
    w = Workspace(Selection(builtin_model("paper"), [builtin_graph("paper-N3")],
                            default_cases([4.0], 0.0004)))
    claims.run_claims(claims.select(["thm1.corrected", "thm1.almost"]), w)
    return w


def test_corrected_theorem1_is_proved_for_every_rho(ws):
    res = ws.results["thm1.corrected"]
    assert res.verdict is Verdict.HOLDS and res.rigor is Rigor.CERTIFIED, res.reason
    assert res.proof_scope == "statement"
    arg = res.details["arguments"]["paper-N3"]
    lo, hi = arg["K_enclosure"]
    # second way: the float M_c (W2's sampled upper value) lies in the proved enclosure (W2's
    # 0.5 % gap is its width)
    assert lo <= arg["K_float"] * (1 + 1e-9) and arg["K_float"] <= hi * (1 + 1e-9)
    assert hi / lo - 1 < 0.01
    # every cross-checked case is below M_c / sqrt(rho), x-bar and the largest pair
    assert all(c.lhs < c.rhs for c in res.cases if c.lhs is not None)
    assert {c.extra["output"].split()[0] for c in res.cases} == {"x-bar", "pairwise"}


def test_the_first_term_of_the_corrected_bound_by_a_direct_norm(ws):
    """The trace bound ||T3^-1 (Pi kron BX)||_H2 <= ||Pi|| ||X|| sqrt((N-1) tr(P^-1) / rho),
    the step the paper takes with the norm of Theta0, against the H2 norm computed directly
    (and the paper's own, violated, version below it)."""
    model = builtin_model("paper").with_full_state()
    P = ws.P().X
    graph = builtin_graph("paper-N3")
    Pi = np.asarray(graph.pi(), float)
    X = np.linalg.pinv(model.B) @ model.E
    for rho in (1.0, 4.0, 1e3):
        Acl = np.kron(np.eye(2), model.A - rho * model.B @ model.B.T @ P)
        h2 = norms.h2_norm(Acl, np.kron(Pi, model.B @ X), np.eye(6), ws.tol).value
        bound = (np.linalg.norm(Pi, 2) * np.linalg.norm(X, 2)
                 * np.sqrt(2 * np.trace(np.linalg.inv(P)) / rho))
        assert h2 < bound
    paper = np.linalg.norm(Pi, 2) ** 2 * np.linalg.norm(X, 2) ** 2 \
        * np.linalg.norm(np.linalg.inv(P), 2) / 1e3
    assert h2 > paper                                 # the paper's bound fails at rho = 1e3


def test_a_constant_below_the_true_sup_is_rejected_by_the_cross_check(ws, monkeypatch):
    """Negative control: a 'proved' K smaller than sup sqrt(rho) H2 makes the cross-check
    fail: the corrected claim is not certified, and the limit decision calls the contradiction
    inconclusive instead of holding."""
    from proofs.almost import almost_case
    from proofs.theorem1_h2 import h2_series

    real = corrected.corrected_argument(ws, ws.graphs[0], "full")
    fake = dict(real, K=1e-3, proved=True)
    series = h2_series(ws, ws.graphs[0])
    case = almost_case(ws.graphs[0], series, fake)
    assert case.verdict is Verdict.INCONCLUSIVE and "contradicts" in case.extra["reason"]
    monkeypatch.setattr(corrected, "corrected_argument", lambda *a: fake)
    res = corrected.corrected_result(ws, "thm1.corrected", "full")
    assert res.verdict is Verdict.VIOLATED and res.rigor is not Rigor.CERTIFIED


def test_almost_holds_by_the_argument_and_the_ladder_agrees(ws):
    res = ws.results["thm1.almost"]
    assert res.verdict is Verdict.HOLDS and res.rigor is Rigor.CERTIFIED, res.reason
    case, = res.cases
    assert case.extra["corrected_argument"]["proved"]
    assert case.extra["cross_check"]["ladder"]["verdict"] == "holds"
    assert case.extra["decay_exponent"] == pytest.approx(0.5, abs=0.02)


def fast_agent():
    return AgentModel("fast-scalar", [[-1e4]], [[1.0]], [[1.0]], [[1.0]])


def test_a_fast_agent_is_not_refuted_by_a_flat_ladder():
    """A scalar agent with A = -1e4: the norm is flat over the whole ladder 1..1e6 and decays
    like rho^-1/2 only beyond (the crossover near 2e8). It used to be 'violated' from Aitken's
    extrapolation; the argument decides it holds, and the cross-check, extended past the
    crossover, sees the decay."""
    w = Workspace(Selection(fast_agent(), [builtin_graph("paper-N3")],
                            default_cases([4.0], None)))
    out = {r.claim.id: r for r in claims.run_claims(claims.select(["thm1.almost", "thm1"]), w)}
    res = out["thm1.almost"]
    assert res.verdict is Verdict.HOLDS, res.reason
    check = res.cases[0].extra["cross_check"]
    assert check["ladder"]["verdict"] != "holds"          # the ladder alone sees a plateau
    assert check["crossover_rho"] > 1e7
    rho, value = check["extended"][-1]
    assert value < 0.5 * res.cases[0].lhs                 # past the crossover it decays
    assert out["thm1"].verdict is not Verdict.VIOLATED


@pytest.mark.slow   # Protocol 2's delta_max searches on the ladder (~40 s)
def test_a_fast_agent_protocol_2_holds_too():
    w = Workspace(Selection(fast_agent(), [builtin_graph("paper-N3")],
                            default_cases([4.0], None)))
    out = {r.claim.id: r for r in claims.run_claims(claims.select(["thm2.almost", "thm2"]), w)}
    assert out["thm2.almost"].verdict is Verdict.HOLDS, out["thm2.almost"].reason
    assert out["thm2"].verdict is not Verdict.VIOLATED


# ------------------------------------------------------------------------- the lower bound


def e_outside():
    paper = builtin_model("paper")
    return make_model(paper.A, paper.B, paper.C, [[1.0], [0.0], [0.0]])


def test_the_lower_bound_holds_for_any_state_feedback():
    """Second way: for a single agent and any stabilizing u = -K x, ||(sI - A + BK)^-1 E||_H2
    (output the whole state) is at least sqrt(q), the bound of one impulse; high gains
    included. The network bound is sqrt(2 (N - 1) q)."""
    model = e_outside()
    bound = certify_lower.h2_lower_bound(model, 2)
    assert bound["proved"]
    q = bound["pair"] ** 2 / 2
    rng = np.random.default_rng(3)
    A, B, E = model.A, model.B, model.E
    for gain in (1.0, 1e2, 1e4):
        Q = np.diag(rng.uniform(0.5, 2.0, 3))
        P = sla.solve_continuous_are(A, B, gain * Q, np.eye(1))
        K = B.T @ P
        h2 = norms.h2_norm(A - B @ K, E, np.eye(3)).value
        assert h2 ** 2 >= q * (1 - 1e-9)
    net = certify_lower.h2_lower_bound(model, 5)
    assert net["value"] == pytest.approx(np.sqrt(2 * 4 * q), rel=1e-6)


def test_the_lower_bound_needs_E_outside_im_B_and_a_valid_certificate():
    assert certify_lower.h2_lower_bound(builtin_model("paper"), 3) is None   # E = B
    # negative control: X = 1.5 X_+ violates the Riccati inequality; nothing is proved
    beyond = certify_lower.h2_lower_bound(e_outside(), 3, shrink=-0.5)
    assert not beyond["proved"]
    # a part outside im B of 1e-13 gives a bound of that size: the norm does not tend to 0
    paper = builtin_model("paper")
    tiny = make_model(paper.A, paper.B, paper.C, [[1e-13], [0.0], [1.0]])
    b = certify_lower.h2_lower_bound(tiny, 3)
    assert b["proved"] and 1e-14 < b["value"] < 1e-11
