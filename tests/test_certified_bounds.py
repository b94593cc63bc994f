"""The bound claims decided with proof (issue 11): both sides enclosed in ball arithmetic, a
violation certified by a proved witness, a case too close to decide left undecided, and the
enclosures containing the values of the float routines (a second, independent computation)."""

import numpy as np
import pytest

from proofs import bound_proofs, theorem1_h2, theorem2_h2
from verify import claims
from verify.claims import Case, Rigor, Verdict
from verify.systems.graph_families import builtin_graph
from verify.systems.model import builtin_model
from verify.claims.workspace import Selection, Workspace, default_cases

pytest.importorskip("flint")
claims.load_all()

THM1 = ("thm1.W2", "thm1.h2_T3_PiBX", "thm1.h2_T3_B", "thm1.bound_M")


def _workspace(rhos=(4.0, 10.0), graph="paper-N3"):
    return Workspace(Selection(builtin_model("paper"), [builtin_graph(graph)],
                               default_cases(list(rhos), 0.0004)))


@pytest.fixture(scope="module")
def thm1_results():
    ws = _workspace()
    return ws, {r.claim.id: r for r in claims.run_claims(claims.select(list(THM1)), ws)}


def test_w2_is_proved_for_every_rho(thm1_results):
    ws, res = thm1_results
    r = res["thm1.W2"]
    assert r.verdict is Verdict.HOLDS and r.rigor is Rigor.CERTIFIED
    (case,) = r.cases
    lo, hi = case.lhs_enclosure
    sampled = ws.W2(ws.graphs[0])          # the float sampled sup, a second computation
    assert lo <= sampled.lower and sampled.upper <= hi
    assert hi / lo - 1 < 0.01
    assert case.extra["certified_W2"]["partition"][0]["eps"][0] == 0.0


@pytest.mark.parametrize("cid", ["thm1.h2_T3_PiBX", "thm1.h2_T3_B", "thm1.bound_M"])
def test_violations_are_certified_with_a_witness(thm1_results, cid):
    _, res = thm1_results
    r = res[cid]
    assert r.verdict is Verdict.VIOLATED and r.rigor is Rigor.CERTIFIED
    w = r.details["certification"]["witness"]
    assert w["lhs_enclosure"][0] > w["rhs_enclosure"][1]
    assert w["proved_ratio_at_least"] > 1


def test_proved_enclosures_contain_the_float_values(thm1_results):
    _, res = thm1_results
    checked = 0
    for cid in ("thm1.h2_T3_B", "thm1.bound_M"):
        for c in res[cid].cases:
            if not c.extra.get("proof", {}).get("proved"):
                continue
            lo, hi = c.lhs_enclosure
            # the float value is the Gramian of the float loop (float P): within 1e-9
            assert lo * (1 - 1e-9) <= c.lhs <= hi * (1 + 1e-9), (cid, c.rho)
            assert c.rhs_enclosure[0] <= c.rhs * (1 + 1e-12)
            checked += 1
    assert checked > 20


def test_small_rho_cases_hold_with_proof(thm1_results):
    # at rho = 1 the paper's bound M / rho is above the true norm: proved, not only computed
    _, res = thm1_results
    ones = [c for c in res["thm1.bound_M"].cases if c.rho == 1.0]
    assert ones and all(c.verdict is Verdict.HOLDS and c.extra["proof"]["proved"] for c in ones)


def test_too_close_to_decide_stays_undecided():
    case = Case("g", 4.0, None, 1.0, 1.0, Verdict.INCONCLUSIVE)
    bound_proofs.decide_by_enclosures(case, [0.999, 1.001], [0.9995, 1.0005], "test")
    assert case.verdict is Verdict.INCONCLUSIVE
    assert case.extra["proof"]["proved"] is False
    assert "overlap" in case.extra["proof"]["reason"]
    # a missing side is never a proof either way
    case2 = Case("g", 4.0, None, 1.0, 2.0, Verdict.HOLDS)
    bound_proofs.decide_by_enclosures(case2, None, [1.9, 2.1], "test")
    assert case2.verdict is Verdict.HOLDS and case2.extra["proof"]["proved"] is False


def test_a_proof_overrides_a_wrong_float_verdict():
    case = Case("g", 4.0, None, 1.0, 2.0, Verdict.HOLDS)
    bound_proofs.decide_by_enclosures(case, [2.5, 2.6], [1.9, 2.1], "test")
    assert case.verdict is Verdict.VIOLATED and case.extra["float_verdict"] == "holds"


def test_negative_control_a_bound_halved_is_violated_with_proof():
    # the T3 bound at rho = 1 holds on the paper; against half the true norm it must be
    # proved violated, and against twice it proved to hold
    ws = _workspace(rhos=(1.0,))
    graph = ws.graphs[0]
    case = theorem1_h2.t3_case(ws, graph, "B", 1.0)
    bound_proofs.t3_proof(ws, graph, "B", case)
    assert case.extra["proof"]["proved"]
    lo, hi = case.lhs_enclosure
    half = Case(graph.name, 1.0, None, case.lhs, case.lhs / 2, Verdict.VIOLATED)
    bound_proofs.decide_by_enclosures(half, [lo, hi], [lo / 2, hi / 2], "halved")
    assert half.verdict is Verdict.VIOLATED and half.extra["proof"]["proved"]
    double = Case(graph.name, 1.0, None, case.lhs, 2 * case.lhs, Verdict.HOLDS)
    bound_proofs.decide_by_enclosures(double, [lo, hi], [2 * lo, 2 * hi], "doubled")
    assert double.verdict is Verdict.HOLDS and double.extra["proof"]["proved"]


