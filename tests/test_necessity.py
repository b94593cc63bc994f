"""The nec.* claims say which model and graph witness them (proofs/necessity.py): the
selection's own model (or graph) when it fails the condition, a named built-in counterexample
when it satisfies it; a nec.* claim is never gated out by a failing cond.*, and no exception
escapes one. Negative controls: witness checks fed inputs that satisfy the condition report
no witness."""

import json
from pathlib import Path

import numpy as np
import pytest

from verify import claims
from verify.numerics import conditions
from verify.claims import Verdict
from verify.systems.graph_families import builtin_graph
from verify.systems.model import AgentModel, builtin_model
from verify.systems.model_io import load_model
from verify.report import to_json
from verify.claims.workspace import Selection, Workspace, default_cases
from proofs import necessity as nec
from proofs import necessity_modes as necm
from proofs import necessity_limits as necl
from proofs import necessity_disturbance as necd

DATA = Path(__file__).parent / "data" / "models"
NEC_IDS = ("nec.stabilizable", "nec.detectable", "nec.spanning_tree", "nec.closed_lhp",
           "nec.imE_in_imB", "nec.min_phase_left_invertible")

claims.load_all()


def workspace(model, graphs=("paper-N3",)):
    graphs = [builtin_graph(g) if isinstance(g, str) else g for g in graphs]
    return Workspace(Selection(model, graphs, default_cases([4.0], 0.0004)))


def run(claim_id, ws):
    result = claims.REGISTRY[claim_id].check(ws)
    json.loads(to_json(result.to_dict()))  # strict JSON (allow_nan=False)
    return result


def fixture(name):
    return load_model(DATA / f"{name}.toml")


# ------------------------------------------------- the selection's model fails the condition


@pytest.mark.parametrize("model_name, claim_id", [
    ("cond_unstabilizable", "nec.stabilizable"),
    ("cond_undetectable", "nec.detectable"),
    ("cond_unstable", "nec.closed_lhp"),
    ("cond_E_outside_B", "nec.imE_in_imB"),
    ("cond_nonminphase", "nec.min_phase_left_invertible"),
    ("cond_not_left_invertible", "nec.min_phase_left_invertible"),
])
def test_witness_is_built_on_the_selections_failing_model(model_name, claim_id):
    model = fixture(model_name)
    result = run(claim_id, workspace(model))
    assert result.verdict is Verdict.HOLDS, result.reason
    d = result.details
    assert d["witness_source"] == "selection" and d["witness_model"] == model_name
    assert result.reason.startswith(f"witness: the selection's model '{model_name}'")
    if claim_id == "nec.min_phase_left_invertible":
        assert d["witness_graph"] is None and "no graph" in result.reason
    else:
        assert d["witness_graph"] == "paper-N3" and "'paper-N3'" in result.reason
    assert "since it fails" in result.reason


def test_own_uncontrollable_mode_is_the_users_exactly():
    model = fixture("cond_unstabilizable")
    result = run("nec.stabilizable", workspace(model))
    (case,) = result.cases
    assert case.extra["q"] == [0.0, 0.0, 1.0] and case.extra["eigenvalue"] == 0.0
    assert case.extra["mode"]["exact"] and case.extra["check"]["exact"]
    assert case.extra["witness_model"]["name"] == "cond_unstabilizable"
    assert result.rigor.value == "symbolic"


def test_own_unobservable_mode_is_the_users_exactly():
    result = run("nec.detectable", workspace(fixture("cond_undetectable")))
    (case,) = result.cases
    assert case.extra["v"] == [0.0, 0.0, 1.0] and case.extra["check"]["exact"]


def test_own_complex_uncontrollable_mode():
    # An uncontrollable oscillator (modes +-i) beside a controlled stable state: the witness
    # is the model's own complex left eigenvector, checked to rounding.
    model = AgentModel("uncontrollable-oscillator", [[0, 1, 0], [-1, 0, 0], [0, 0, -1]],
                       [[0], [0], [1]], None, [[0], [0], [1]])
    assert conditions.stabilizable(model.A, model.B).holds is False
    result = run("nec.stabilizable", workspace(model))
    assert result.verdict is Verdict.HOLDS, result.reason
    assert result.details["witness_source"] == "selection"
    (case,) = result.cases
    assert case.extra["eigenvalue"] == pytest.approx([0.0, 1.0])
    assert not case.extra["check"]["exact"] and case.extra["check"]["witness"]
    assert result.rigor.value == "numerical"


