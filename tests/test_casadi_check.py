"""The casadi cross-check of are.P / are.Q (proofs/riccati.py ``_casadi_check``): the routes are
tried independent first (IPOPT, continuation, multistart), then Newton from the float64
reference; the route that produced the root is recorded; a root is accepted only when it
converged, is positive definite and its residual, recomputed here, is small; when every route
fails the record says why with ``agreement = None``, never a bare inf, and stays JSON."""

import json

import numpy as np
import pytest

from verify import claims
from verify.numerics import riccati, riccati_casadi
from verify.claims import Verdict
from verify.systems.graph_families import builtin_graph
from verify.systems.model import AgentModel, builtin_model
from verify.claims.workspace import Selection, Workspace, default_cases
from proofs import riccati as proof

claims.load_all()

#: A 4-state, 2-input agent (found by a seeded search over small integer models) on which, at
#: rho = 20 and delta = auto, the continuation leaves the positive definite branch, IPOPT's
#: starts find no positive definite root and the multistart finds none either: before the
#: fallback its case recorded ``agreement: inf`` and JSON output failed. (A, B) is
#: controllable, (C, A) observable, (A, E, C, 0) minimum phase; (arespecial3) has exactly one
#: positive definite solution there.
HARD = dict(A=[[0, 1, -1, -2], [0, -2, -1, 0], [2, 1, -2, 2], [2, -1, -2, 1]],
            B=[[-1, -1], [-1, -1], [0, 0], [1, 0]],
            C=[[1, -1, 1, -1], [1, -1, -1, 0]])
Q_ROUTES = ["continuation", "ipopt", "multistart", "newton_from_reference"]
P_ROUTES = ["ipopt", "multistart", "newton_from_reference"]


def hard_model():
    return AgentModel("casadi-hard", HARD["A"], HARD["B"], HARD["C"], HARD["B"])


def q_case(model, rho, delta="auto"):
    ws = Workspace(Selection(model, [builtin_graph("paper-N3")], default_cases([rho], delta)))
    result = claims.REGISTRY["are.Q"].check(ws)
    (case,) = result.cases
    return result, case


def strict_json(obj):
    return json.dumps(obj, allow_nan=False)


def test_hard_case_falls_back_after_the_independent_routes_and_stays_json():
    result, case = q_case(hard_model(), 20.0)
    cas = case.extra["casadi"]
    routes = [a["route"] for a in cas["attempts"]]
    assert routes == Q_ROUTES[:len(routes)]
    assert not cas["attempts"][0]["accepted"]          # the first route fails here
    assert cas["converged"] and cas["route"] in Q_ROUTES[1:]
    assert cas["attempts"][-1]["accepted"] and cas["attempts"][-1]["route"] == cas["route"]
    assert cas["independent"] is (cas["route"] != "newton_from_reference")
    assert cas["relative_residual"] <= proof.CASADI_RESIDUAL
    assert cas["agreement"] <= proof.CASADI_AGREEMENT
    assert case.extra["positive_definite_solutions"] == 1
    if not cas["independent"]:
        assert "not an independent solve" in case.extra["reason"]
    strict_json(result.to_dict())


def test_hard_case_through_the_command_line_writes_strict_json(tmp_path):
    from verify import cli

    path = tmp_path / "hard.toml"
    rows = lambda M: "[" + ", ".join("[" + ", ".join(map(str, r)) + "]" for r in M) + "]"
    path.write_text(f'name = "casadi-hard"\nA = {rows(HARD["A"])}\nB = {rows(HARD["B"])}\n'
                    f'C = {rows(HARD["C"])}\nE = {rows(HARD["B"])}\n')
    out = tmp_path / "results.json"
    code = cli.main(["run", "--model", str(path), "--rho", "20", "--claims", "are.Q",
                     "--json", str(out)])
    assert code in (0, 3)
    doc = json.loads(out.read_text())
    (are_q,) = [c for c in doc["claims"] if c["id"] == "are.Q"]
    cas = are_q["cases"][0]["casadi"]
    assert cas["converged"] and cas["route"] in Q_ROUTES and np.isfinite(cas["agreement"])


def test_mimo4_at_rho_20_auto_delta():
    # The user's report: mimo4 at rho = 20, delta = auto. Here the continuation converges;
    # whatever route gives the root, the record names it and is finite and JSON.
    result, case = q_case(builtin_model("mimo4"), 20.0)
    cas = case.extra["casadi"]
    assert cas["converged"] and cas["route"] in Q_ROUTES
    assert cas["independent"] and np.isfinite(cas["agreement"])
    assert cas["agreement"] <= proof.CASADI_AGREEMENT
    strict_json(result.to_dict())


def _paper_P():
    m = builtin_model("paper")
    a, G, q = riccati.care_data_P(m)
    return a, G, q, riccati.solve_P_checked(m).X


def test_multistart_route_when_ipopt_fails(monkeypatch):
    a, G, q, ref = _paper_P()
    monkeypatch.setattr(riccati_casadi, "positive_definite_root", lambda *args, **kw: None)
    cas = proof._casadi_check(a, G, q, ref)
    assert [r["route"] for r in cas["attempts"]] == P_ROUTES[:2]
    assert cas["route"] == "multistart" and cas["independent"]
    assert cas["agreement"] < 1e-10
    strict_json(cas)


