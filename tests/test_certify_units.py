"""Unit tests of the proof steps that the claim-level tests reach only through module-scoped
fixtures (so that each step is tested by a test that calls it, which mutation testing needs):
the exact LDL' route, the bound claims' certification of a violation, the (tweinf) case proof,
the Q_rho proof, the summaries that the JSON documents carry, the balancing of the
H-infinity enclosure, and the gain boundary's witness."""

import numpy as np
import pytest

from proofs import bound_proofs, theorem2_h2
from verify import certify, claims
from verify.certify import (certify_constants, certify_gain, certify_loops, certify_norms,
                            certify_riccati, certify_w2)
from verify.numerics import norms
from verify.claims import Case, Result, Rigor, Verdict
from verify.systems.graph_families import builtin_graph
from verify.systems.model import builtin_model
from verify.claims.workspace import Selection, Workspace, default_cases

pytest.importorskip("flint")
claims.load_all()


# ------------------------------------------------------------------- exact LDL' over Q


def _fmpq(rows):
    from flint import fmpq, fmpq_mat

    return fmpq_mat([[fmpq(*x) if isinstance(x, tuple) else fmpq(x) for x in r] for r in rows])


def test_exact_ldl_decides_definite_indefinite_and_semidefinite():
    definite = certify.positive_definite(_fmpq([[2, 1], [1, 2]]))
    assert definite.holds is True and definite.method == "exact-ldl"
    indefinite = certify.positive_definite(_fmpq([[1, 2], [2, 1]]))
    assert indefinite.holds is False and "pivot 2" in indefinite.reason
    assert "-3" in indefinite.reason                 # 1 - 2 * 2 / 1, the failing pivot
    semi = certify.positive_definite(_fmpq([[1, 1], [1, 1]]))
    assert semi.holds is False and "pivot 2" in semi.reason and " 0 <= 0" in semi.reason
    first = certify.positive_definite(_fmpq([[0, 0], [0, 1]]))
    assert first.holds is False and "pivot 1" in first.reason
    # a third-order one: pivots 4, 3 - 1/4 ... and the last one exactly
    three = _fmpq([[4, 1, 0], [1, 3, 1], [0, 1, (1, 3)]])
    ok, k, d = certify._exact_ldl(three)
    assert ok is False and k == 2 and d == _fmpq([[(1, 3)]])[0, 0] - _fmpq([[(4, 11)]])[0, 0]


def test_exact_ldl_refuses_a_non_square_or_non_symmetric_matrix():
    with pytest.raises(ValueError, match="square"):
        certify.positive_definite(_fmpq([[1, 0, 0], [0, 1, 0]]))
    with pytest.raises(ValueError, match="symmetric"):
        certify.positive_definite(_fmpq([[1, 2], [0, 1]]))


def test_ball_ldl_pivots_stop_at_the_first_non_positive_one():
    Mb = certify.ball_matrix(np.array([[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]]))
    with certify.working_precision():
        pivots, bad = certify._ldl_pivots(Mb)
    assert bad == 1 and len(pivots) == 2 and pivots[1] < 0
    with certify.working_precision():
        pivots, bad = certify._ldl_pivots(certify.ball_matrix(np.diag([1.0, 2.0, 3.0])))
    assert bad is None and [float(p.mid()) for p in pivots] == [1.0, 2.0, 3.0]


# --------------------------------------------------- the certification of a bound claim


def _case(graph, rho, verdict, lhs_enc, rhs_enc, proved=True):
    c = Case(graph, rho, None, sum(lhs_enc) / 2, sum(rhs_enc) / 2, verdict,
             lhs_enclosure=list(lhs_enc), rhs_enclosure=list(rhs_enc))
    c.extra["proof"] = {"proved": proved, "reason": "test"}
    return c


def _result(cases, verdict):
    claim = claims.Claim("x.bound", "ref", "statement", (), None)
    return Result(claim, verdict, Rigor.NUMERICAL, "r", coverage="cov", cases=cases)


def test_a_violation_is_certified_by_its_best_proved_witness_per_graph():
    cases = [_case("g1", 10.0, Verdict.VIOLATED, (2.0, 2.1), (1.0, 1.1)),       # ratio >= 1.818
             _case("g1", 100.0, Verdict.VIOLATED, (3.0, 3.1), (1.0, 1.2)),      # ratio >= 2.5
             _case("g2", 10.0, Verdict.VIOLATED, (1.5, 1.6), (1.0, 1.05)),      # ratio >= 1.43
             _case("g2", 100.0, Verdict.VIOLATED, (9.0, 9.1), (1.0, 1.0), proved=False),
             _case("g2", 1.0, Verdict.HOLDS, (0.1, 0.2), (1.0, 1.1)),
             Case("g3", None, None, None, None, Verdict.NOT_APPLICABLE)]
    res = bound_proofs.certify_bound_result(_result(cases, Verdict.VIOLATED), cases)
    assert res.rigor is Rigor.CERTIFIED
    info = res.details["certification"]
    assert info["proved_cases"] == 4 and info["cases"] == 5
    assert info["witness"]["graph"] == "g1" and info["witness"]["rho"] == 100.0
    assert info["witness"]["proved_ratio_at_least"] == pytest.approx(2.5)
    assert info["witness"]["lhs_enclosure"] == [3.0, 3.1]
    by = info["witness_by_graph"]
    assert set(by) == {"g1", "g2"} and by["g2"]["rho"] == 10.0      # the unproved one skipped
    assert by["g2"]["proved_ratio_at_least"] == pytest.approx(1.5 / 1.05)
    assert res.coverage == ("cov; the violation proved in ball arithmetic on 3 case(s) "
                            "(details.certification.witness)")