def test_own_unstable_model_with_axis_modes_is_certified_by_a_shift():
    # eig(A) = {0, 0, 1/2}: at small epsilon the loop keeps eigenvalues near the axis, which
    # the plain certificate cannot decide; the shifted one certifies Re > s > 0.
    model = AgentModel("chain+unstable", [[0, 1, 0], [0, 0, 0], [0, 0, 0.5]],
                       [[0, 0], [1, 0], [0, 1]], [[1, 0, 0]], [[0, 0], [1, 0], [0, 1]])
    result = run("nec.closed_lhp", workspace(model))
    assert result.verdict is Verdict.HOLDS, result.reason
    assert result.details["witness_model"] == "chain+unstable"
    shift = result.tolerance["certificate_shift"]
    assert 0 < shift < 0.5
    small = result.details["epsilon_cases"]
    assert all(c["status"] == "unstable" and c["certificate_shift"] == shift for c in small)


def test_closed_lhp_reason_lists_only_the_certified_epsilons(monkeypatch):
    # a certificate that cannot decide eps = 0.1 (as a user's weights once made it): the
    # reason names only the eps certified unstable, and says which were not
    real = necl._epsilon_case

    def undecided_at_a_tenth(model, P, graph, eps, tol, expect_unstable, shift=0.0):
        case = real(model, P, graph, eps, tol, expect_unstable, shift)
        if expect_unstable and eps == 0.1:
            case.extra.update(status="undecided", unstable_count=None)
            case.verdict = Verdict.INCONCLUSIVE
        return case

    monkeypatch.setattr(necl, "_epsilon_case", undecided_at_a_tenth)
    result = run("nec.closed_lhp", workspace(builtin_model("oscillator"), [
        builtin_graph("ring:4")]))
    assert result.verdict is Verdict.HOLDS, result.reason
    assert "ring:4*0.1" not in result.reason.split("certified Hurwitz")[0].split(
        "not certified")[0]
    assert "certified unstable at ring:4*0.01, ring:4*0.001, ring:4*0.0001" in result.reason
    assert "at eps = 0.1 not certified on every graph" in result.reason
    assert "None" not in result.reason


def test_closed_lhp_skips_a_scaling_that_leaves_the_weight_range():
    # a weight of 1e15 is within the input range; eps = 10, 100 would leave it: those
    # scalings are not tried (information only), and no input error leaks into the claim
    from verify.systems.graph import Graph

    g = Graph.from_edges(3, [(2, 1, 1e15), (3, 2, 1.0)], name="wide")
    result = run("nec.closed_lhp", workspace(builtin_model("paper"), [g]))
    assert result.verdict is Verdict.HOLDS, result.reason
    assert "expected a weight" not in result.reason
    large = result.details["large_epsilon_information"]
    assert len(large) == 2 and all("not tried" in str(c) for c in large)


def test_closed_lhp_one_certified_epsilon_witnesses_the_graph():
    """A user's graph (weights 1, 2.5, 0.5, 1, 3) puts an eigenvalue of the scaled loop
    exactly at the certificate's shift for eps = 0.1, so that eps cannot be decided; the
    smaller eps are certified unstable, which is all the argument needs: the claim holds,
    and the undecided eps is recorded, not counted."""
    from verify.systems.graph import Graph

    g = Graph.from_edges(5, [(2, 1, 1.0), (3, 2, 2.5), (4, 2, 0.5), (4, 3, 1.0), (5, 4, 3.0)],
                         name="user-tree")
    model = AgentModel("unstable", [[1.0, 1.0], [0.0, -1.0]], [[0.0], [1.0]], [[1.0, 0.0]],
                       [[0.0], [1.0]])
    result = run("nec.closed_lhp", workspace(model, [g]))
    assert result.verdict is Verdict.HOLDS, result.reason
    case, = result.cases
    assert case.extra["exact"]                       # witnessed exactly
    # the float certificates beside it: the smaller eps certified unstable, 0.1 undecided
    assert sum(c["status"] == "unstable" for c in result.details["epsilon_cases"]) >= 2
    assert necl._per_graph_witness([necl.Case(**{k: v for k, v in c.items() if k in (
        "graph", "rho", "delta", "lhs", "rhs")}, verdict=Verdict.HOLDS, extra=c)
        for c in result.details["epsilon_cases"]])[0].extra["unstable_at"]
    # negative control: with no epsilon certified unstable the graph is not witnessed
    mine = [dict(c, status="undecided") for c in result.details["epsilon_cases"]]
    from verify.claims import Case as C
    fake = [C(c["graph"], 1.0, None, None, None, Verdict.INCONCLUSIVE, extra={
        "base_graph": "user-tree", "epsilon": c["epsilon"], "status": "undecided",
        "reason": "undecided"}) for c in mine]
    assert necl._per_graph_witness(fake)[0].verdict is Verdict.INCONCLUSIVE