def test_newton_from_reference_is_the_last_route_and_is_marked(monkeypatch):
    a, G, q, ref = _paper_P()
    monkeypatch.setattr(riccati_casadi, "positive_definite_root", lambda *args, **kw: None)
    monkeypatch.setattr(riccati_casadi, "multistart_roots", lambda *args, **kw: [])
    cas = proof._casadi_check(a, G, q, ref)
    assert [r["route"] for r in cas["attempts"]] == P_ROUTES
    assert cas["route"] == "newton_from_reference" and cas["independent"] is False
    assert cas["relative_residual"] <= proof.CASADI_RESIDUAL and cas["agreement"] < 1e-10
    strict_json(cas)


def test_every_route_failing_records_none_and_a_reason(monkeypatch):
    a, G, q, ref = _paper_P()
    monkeypatch.setattr(riccati_casadi, "positive_definite_root", lambda *args, **kw: None)
    monkeypatch.setattr(riccati_casadi, "multistart_roots", lambda *args, **kw: [])

    def not_converged(a_, G_, q_, X0, D=None):
        return riccati_casadi.CasadiSolution(X0, "casadi-newton", False, 1.0, "max_iter")

    monkeypatch.setattr(riccati_casadi, "newton", not_converged)
    cas = proof._casadi_check(a, G, q, ref)
    assert cas["converged"] is False and cas["agreement"] is None and cas["route"] is None
    assert "newton_from_reference" in cas["reason"] and "ipopt" in cas["reason"]
    strict_json(cas)
    # and the case that carries it is inconclusive, with that reason, not a crash
    sol = riccati.solve_P_checked(builtin_model("paper"))
    case = proof._definiteness_case(sol, "P")
    proof._apply_extra_checks(case, 4, 1, True, cas)
    assert case.verdict is Verdict.INCONCLUSIVE and case.extra["reason"] == cas["reason"]
    strict_json(case.to_dict())


def test_a_converged_root_with_a_large_residual_is_refused(monkeypatch):
    # Negative control: a route that reports convergence to a wrong matrix (the reference
    # perturbed by 1e-3) is refused by the recomputed residual; so is an indefinite one.
    a, G, q, ref = _paper_P()
    monkeypatch.setattr(riccati_casadi, "positive_definite_root", lambda *args, **kw: None)
    monkeypatch.setattr(riccati_casadi, "multistart_roots", lambda *args, **kw: [-ref])

    def lying(a_, G_, q_, X0, D=None):
        return riccati_casadi.CasadiSolution(X0 * (1 + 1e-3), "casadi-newton", True, 0.0,
                                             "success")

    monkeypatch.setattr(riccati_casadi, "newton", lying)
    cas = proof._casadi_check(a, G, q, ref)
    assert cas["converged"] is False and cas["agreement"] is None
    last = cas["attempts"][-1]
    assert last["route"] == "newton_from_reference" and not last["accepted"]
    assert "refused: residual" in last["status"]
    assert "none of the 1 multistart roots is positive definite" in cas["attempts"][1]["status"]


def test_multistart_pick_prefers_the_stabilizing_positive_definite_root():
    # A = -1, C = 1, E = 1/2, rho = 2, delta = 1/sqrt(3): two positive definite roots
    # 1 -+ sqrt(3)/2; a - G X = -1 + X is Hurwitz only for the smaller one.
    model = AgentModel("scalar", [[-1.0]], [[1.0]], [[1.0]], [[0.5]])
    a, G, q = riccati.care_data_Q(model, 2.0, 1 / np.sqrt(3))
    lo, hi = np.array([[1 - np.sqrt(3) / 2]]), np.array([[1 + np.sqrt(3) / 2]])
    X, note = proof._multistart_pick([hi, lo, -lo], a, G, ref=hi)
    assert X is lo and "stabilizing" in note


def test_a_route_that_raises_is_a_failed_route(monkeypatch):
    a, G, q, ref = _paper_P()

    def boom(*args, **kw):
        raise RuntimeError("casadi plugin missing")

    monkeypatch.setattr(riccati_casadi, "positive_definite_root", boom)
    cas = proof._casadi_check(a, G, q, ref)
    assert cas["attempts"][0]["status"].startswith("error: RuntimeError")
    assert cas["converged"] and cas["route"] in P_ROUTES[1:]


@pytest.mark.parametrize("rho, delta, first", [(4.0, 0.0004, "ipopt"), (4.0, "auto", None)])
def test_paper_cases_keep_their_first_independent_route(paper, rho, delta, first):
    # At the paper's delta (far below delta_max) there is no path: IPOPT directly; at
    # delta_max / 2 the continuation from a quarter of delta_max.
    ws = Workspace(Selection(paper, [builtin_graph("paper-N3")], default_cases([rho], delta)))
    (case,) = claims.REGISTRY["are.Q"].check(ws).cases
    cas = case.extra["casadi"]
    assert len(cas["attempts"]) == 1 and cas["independent"]
    assert cas["route"] == (first or "continuation")