def test_an_unproved_violation_is_not_certified():
    cases = [_case("g1", 10.0, Verdict.VIOLATED, (2.0, 2.1), (1.0, 1.1), proved=False)]
    res = bound_proofs.certify_bound_result(_result(cases, Verdict.VIOLATED), cases)
    assert res.rigor is Rigor.NUMERICAL
    assert res.details["certification"]["first_not_proved"] == "no violating case is proved"
    assert res.coverage == "cov"


def test_a_holding_bound_claim_is_certified_only_with_its_argument():
    cases = [_case("g1", 10.0, Verdict.HOLDS, (0.1, 0.2), (1.0, 1.1))]
    res = bound_proofs.certify_bound_result(_result(cases, Verdict.HOLDS), cases,
                                            {"proved": True, "reason": "covers"})
    assert res.rigor is Rigor.CERTIFIED and res.proof_scope == "statement"
    cases = [_case("g1", 10.0, Verdict.HOLDS, (0.1, 0.2), (1.0, 1.1))]
    res = bound_proofs.certify_bound_result(_result(cases, Verdict.HOLDS), cases,
                                            {"proved": False, "reason": "fitted"})
    assert res.rigor is Rigor.CERTIFIED and res.proof_scope == "cases"


def test_decide_by_enclosures_and_its_refusals():
    c = Case("g", 4.0, None, 1.0, 2.0, Verdict.INCONCLUSIVE)
    bound_proofs.decide_by_enclosures(c, [0.9, 1.1], [1.9, 2.1], "w")
    assert c.verdict is Verdict.HOLDS and c.extra["proof"]["proved"]
    assert c.extra["float_verdict"] == "inconclusive"
    c = Case("g", 4.0, None, 3.0, 2.0, Verdict.VIOLATED)
    bound_proofs.decide_by_enclosures(c, [2.9, 3.1], [1.9, 2.1], "w")
    assert c.verdict is Verdict.VIOLATED and "float_verdict" not in c.extra
    c = Case("g", 4.0, None, 2.0, 2.0, Verdict.INCONCLUSIVE)
    bound_proofs.decide_by_enclosures(c, [1.9, 2.1], [1.95, 2.05], "w")
    assert not c.extra["proof"]["proved"] and "overlap" in c.extra["proof"]["reason"]
    c = Case("g", 4.0, None, 1.0, 2.0, Verdict.HOLDS)
    bound_proofs.decide_by_enclosures(c, None, [1.9, 2.1], "w")
    assert "left side is not enclosed" in c.extra["proof"]["reason"]
    c = Case("g", 4.0, None, 1.0, 2.0, Verdict.HOLDS)
    bound_proofs.decide_by_enclosures(c, [0.9, 1.1], [2.9, 3.1], "w")     # not this rhs
    assert not c.extra["proof"]["proved"] and "not this case's" in c.extra["proof"]["reason"]


def test_scaled_enclosure_and_division_by_rho_round_outward():
    lo, hi = bound_proofs.scaled_enclosure([1.0, 2.0], 3.0)
    assert lo <= 3.0 <= 6.0 <= hi and hi - lo < 3.0 + 1e-12
    lo, hi = bound_proofs._over_rho([1.0, 2.0], 3.0)
    assert lo <= 1 / 3 and 2 / 3 <= hi
    lo, hi = bound_proofs._over_rho([1.0, 2.0], 4.0, root=True)
    assert lo <= 0.5 <= 1.0 <= hi and hi - lo < 0.5 + 1e-12


@pytest.fixture(scope="module")
def ws():
    w = Workspace(Selection(builtin_model("paper"), [builtin_graph("paper-N3")],
                            default_cases([4.0], 0.0004)))
    return w