def test_E_outside_B_witness_plateaus_while_its_projection_decays():
    result = run("nec.imE_in_imB", workspace(fixture("cond_E_outside_B")))
    (case,) = result.cases
    assert case.extra["ratio_witness"] > nec.PLATEAU_RATIO > case.extra["ratio_control"]
    assert result.details["control_model"]["name"].startswith("cond_E_outside_B")
    assert case.extra["condition"]["holds"] is False


def test_not_left_invertible_witness_is_decided_by_mpmath():
    result = run("nec.min_phase_left_invertible",
                 workspace(fixture("cond_not_left_invertible")))
    for case in result.cases:
        assert "yes" not in case.extra["answers"]
        assert any(p.startswith("mpmath") for p in case.extra["answer_precision"])


# ------------------------------------------------ the selection's model satisfies the condition


@pytest.fixture(scope="module")
def paper_results():
    ws = workspace(builtin_model("paper"))
    return {cid: run(cid, ws) for cid in NEC_IDS}


def test_built_in_counterexample_is_named_when_the_model_satisfies_the_condition(
        paper_results):
    expected = {
        "nec.stabilizable": ("paper+uncontrollable(0)", "paper-N3"),
        "nec.detectable": ("paper+unobservable(0)", "paper-N3"),
        "nec.closed_lhp": ("paper+0.5I", "paper-N3"),
        "nec.imE_in_imB": ("double-integrator, E = e1", "paper-N3"),
        "nec.min_phase_left_invertible": ("double-integrator, C = [-1, 1]", None),
        "nec.spanning_tree": ("paper", "nospan:6:1"),
    }
    for cid, (model_name, graph_name) in expected.items():
        result = paper_results[cid]
        d = result.details
        assert result.verdict is Verdict.HOLDS, (cid, result.reason)
        assert d["witness_source"] == "built-in", cid
        assert d["witness_model"] == model_name and d["witness_graph"] == graph_name, cid
        assert result.reason.startswith("witness: "), cid
        assert f"'{model_name}'" in result.reason, cid
        if cid != "nec.spanning_tree":
            assert "since the selection's model satisfies" in result.reason, cid
    assert paper_results["nec.spanning_tree"].details["witness_model_source"] == "selection"
    assert "since every graph of the selection has one" in \
        paper_results["nec.spanning_tree"].reason


def test_the_selections_own_graph_without_a_spanning_tree_is_the_witness():
    ws = workspace(builtin_model("paper"), ("paper-N3", "nospan:5:1"))
    result = run("nec.spanning_tree", ws)
    assert result.verdict is Verdict.HOLDS, result.reason
    assert result.details["witness_source"] == "selection"
    assert result.details["witness_graphs"] == ["nospan:5:1"]
    assert {c.graph for c in result.cases} == {"nospan:5:1"}
    assert "the selection's graph 'nospan:5:1'" in result.reason


def test_graphs_without_a_spanning_tree_are_not_used_for_the_other_witnesses():
    ws = workspace(fixture("cond_unstabilizable"), ("paper-N3", "nospan:5:1"))
    assert nec.tree_graphs(ws, nec.IDENTITY_MAX_NODES)[0][0].name == "paper-N3"
    result = run("nec.stabilizable", ws)
    assert result.details["witness_graphs"] == ["paper-N3"]
    # only a graph without a spanning tree: the built-in one, and the reason says so
    ws = workspace(fixture("cond_unstabilizable"), ("nospan:5:1",))
    result = run("nec.stabilizable", ws)
    assert result.verdict is Verdict.HOLDS
    assert result.details["witness_graph"] == "paper-N3"
    assert "no graph of the selection qualifies" in result.reason and "nospan:5:1" in \
        result.reason


