"""The claims whose verdicts are proofs (issue 10): rigor "certified" exactly when every case
and the argument covering the rest are proved in ball arithmetic, with the enclosures in the
JSON; a proof that does not go through leaves the rigor numerical and says why."""

import numpy as np
import pytest

from verify import claims
from verify.certify import certify_riccati
from verify.claims import Rigor, Verdict
from verify.systems.graph_families import builtin_graph
from verify.claims.workspace import Selection, Workspace, default_cases

claims.load_all()

CERTIFIED = ("are.P", "are.Q", "thm1.hurwitz_A_rhoBBP", "thm1.hurwitz_T2", "thm1.theta0",
             "thm1.theta", "thm1.sync", "thm2.sync", "thm2.V0")


def _workspace(model, rhos=(4.0, 10.0)):
    return Workspace(Selection(model, [builtin_graph("paper-N3")],
                               default_cases(list(rhos), 0.0004)))


def _run(ws, ids=CERTIFIED):
    """The claims and everything they use, in the registry's order (claims.select)."""
    return {r.claim.id: r for r in claims.run_claims(claims.select(list(ids)), ws)}


@pytest.fixture(scope="module")
def paper_results():
    from verify.systems.model import builtin_model
    return _run(_workspace(builtin_model("paper")))


@pytest.mark.parametrize("cid", CERTIFIED)
def test_the_paper_claims_are_proved(paper_results, cid):
    res = paper_results[cid]
    assert res.verdict is Verdict.HOLDS
    assert res.rigor is Rigor.CERTIFIED, res.details.get("certification")
    info = res.details["certification"]
    assert info["proved_cases"] == info["cases"] > 0


@pytest.mark.parametrize("cid", ["thm1.hurwitz_A_rhoBBP", "thm1.theta", "thm1.theta0"])
def test_enclosures_contain_the_float_values(paper_results, cid):
    # two ways: lambda_max in float64 (eigvalsh on the float matrix) and its enclosure from
    # the enclosed P agree, and the enclosure is below 0
    cases = [c for c in paper_results[cid].cases if c.graph is None]
    assert cases
    for c in cases:
        lo, hi = c.lhs_enclosure
        assert hi < 0
        assert lo - 1e-9 * abs(c.lhs) <= c.lhs <= hi + 1e-9 * abs(c.lhs)
        assert c.extra["proof"]["proved"]


def test_riccati_cases_carry_the_lambda_min_enclosure(paper_results):
    for cid in ("are.P", "are.Q"):
        for c in paper_results[cid].cases:
            lo, hi = c.rhs_enclosure
            assert 0 < lo <= hi
            # the float lambda_min, within its error estimate (lhs), meets the enclosure
            assert lo - c.lhs <= c.rhs <= hi + c.lhs
            assert c.extra["proved_count"]["positive_definite"] == 1


def test_sync_cases_carry_a_proved_abscissa_bound(paper_results):
    for cid in ("thm1.sync", "thm2.sync"):
        for c in paper_results[cid].cases:
            assert c.lhs_enclosure[1] < 0
            assert c.lhs <= c.lhs_enclosure[1] * (1 - 1e-12) or c.lhs <= 0


def test_missing_evidence_never_counts_as_proved(monkeypatch):
    # the P enclosure "fails": every claim built on it keeps its float verdict, with rigor
    # numerical and the reason why not certified
    from verify.systems.model import builtin_model

    def failed(self):
        enc = certify_riccati.RiccatiEnclosure(False, None, np.inf, 0.0, "test: no enclosure")
        return certify_riccati.CertifiedSolution(enc, None, None, None, "A - BB'P")

    monkeypatch.setattr(Workspace, "P_certified", failed)
    results = _run(_workspace(builtin_model("paper"), rhos=(4.0,)),
                   ("are.P", "thm1.hurwitz_A_rhoBBP", "thm1.theta", "thm1.sync", "thm2.sync"))
    for cid in ("are.P", "thm1.hurwitz_A_rhoBBP", "thm1.theta", "thm1.sync", "thm2.sync"):
        res = results[cid]
        assert res.verdict is Verdict.HOLDS
        assert res.rigor is Rigor.NUMERICAL
        assert "no enclosure" in str(res.details["certification"])


def test_a_model_whose_riccati_count_is_undecided_is_not_certified():
    # mimo4: two positive definite solutions of (arespecial3) in mpmath; the ball count cannot
    # isolate the Hamiltonian's eigenvalues, so are.Q is at best numerical, never certified
    from verify.systems.model import builtin_model

    ws = _workspace(builtin_model("mimo4"), rhos=(4.0,))
    res = claims.REGISTRY["are.Q"].check(ws)
    assert res.rigor is not Rigor.CERTIFIED
    case = res.cases[0]
    assert case.extra["proof"]["proved"] is False