def test_theorem2_cases_proved_at_one_rho():
    ws = _workspace(rhos=(4.0,))
    graph = ws.graphs[0]
    tw = theorem2_h2.tweinf_case(ws, graph, 4.0, 0.0004, network=False)
    bound_proofs.tweinf_proof(ws, graph, tw)
    assert tw.verdict is Verdict.HOLDS and tw.extra["proof"]["proved"]
    lo, hi = tw.lhs_enclosure
    assert lo <= tw.extra["hinf_G_o"]["upper"] * tw.extra["norm_LbarPi"] * (1 + 1e-6)
    pair = theorem2_h2.bound_W_pair(ws, graph, 4.0, 0.0004, "paper")
    bound_proofs.final_bound_proof(ws, graph, list(pair), "W", "partial", 0.0004)
    for c in pair:
        assert c.extra["proof"]["proved"] and c.verdict is Verdict.HOLDS
        lo, hi = c.lhs_enclosure
        # the float H2 uses the float Q_rho, whose own error (~3.5e-10 relative at this
        # delta) its error bound leaves out: agreement to 1e-8, not containment
        assert c.lhs == pytest.approx((lo + hi) / 2, rel=1e-8)


def test_constants_enclosures_against_closed_forms_and_floats():
    ws = _workspace(rhos=(4.0,))
    graph = ws.graphs[0]
    enc = ws.constants_certified(graph)
    assert enc.proved, enc.reason
    flt = ws.constants(graph)
    N = graph.N
    # ||Pi|| = sqrt(N) exactly (Pi Pi' = I + 11'), ||X|| = ||BX|| = 1 for B = E = e3
    assert enc.get("norm_Pi")[0] <= np.sqrt(N) <= enc.get("norm_Pi")[1]
    for name in ("norm_X", "norm_BX"):
        lo, hi = enc.get(name)
        assert lo <= 1.0 <= hi and hi - lo < 1e-13
    for name in ("norm_Pinv", "trace_Pinv", "norm_BtP", "norm_Lbar", "M", "W"):
        lo, hi = enc.get(name)
        assert lo <= hi and flt[name] == pytest.approx((lo + hi) / 2, rel=1e-2)
        assert lo * (1 - 1e-12) <= flt[name] <= hi * (1 + 1e-12), name


def test_no_proof_without_the_riccati_enclosure(monkeypatch):
    monkeypatch.setenv("VERIFY_CERTIFY", "0")
    ws = _workspace(rhos=(4.0,))
    graph = ws.graphs[0]
    case = theorem1_h2.t3_case(ws, graph, "B", 4.0)
    bound_proofs.t3_proof(ws, graph, "B", case)
    assert case.extra["proof"]["proved"] is False
    assert not ws.W2_certified(graph).proved


def test_time_scaled_loop_beyond_the_direct_range():
    # beyond rho = 1e6 the loop is proved through A_eps = A_rho / rho (H2 / sqrt(rho)); its
    # enclosure must contain the float time-scaled value and agree with the direct one
    ws = _workspace(rhos=(4.0,))
    graph = ws.graphs[0]
    pair = theorem1_h2.bound_M_pair(ws, graph, 8e6)
    bound_proofs.final_bound_proof(ws, graph, list(pair), "M")
    for c in pair:
        assert c.extra["proof"]["proved"], c.extra["proof"]["reason"]
        lo, hi = c.lhs_enclosure
        assert lo * (1 - 1e-9) <= c.lhs <= hi * (1 + 1e-9)
        assert c.verdict is Verdict.VIOLATED          # the paper's M / rho fails there
    # the direct route at the same rho (dense, ill-conditioned but certified) agrees
    direct = ws.h2("full", graph, 8e6)
    assert direct.value == pytest.approx(pair[0].lhs, rel=1e-6)


def test_a_proof_of_another_right_side_proves_nothing():
    # the enclosure handed in must be of the case's own right side: a negative control that
    # scales the bound keeps its float verdict unless the scaled bound is what was enclosed
    case = Case("g", 4.0, None, 1.0, 0.5, Verdict.VIOLATED)
    bound_proofs.decide_by_enclosures(case, [0.99, 1.01], [49.0, 51.0], "unscaled")
    assert case.verdict is Verdict.VIOLATED and case.extra["proof"]["proved"] is False
    ws = _workspace(rhos=(4.0,))
    scaled, _ = theorem2_h2.bound_W_cases(ws, scale=0.01)
    at4 = [c for c in scaled if c.rho == 4.0 and c.delta == 0.0004]
    assert at4 and all(c.verdict is Verdict.VIOLATED and c.extra["proof"]["proved"]
                       for c in at4)


@pytest.mark.parametrize("value", ["false", "abc", "2"])
def test_a_bad_certify_switch_is_one_error_line(monkeypatch, capsys, value):
    # only 0 and 1 are understood: a typo must neither leave the proofs on nor turn them off
    from verify import cli

    monkeypatch.setenv("VERIFY_CERTIFY", value)
    assert cli.main(["list"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: VERIFY_CERTIFY: ") and len(err.splitlines()) == 1
