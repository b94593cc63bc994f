"""Theorem 1 step by step: each claim on the paper's example, its headline numbers two ways,
and a negative control per claim."""

import control
import numpy as np
import pytest

from proofs import theorem1, theorem1_h2
from verify.claims import bounds
from verify import claims
from verify.numerics import norms
from verify.systems import protocols
from verify.claims import Verdict
from verify.systems.graph_families import builtin_graph
from verify.numerics.lyapunov import hurwitz_certificate
from verify.systems.model import builtin_model
from verify.claims.workspace import Selection, Workspace, default_cases

from conftest import make_model

claims.load_all()


@pytest.fixture(scope="module")
def ws():
    """paper-N3 at the paper's rho = 4 (the ladder 1..1e6 is added by the bound claims)."""
    w = Workspace(Selection(builtin_model("paper"), [builtin_graph("paper-N3")],
                            default_cases([4.0], 0.0004)))
    claims.run_claims(claims.select(["thm1", "thm1.*"]), w)
    return w


def result(ws, cid):
    return ws.results[cid]


def test_sync_holds_and_its_negative_control(ws):
    assert result(ws, "thm1.sync").verdict is Verdict.HOLDS
    # the machinery sees an unstable loop: the same sync-error matrix shifted right
    red = ws.loop("full", ws.graphs[0], 4.0).sync_error
    case = theorem1._certificate_case("paper-N3", 4.0, hurwitz_certificate(red.A + 2 * np.eye(
        len(red.A))), "shifted loop")
    assert case.verdict is Verdict.VIOLATED


def test_rho_range_finds_the_gain_margin_boundary(ws):
    res = result(ws, "thm1.rho_range")
    assert res.verdict is Verdict.VIOLATED            # the Remark's "rho arbitrary"
    rho_star = res.details["rho_star"]
    # second way: Routh-Hurwitz on s^3 + rho k3 s^2 + rho k2 s + rho k1, B'P = [k1, k2, k3]:
    # stable iff rho k3 * rho k2 > rho k1, i.e. rho > k1 / (k2 k3) = 1 / (1 + sqrt 2)^2
    P = ws.P().X
    k1, k2, k3 = P[2]
    assert rho_star == pytest.approx(k1 / (k2 * k3), rel=1e-5)
    assert rho_star == pytest.approx(3 - 2 * np.sqrt(2), rel=1e-5)
    bad = [c for c in res.cases if c.verdict is Verdict.VIOLATED]
    assert bad and all(c.rho < rho_star for c in bad)
    assert all(c.verdict is Verdict.HOLDS for c in res.cases if c.rho > rho_star)


def test_hurwitz_A_rhoBBP_and_below_the_margin(ws):
    assert result(ws, "thm1.hurwitz_A_rhoBBP").verdict is Verdict.HOLDS
    model, P = builtin_model("paper").with_full_state(), ws.P().X
    # -I - (2 rho - 1) PBB'P is indefinite for small rho: the certificate P fails there
    assert theorem1.gain_case(model, P, 0.05).verdict is Verdict.VIOLATED


def test_hurwitz_T2_and_a_graph_without_spanning_tree(ws):
    assert result(ws, "thm1.hurwitz_T2").verdict is Verdict.HOLDS
    Lbar = np.asarray(builtin_graph("nospan:5:1").reduced_laplacian())
    A2 = np.kron(np.eye(4), builtin_model("paper").A) - 4.0 * np.kron(Lbar, np.eye(3))
    assert hurwitz_certificate(A2).status != "hurwitz"   # L-bar singular: marginal modes


@pytest.mark.parametrize("cid", ["thm1.theta0", "thm1.theta"])
def test_theta_inequalities_hold_and_lmi_agrees(ws, cid):
    res = result(ws, cid)
    assert res.verdict is Verdict.HOLDS
    for check in res.details["lmi_cross_check"].values():
        assert check["ok"] and check["relative_difference"] < 1e-5


def test_theta_negative_control(ws):
    # a certificate ten times too small does not satisfy the inequality
    model, P = builtin_model("paper").with_full_state(), ws.P().X
    Acl = model.A - 4.0 * model.B @ model.B.T @ P
    Theta = 0.1 * np.linalg.inv(P) / 4.0
    case = theorem1._lyapunov_case(ws, 4.0, Theta, Acl, model.B @ model.B.T, "too small")
    assert case.verdict is Verdict.VIOLATED