def test_a_graph_beyond_the_dense_cap_is_certified_by_the_argument_only():
    # the structured route (N > 30) has float certificates only: no case of thm1.sync is
    # proved on its own, but its block-triangular argument covers every instance, the cases
    # among them; without that argument (a use not proved) it stays numerical
    import copy

    from proofs.cases import certify_result
    from verify.claims import STATEMENT
    from verify.systems.model import builtin_model

    ws = Workspace(Selection(builtin_model("paper"), [builtin_graph("star:40")],
                             default_cases([4.0], 0.0004)))
    res = _run(ws, ("thm1.sync",))["thm1.sync"]
    cert = res.details["certification"]
    assert res.verdict is Verdict.HOLDS and res.rigor is Rigor.CERTIFIED
    assert res.proof_scope == STATEMENT and "not proved on their own" in res.coverage
    assert cert["proved_cases"] == 0 and "structured" in cert["first_not_proved"]["reason"]
    assert cert["argument"]["covers_cases"]
    # negative control: the same cases with the argument not proved
    bare = copy.deepcopy(res)
    bare.rigor, bare.proof_scope = Rigor.NUMERICAL, None
    certify_result(bare, [c for c in bare.cases], dict(cert["argument"], proved=False))
    assert bare.rigor is Rigor.NUMERICAL
    # and an argument that does not cover the cases does not replace them
    certify_result(bare, [c for c in bare.cases], dict(cert["argument"], covers_cases=False))
    assert bare.rigor is Rigor.NUMERICAL


def test_switching_the_proofs_off_keeps_the_verdicts(monkeypatch, paper_results):
    from verify.systems.model import builtin_model

    monkeypatch.setenv("VERIFY_CERTIFY", "0")
    results = _run(_workspace(builtin_model("paper")), ("are.P", "thm1.theta", "thm2.V0"))
    for cid in ("are.P", "thm1.theta", "thm2.V0"):
        assert results[cid].verdict is paper_results[cid].verdict
        assert results[cid].rigor is Rigor.NUMERICAL
        assert "switched off" in str(results[cid].details["certification"])


def test_explain_says_what_was_proved(paper_results):
    from verify.report import certification_line, explain, rigor_counts

    text = explain(paper_results["thm1.theta"])
    assert "proof:" in text and "proved in ball arithmetic" in text
    assert certification_line(paper_results["cond.closed_lhp"]) is None
    assert "certified" in rigor_counts(list(paper_results.values()))


def test_a_proof_decides_where_the_float_enumeration_fails(monkeypatch):
    # the float64 enumeration "loses" the positive definite solution (as it does on fast
    # oscillators, A = [[0, 1e7], [-1e7, 0]]): inconclusive in floating point, never
    # violated; the proof in ball arithmetic decides
    from proofs import riccati as proof
    from verify.systems.model import builtin_model

    monkeypatch.setattr(proof, "_uniqueness", lambda *args: (4, 0, True))
    res = claims.REGISTRY["are.P"].check(_workspace(builtin_model("paper")))
    assert res.verdict is Verdict.HOLDS and res.rigor is Rigor.CERTIFIED
    assert res.cases[0].extra["float64_verdict"] == "inconclusive"
    monkeypatch.setenv("VERIFY_CERTIFY", "0")
    res = claims.REGISTRY["are.P"].check(_workspace(builtin_model("paper")))
    assert res.verdict is Verdict.INCONCLUSIVE and "float64 lost it" in res.reason


def test_a_claim_gated_by_an_inconclusive_use_is_not_certified(monkeypatch):
    # thm2.V0's own cases are proved, but are.Q (which it uses) is inconclusive here
    from conftest import make_model
    from proofs import riccati as proof

    model = make_model([[-1.0]], [[1.0]], [[1.0]], [[0.5]])
    monkeypatch.setattr(proof, "_unique_below", lambda *args: None)
    ws = Workspace(Selection(model, [builtin_graph("paper-N3")],
                             default_cases([2.0], 1 / np.sqrt(3))))
    results = _run(ws, ("thm2.V0",))
    assert results["are.Q"].verdict is Verdict.INCONCLUSIVE
    v0 = results["thm2.V0"]
    assert v0.verdict is Verdict.INCONCLUSIVE and v0.rigor is Rigor.NUMERICAL
    assert "withdrawn" in v0.details["certification"]


def test_a_robustly_stable_agent_gets_the_graph_free_argument_proved(monkeypatch):
    """cond.closed_lhp is decided exactly for a damped oscillator; above the exact size limit
    (forced here) it is decided in floating point, a numerical hypothesis, and A proved
    Hurwitz in ball arithmetic covers Re mu <= 0 for the argument instead (the claim itself
    is then numerical: it rests on a hypothesis decided in floating point)."""
    from conftest import make_model
    from verify.numerics import conditions

    model = make_model([[0.0, 1.0], [-1.0, -0.5]], [[0.0], [1.0]])
    res = _run(_workspace(model, rhos=(4.0,)), ("thm1.hurwitz_T2",))["thm1.hurwitz_T2"]
    assert res.rigor is Rigor.CERTIFIED
    assert "decided exactly" in res.details["certification"]["argument"]["reason"]
    monkeypatch.setattr(conditions, "EXACT_SPECTRUM_MAX_ORDER", 1)
    conditions._cached.cache_clear()
    try:
        res = _run(_workspace(model, rhos=(4.0,)), ("thm1.hurwitz_T2",))["thm1.hurwitz_T2"]
    finally:
        conditions._cached.cache_clear()
    assert "A proved Hurwitz in ball arithmetic" in res.details["certification"]["argument"][
        "reason"]
    assert res.rigor is Rigor.NUMERICAL and "cond.closed_lhp" in res.reason


@pytest.mark.parametrize("flag, text", [("--rho", "1e300"), ("--rho", "4,1e-120"),
                                        ("--delta", "1e-300"), ("--delta", "1e300")])
def test_rho_and_delta_that_overflow_float64_are_refused(flag, text):
    from verify.core.errors import InputError
    from verify.claims.workspace import parse_delta, parse_rho_list

    with pytest.raises(InputError, match=flag):
        (parse_rho_list if flag == "--rho" else parse_delta)(text)