# -------------------------------------------------------------------------- negative controls


def test_no_own_mode_for_a_model_that_satisfies_the_condition():
    paper = builtin_model("paper")
    assert nec.own_modes(paper.A, paper.B, "left", workspace(paper).tol) == []
    assert nec.own_modes(paper.A, paper.C, "right", workspace(paper).tol) == []


def test_a_failing_models_mode_is_no_witness_on_a_model_that_satisfies_the_condition():
    # q = e3 is the uncontrollable mode of cond_unstabilizable; fed with the paper's model
    # (controllable, same A) it must not be reported as a witness, even with the numerical
    # tolerance of an own mode.
    bad = fixture("cond_unstabilizable")
    (mode,) = nec.own_modes(bad.A, bad.B, "left", workspace(bad).tol)
    graph = builtin_graph("paper-N3")
    assert necm.check_uncontrollable_mode(bad, mode["vector"], 0.0, graph)["witness"]
    paper = builtin_model("paper")
    check = necm.check_uncontrollable_mode(paper, mode["vector"], 0.0, graph, band=1e-3,
                                          mode_tol=1e-8)
    assert not check["witness"] and check["coupling"] == 1.0
    # a perturbed vector is no left eigenvector, whatever the tolerance used for own modes
    perturbed = mode["vector"] + 1e-4 * np.eye(3)[0]
    assert not necm.check_uncontrollable_mode(bad, perturbed, 0.0, graph, band=1e-3,
                                             mode_tol=1e-8)["witness"]


def test_a_stable_agent_is_not_certified_unstable_at_small_epsilon():
    # Negative control of nec.closed_lhp: A - I (Hurwitz) with its own P at eps = 1e-3.
    paper = builtin_model("paper")
    stable = AgentModel("paper-1I", paper.A - np.eye(3), paper.B, paper.C, paper.E)
    from verify.numerics import riccati

    P = riccati.solve_P_checked(stable).X
    case = necl._epsilon_case(stable, P, builtin_graph("paper-N3"), 1e-3, workspace(stable).tol,
                             True, shift=0.5)
    assert case.verdict is Verdict.INCONCLUSIVE and case.extra["status"] != "unstable"


def test_a_minimum_phase_model_admits_deltas():
    control = AgentModel("double-integrator, C = [1, 1]", nec.DI_A, nec.DI_B, nec.C_MINPHASE,
                         nec.DI_B)
    answers, _ = necd.decided_admissibility_table(control, (2.0,), nec.DELTA_GRID,
                                                 workspace(control).tol)
    assert "yes" in answers[2.0]


# --------------------------------------------------------- never gated out, never an exception


def test_nec_claims_run_when_the_condition_fails_in_a_full_run():
    ws = workspace(fixture("cond_unstabilizable"))
    results = {r.claim.id: r for r in claims.run_claims(
        claims.select(["cond.stabilizable", "nec.stabilizable", "nec.spanning_tree"]), ws)}
    assert results["cond.stabilizable"].verdict is Verdict.NOT_APPLICABLE
    for cid in ("nec.stabilizable", "nec.spanning_tree"):
        assert results[cid].verdict is Verdict.HOLDS, (cid, results[cid].reason)
        assert "hypothesis fails" not in results[cid].reason
    assert results["nec.stabilizable"].details["witness_source"] == "selection"
    for cid in NEC_IDS:
        assert not any(u.startswith("cond.") for u in claims.REGISTRY[cid].uses), cid


def test_an_unexpected_exception_is_an_internal_error_result(monkeypatch):
    def broken(*args, **kwargs):
        raise KeyError("boom")

    monkeypatch.setattr(necm, "tree_graphs", broken)
    result, = claims.run_claims([claims.REGISTRY["nec.stabilizable"]],
                                workspace(builtin_model("paper")), gate_hypotheses=False)
    assert result.verdict is Verdict.INCONCLUSIVE
    assert result.reason.startswith("internal error: KeyError")
    assert result.details["internal_error"] is True