def test_kronecker_bound_structure():
    proof = theorem1._kronecker_bound_proof(builtin_graph("paper-N3"), np.array([[1.0]]))
    assert proof["holds"] and proof["Pi_Pi_T_equals_I_plus_11T_exact"] is True
    # and numerically: c I kron BB' - Pi Pi' kron BXX'B' is PSD (smallest eigenvalue ~ 0)
    g, B, X = builtin_graph("paper-N3"), builtin_model("paper").B, np.array([[1.0]])
    Pi = np.asarray(g.pi())
    D = 3 * np.kron(np.eye(2), B @ B.T) - np.kron(Pi @ Pi.T, B @ X @ X.T @ B.T)
    assert np.linalg.eigvalsh(D)[0] > -1e-12


def test_T3_bounds_are_violated_at_large_rho_and_the_corrected_ones_hold(ws):
    for cid in ("thm1.h2_T3_PiBX", "thm1.h2_T3_B"):
        res = result(ws, cid)
        assert res.verdict is Verdict.VIOLATED
        assert res.details["corrected_holds_on_every_case"]
        assert res.details["decay_exponent"] == pytest.approx(0.5, abs=0.02)
    # the witness of h2_T3_B two ways: the network norm at rho = 1e4 by the exact Kronecker
    # factor and by python-control on the network-size realization
    model, P = builtin_model("paper").with_full_state(), ws.P().X
    Acl = model.A - 1e4 * model.B @ model.B.T @ P
    net = control.ss(np.kron(np.eye(2), Acl), np.kron(np.eye(2), model.B), np.eye(6), 0)
    witness = next(c for c in res.cases if c.rho == 1e4)
    assert witness.lhs == pytest.approx(control.norm(net, 2), rel=1e-8)
    assert witness.lhs > witness.rhs * 10


def test_W2_two_ways(ws):
    w = ws.W2(ws.graphs[0])
    assert w.lower <= w.upper <= w.lower * (1 + 1e-5)
    # at the sup (eps = 1, rho = 1) by a dense frequency sweep of (sI - A + L-bar kron I)^-1
    Lbar = np.asarray(ws.graphs[0].reduced_laplacian())
    A_eps = np.kron(np.eye(2), builtin_model("paper").A) - np.kron(Lbar, np.eye(3))
    omegas = np.concatenate([[0.0], np.logspace(-3, 2, 3000)])
    sweep = max(np.linalg.svd(G, compute_uv=False)[0] for G in
                norms.frequency_response(A_eps, np.eye(6), np.eye(6), omegas))
    assert sweep <= w.upper * (1 + 1e-12) and sweep >= w.lower * (1 - 1e-4)
    # and rho ||T2^-1|| at the paper's rho = 4 stays below it
    A2 = np.kron(np.eye(2), builtin_model("paper").A) - 4.0 * np.kron(Lbar, np.eye(3))
    assert 4.0 * norms.hinf_norm(A2, np.eye(6), np.eye(6)).upper <= w.upper


def test_W2_infinite_without_spanning_tree():
    Lbar = np.asarray(builtin_graph("nospan:5:1").reduced_laplacian())
    with pytest.raises(Exception):
        bounds.compute_W2(builtin_model("paper").A, Lbar, grid=(0.0, 1.0), golden_steps=0)


def test_bound_M_violated_with_witness_and_corrected_holds(ws):
    res = result(ws, "thm1.bound_M")
    assert res.verdict is Verdict.VIOLATED
    assert res.details["corrected_holds_on_every_case"]
    assert res.details["ratio_growth_exponent"] == pytest.approx(0.5, abs=0.05)
    holds_at_paper_rho = [c for c in res.cases if c.rho == 4.0]
    assert all(c.verdict is Verdict.HOLDS for c in holds_at_paper_rho)
    witness = res.witness
    assert witness["lhs"] > witness["rhs"]
    # the witness's H2 two ways: Gramian (the claim) and python-control
    red = protocols.protocol1(builtin_model("paper").with_full_state(), builtin_graph(
        "paper-N3"), witness["rho"], ws.P().X).sync_error
    if witness["output"].startswith("x-bar"):
        assert witness["lhs"] == pytest.approx(
            control.norm(control.ss(red.A, red.B, red.C, 0), 2), rel=1e-7)


def test_almost_decays_like_rho_to_minus_half(ws):
    res = result(ws, "thm1.almost")
    assert res.verdict is Verdict.HOLDS
    case, = res.cases
    assert case.extra["decay_exponent"] == pytest.approx(0.5, abs=0.02)
    # the structural coefficient: sqrt(rho) H2 at the top of the ladder tends to it
    top_rho, top = case.rho, case.lhs
    assert top * np.sqrt(top_rho) == pytest.approx(case.extra["structural_coefficient"],
                                                   rel=1e-4)