def test_the_tweinf_case_proof_encloses_both_sides(ws):
    graph = ws.graphs[0]
    case = theorem2_h2.tweinf_case(ws, graph, 4.0, 0.0004)
    bound_proofs.tweinf_proof(ws, graph, case)
    assert case.extra["proof"]["proved"], case.extra["proof"]["reason"]
    lo, hi = case.lhs_enclosure
    assert lo <= case.lhs * (1 + 1e-9) and case.lhs <= hi * (1 + 1e-9)
    rlo, rhi = case.rhs_enclosure
    assert rlo <= case.rhs <= rhi and hi < rlo
    # negative control: the right side scaled by 1e-3 is another inequality, not proved here
    scaled = theorem2_h2.tweinf_case(ws, graph, 4.0, 0.0004, scale=1e-3)
    bound_proofs.tweinf_proof(ws, graph, scaled)
    assert not scaled.extra["proof"]["proved"]
    # a case without a delta is left alone
    bare = Case(graph.name, 4.0, None, 1.0, 2.0, Verdict.HOLDS)
    assert bound_proofs.tweinf_proof(ws, graph, bare) is bare and "proof" not in bare.extra


def test_the_Q_proof_and_a_wrong_Q(ws):
    Q = ws.Q(4.0, 0.0004).X
    proof = certify_riccati.certified_Q(ws.model, 4.0, 0.0004, Q)
    assert proof.proved and proof.closed_loop == "A - delta^-2 Q C'C"
    assert proof.stabilizing.proved and proof.lambda_min[0] > 0
    # the enclosure contains the float solution to its rounding
    mid, rad = certify.mid_rad(proof.X)
    assert np.allclose(mid, Q, rtol=1e-6)
    # the same Q for another rho is not a solution there
    other = certify_riccati.certified_Q(ws.model, 6.0, 0.0004, Q)
    assert not other.proved or not np.allclose(certify.mid_rad(other.X)[0], Q, rtol=1e-6)
    off = certify_riccati.switched_off("label")
    assert not off.proved and off.closed_loop == "label"
    assert off.reason == "no enclosure: " + certify_riccati.SWITCHED_OFF


def test_summaries_carry_what_the_json_needs():
    w = certify_w2.CertifiedW2(1.0, 1.02, True, [{"eps": [0.0, 1.0], "gamma": 1.02}],
                               {"eps": 1.0}, "why")
    s = w.summary()
    assert s == {"lower": 1.0, "upper": 1.02, "proved": True,
                 "relative_gap": pytest.approx(0.02), "pieces": 1,
                 "partition": [{"eps": [0.0, 1.0], "gamma": 1.02}], "lower_at": {"eps": 1.0},
                 "reason": "why"}
    assert certify_w2.CertifiedW2(0.0, np.inf, False).summary()["relative_gap"] == "inf"
    c = certify_constants.CertifiedConstants(True, "r", {"M": [1.0, 2.0]})
    assert c.summary() == {"proved": True, "reason": "r", "enclosures": {"M": [1.0, 2.0]}}
    assert c.get("M") == [1.0, 2.0]
    assert certify_constants.CertifiedConstants(False, "no", {"M": [1.0, 2.0]}).get("M") is None
    f = certify_norms._failed("because")
    assert f.summary() == {"lower": 0.0, "upper": np.inf, "proved": False, "reason": "because"}


def test_balancing_is_an_exact_similarity_that_keeps_the_norm():
    A = np.array([[-1.0, 1e4], [0.0, -2.0]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[1.0, 0.0]])
    Ab, Bb, Cb = certify_norms._balanced(A, B, C)
    with certify.working_precision():
        mid_a, rad_a = certify.mid_rad(Ab)
    assert not rad_a.any()                             # powers of two: exact
    assert np.max(np.abs(mid_a)) < 1e4                 # and balanced
    h = norms.hinf_norm(A, B, C)
    hb = norms.hinf_norm(mid_a, certify.mid_rad(Bb)[0], certify.mid_rad(Cb)[0])
    assert hb.upper == pytest.approx(h.upper, rel=1e-9)


def test_theta_matrix_against_its_float_formula(ws):
    model = ws.model.with_full_state()
    P = ws.P().X
    for rho, scale in ((1.0, 1.0), (4.0, 3.0)):
        Pb = certify.ball_matrix(P)
        mid, _ = certify.mid_rad(certify_loops.theta_matrix(model, Pb, rho, scale))
        Acl = model.A - rho * model.B @ model.B.T @ P
        Theta = scale * np.linalg.inv(P) / rho
        expected = Acl @ Theta + Theta @ Acl.T + scale * model.B @ model.B.T
        assert np.allclose(mid, expected, atol=1e-12)


def test_the_gain_witness_is_a_proved_negative_hurwitz_determinant():
    from flint import arb_poly

    deltas = [arb_poly([1.0, 1.0]), arb_poly([-1.0, 2.0])]       # 1 + rho, -1 + 2 rho
    w = certify_gain._witness(deltas, 0.25)
    assert w["k"] == 2 and w["enclosure"][1] < 0 and w["enclosure"][0] <= -0.5
    assert certify_gain._witness(deltas, 0.75) is None