def test_almost_is_violated_outside_its_hypotheses_only_by_a_proved_lower_bound():
    """Negative control: E = e1 on the paper's model is outside im B = span e3. With the
    hypothesis gate bypassed, the plateau the ladder sees decides nothing by itself; the proved
    lower bound, uniform in rho and the protocol, makes the decision violated."""
    from proofs.almost import almost_case
    from verify.certify import certify_lower

    paper = builtin_model("paper")
    model = make_model(paper.A, paper.B, paper.C, [[1.0], [0.0], [0.0]])
    w = Workspace(Selection(model, [builtin_graph("paper-N3")], default_cases([4.0], 0.0004)))
    gated = {r.claim.id: r for r in claims.run_claims(claims.select(["thm1.almost"]), w)}
    assert gated["thm1.almost"].verdict is Verdict.NOT_APPLICABLE
    series = theorem1_h2.h2_series(w, w.graphs[0])
    # the series alone (no argument, no bound): a plateau is not a violation
    alone = almost_case(w.graphs[0], series)
    assert alone.verdict is Verdict.INCONCLUSIVE, alone.extra["reason"]
    assert alone.extra["limit"]["verdict"] == "violated"      # Aitken sees a plateau
    lower = certify_lower.h2_lower_bound(model, 3)
    assert lower["proved"] and lower["value"] > 1.0
    # second way: every H2 on the ladder is above the proved bound
    assert all(v >= lower["value"] for _, v in series)
    case = almost_case(w.graphs[0], series, lower=lower)
    assert case.verdict is Verdict.VIOLATED and case.extra["proof"]["proved"]
    # and summarized as the claim does (lhs without rhs): violated, not an internal error
    from proofs.cases import result as summarize
    almost = summarize(w, "thm1.almost", [case], claims.Rigor.NUMERICAL, "m", "c", "ok")
    assert almost.verdict is Verdict.VIOLATED and almost.witness["graph"] == "paper-N3"


def test_thm1_statement_is_not_proved_as_written(ws):
    res = result(ws, "thm1")
    assert res.verdict is Verdict.INCONCLUSIVE
    assert "proof as written" in res.reason and "thm1.bound_M" in res.reason


def test_mimo_model_end_to_end():
    w = Workspace(Selection(builtin_model("mimo4"), [builtin_graph("ring:4")],
                            default_cases([2.0], None)))
    results = {r.claim.id: r for r in claims.run_claims(claims.select(
        ["thm1.sync", "thm1.hurwitz_*", "thm1.theta"]), w)}
    assert results["thm1.sync"].verdict is Verdict.HOLDS
    assert results["thm1.hurwitz_A_rhoBBP"].verdict is Verdict.HOLDS
    assert results["thm1.theta"].verdict is Verdict.HOLDS


def test_W2_verdict_is_computed_not_a_literal(ws, monkeypatch):
    """Negative control: a W2 whose samples are not all finite is not 'finite' (inconclusive)."""
    from dataclasses import replace

    case, w = theorem1_h2.w2_case(ws, ws.graphs[0])
    assert case.verdict is Verdict.HOLDS and np.isfinite(w.upper)
    broken = replace(w, samples=w.samples + [{"epsilon": 0.5, "lower": 1.0,
                                              "upper": float("inf")}])
    monkeypatch.setattr(ws, "W2", lambda graph: broken)
    bad, _ = theorem1_h2.w2_case(ws, ws.graphs[0])
    assert bad.verdict is Verdict.INCONCLUSIVE and "not established" in bad.extra["reason"]


def test_theorem_statements_use_necessity_and_leave_the_remark_out():
    thm1 = claims.REGISTRY["thm1"]
    assert {"nec.stabilizable", "nec.closed_lhp", "nec.spanning_tree",
            "nec.imE_in_imB"} <= set(thm1.uses)
    assert "thm1.rho_range" not in thm1.uses
    thm2 = claims.REGISTRY["thm2"]
    assert {c.replace("cond.", "nec.") for c in theorem1.SYNC_USES if c.startswith("cond.")} \
        <= set(thm2.uses)
    assert "nec.detectable" in thm2.uses and "nec.min_phase_left_invertible" in thm2.uses
    # a violated necessity claim would make the statement violated
    from verify.claims import Rigor, Result
    done = {cid: Result(claims.REGISTRY[cid], Verdict.HOLDS, Rigor.NUMERICAL, "ok")
            for cid in thm1.uses}
    done["nec.spanning_tree"] = Result(claims.REGISTRY["nec.spanning_tree"],
                                       Verdict.VIOLATED, Rigor.NUMERICAL, "no")
    r = claims.statement_result(thm1, done, theorem1.STATEMENT)
    assert r.verdict is Verdict.VIOLATED and "nec.spanning_tree" in r.reason
