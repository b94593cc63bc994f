"""The verdict logic itself (verify.claims): combination, margins, gates, fail-safe runs,
statement-level verdicts and exit codes. Fast and free of numerics, so that a mutation of
any branch of the verdict logic makes one of these fail."""

import pytest

from verify import claims
from verify.claims import Case, Claim, Result, Rigor, Verdict
from verify.core.errors import SolverError
from verify.core.tolerances import DEFAULT

H, V, I, NA = Verdict.HOLDS, Verdict.VIOLATED, Verdict.INCONCLUSIVE, Verdict.NOT_APPLICABLE


class FakeWorkspace:
    tol = DEFAULT

    def __init__(self):
        self.results = {}


def fake_claim(cid, uses=(), check=None, verdict=H):
    def default(ws):
        return Result(claims.REGISTRY.get(cid) or fake, verdict, Rigor.NUMERICAL, f"{cid} ok")
    fake = Claim(cid, "ref", "statement", tuple(uses), check or default)
    return fake


@pytest.fixture
def registry(monkeypatch):
    """A private registry: the claims of these tests only."""
    reg = {}
    monkeypatch.setattr(claims, "REGISTRY", reg)
    monkeypatch.setattr(claims, "load_all", lambda: reg)
    return reg


def result_of(claim_, verdict, reason="r"):
    return Result(claim_, verdict, Rigor.NUMERICAL, reason)


# ----------------------------------------------------------------------- combine, margins


@pytest.mark.parametrize("verdicts, expected", [
    ([H, H], H), ([H, V], V), ([H, I], I), ([I, V], V), ([V, I, H], V), ([NA, NA], NA),
    ([NA, H], H), ([NA, I], I), ([NA, V], V), ([H], H), ([V], V), ([I], I)])
def test_combine(verdicts, expected):
    assert claims.combine(verdicts) is expected


def test_combine_accepts_strings():
    assert claims.combine(["holds", "violated"]) is V


def test_relative_margin():
    assert claims.relative_margin(1.0, 2.0) == pytest.approx(0.5)
    assert claims.relative_margin(3.0, 2.0) == pytest.approx(-0.5)
    assert claims.relative_margin(1.0, -2.0) == pytest.approx(-1.5)
    assert claims.relative_margin(-0.5, 0.0) == pytest.approx(0.5)   # absolute at rhs = 0
    assert claims.relative_margin(0.5, 0.0) == pytest.approx(-0.5)


@pytest.mark.parametrize("lhs, rhs, err, strict, expected", [
    (1.0, 2.0, 0.1, True, H), (2.0, 1.0, 0.1, True, V), (1.0, 1.05, 0.1, True, I),
    (1.05, 1.0, 0.1, True, I), (1.0, 1.0, 0.0, True, I), (1.0, 1.0, 0.0, False, H),
    (1.0, 1.5, 0.5, True, I), (1.5, 1.0, 0.5, True, I), (1.0, 1.75, 0.5, True, H),
    (1.75, 1.0, 0.5, True, V), (1.0, 1.0, 0.5, False, I)])
def test_case_verdict(lhs, rhs, err, strict, expected):
    assert claims.case_verdict(lhs, rhs, err, strict) is expected


def test_weakest_rigor():
    assert claims.weakest_rigor(["symbolic", "certified"]) is Rigor.CERTIFIED
    assert claims.weakest_rigor(["symbolic", "numerical"]) is Rigor.NUMERICAL
    assert claims.weakest_rigor(["symbolic"]) is Rigor.SYMBOLIC
    assert claims.weakest_rigor([]) is Rigor.NUMERICAL


# ----------------------------------------------------------------------- summarize_cases


def _case(lhs, rhs, verdict, rho=1.0, why="x"):
    return Case("g", rho, None, lhs, rhs, verdict, extra={"reason": why})


def test_summarize_cases_margin_and_witness():
    c = fake_claim("a")
    cases = [_case(1.0, 2.0, H, 1.0), _case(3.0, 2.0, V, 2.0, "bad"), _case(5.0, 2.0, V, 3.0,
                                                                              "worse")]
    r = claims.summarize_cases(c, cases, Rigor.NUMERICAL, "m", "cov", DEFAULT, "fine")
    assert r.verdict is V
    assert r.margin == pytest.approx(-1.5)            # the worst case, (2 - 5) / 2
    assert r.witness["rho"] == 3.0                    # the worst violated case
    assert "2 case(s) violated" in r.reason and "worse" in r.reason


def test_summarize_cases_holds_reason_and_absolute_margin():
    c = fake_claim("a")
    cases = [_case(-1.0, 0.0, H), _case(-0.5, 0.0, H)]
    r = claims.summarize_cases(c, cases, Rigor.NUMERICAL, "m", "cov", DEFAULT, "fine",
                               margin_kind="absolute")
    assert r.verdict is H and r.reason == "fine" and r.margin == pytest.approx(0.5)
    assert r.witness is None


def test_summarize_without_cases_is_inconclusive():
    r = claims.summarize_cases(fake_claim("a"), [], Rigor.NUMERICAL, "m", "c", DEFAULT, "ok")
    assert r.verdict is I and "no case" in r.reason


def test_summarize_not_applicable_and_inconclusive_reasons():
    na = claims.summarize_cases(fake_claim("a"), [_case(None, None, NA, why="hyp")],
                                Rigor.NUMERICAL, "m", "c", DEFAULT, "ok")
    assert na.verdict is NA and "hyp" in na.reason and na.margin is None
    inc = claims.summarize_cases(fake_claim("a"), [_case(1.0, 2.0, H), _case(1.0, 1.0, I,
                                                                             why="band")],
                                 Rigor.NUMERICAL, "m", "c", DEFAULT, "ok")
    assert inc.verdict is I and "1 case(s) inconclusive" in inc.reason and "band" in inc.reason


# ------------------------------------------------------------------------ gates, fail-safe


def test_gate_weakens_a_holding_claim_that_uses_a_failing_one(registry):
    a = fake_claim("a", verdict=V)
    b = fake_claim("b", uses=("a",))
    registry.update(a=a, b=b)
    out = {r.claim.id: r for r in claims.run_claims([a, b], FakeWorkspace())}
    assert out["b"].verdict is I and "a (violated)" in out["b"].reason


def test_gate_counts_a_use_that_was_not_run_as_missing(registry):
    b = fake_claim("b", uses=("never-run",))
    registry.update(b=b)
    out, = claims.run_claims([b], FakeWorkspace())
    assert out.verdict is I and "never-run (not run)" in out.reason


def test_gate_leaves_violations_alone(registry):
    a = fake_claim("a", verdict=I)
    b = fake_claim("b", uses=("a",), verdict=V)
    registry.update(a=a, b=b)
    out = {r.claim.id: r for r in claims.run_claims([a, b], FakeWorkspace())}
    assert out["b"].verdict is V


def test_holding_uses_keep_holding(registry):
    a = fake_claim("a")
    b = fake_claim("b", uses=("a",))
    registry.update(a=a, b=b)
    out = {r.claim.id: r for r in claims.run_claims([a, b], FakeWorkspace())}
    assert out["b"].verdict is H


def test_an_exception_is_an_internal_error_and_exit_4(registry):
    def boom(ws):
        raise KeyError("agent_norm")
    a, b = fake_claim("a", check=boom), fake_claim("b")
    registry.update(a=a, b=b)
    results = claims.run_claims([a, b], FakeWorkspace())
    assert results[0].verdict is I
    assert results[0].reason.startswith("internal error: KeyError")
    assert "Traceback" in results[0].details["traceback"]
    assert results[1].verdict is H                    # the other claims still run
    assert claims.exit_code(results) == 4


def test_a_verify_error_is_inconclusive_not_internal(registry):
    def fails(ws):
        raise SolverError("no convergence")
    a = fake_claim("a", check=fails)
    registry.update(a=a)
    r, = claims.run_claims([a], FakeWorkspace())
    assert r.verdict is I and "could not complete" in r.reason
    assert not claims.is_internal_error(r) and claims.exit_code([r]) == 3


def test_a_check_returning_garbage_is_an_internal_error(registry):
    a = fake_claim("a", check=lambda ws: "holds")
    registry.update(a=a)
    r, = claims.run_claims([a], FakeWorkspace())
    assert r.verdict is I and claims.is_internal_error(r)


def test_failing_model_hypothesis_makes_dependents_not_applicable(registry):
    cond = fake_claim("cond.x", verdict=NA)
    step = fake_claim("step", uses=("cond.x",))
    top = fake_claim("top", uses=("step",))
    ran = []
    top = Claim("top", "r", "s", ("step",), lambda ws: ran.append(1) or result_of(top, H))
    registry.update({"cond.x": cond, "step": step, "top": top})
    out = {r.claim.id: r for r in claims.run_claims([cond, step, top], FakeWorkspace())}
    assert out["step"].verdict is NA and "cond.x" in out["step"].reason
    assert out["top"].verdict is NA and not ran      # transitively, and not run at all
    # with the gate bypassed, the check runs
    out = {r.claim.id: r for r in claims.run_claims([cond, step, top], FakeWorkspace(),
                                                    gate_hypotheses=False)}
    assert out["top"].verdict is H and ran


def test_per_graph_hypothesis_does_not_gate(registry):
    cond = fake_claim("cond.spanning_tree", verdict=NA)
    step = fake_claim("step", uses=("cond.spanning_tree",))
    registry.update({"cond.spanning_tree": cond, "step": step})
    out = {r.claim.id: r for r in claims.run_claims([cond, step], FakeWorkspace())}
    assert out["step"].verdict is H


def test_inconclusive_hypothesis_does_not_gate_but_weakens(registry):
    cond = fake_claim("cond.x", verdict=I)
    step = fake_claim("step", uses=("cond.x",))
    registry.update({"cond.x": cond, "step": step})
    out = {r.claim.id: r for r in claims.run_claims([cond, step], FakeWorkspace())}
    assert out["step"].verdict is I


def test_hypotheses_of_is_transitive(registry):
    registry.update({"cond.a": fake_claim("cond.a"), "cond.b": fake_claim("cond.b"),
                     "m": fake_claim("m", uses=("cond.b",)),
                     "t": fake_claim("t", uses=("cond.a", "m"))})
    assert claims.hypotheses_of("t") == ["cond.a", "cond.b"]
    assert claims.hypotheses_of("cond.a") == []


# ----------------------------------------------------------------------- exit codes


@pytest.mark.parametrize("verdicts, code", [
    ([H, H], 0), ([H, NA], 0), ([H, V], 1), ([H, I], 3), ([V, I], 1), ([NA], 0)])
def test_exit_code(verdicts, code):
    c = fake_claim("a")
    assert claims.exit_code([result_of(c, v) for v in verdicts]) == code


def test_internal_error_wins_over_violated():
    c = fake_claim("a")
    err = claims.internal_error_result(c, ValueError("x"))
    assert claims.exit_code([result_of(c, V), err]) == 4


# ---------------------------------------------------------------- statement-level verdicts


def _done(**verdicts):
    out = {}
    for cid, v in verdicts.items():
        cid = cid.replace("_", ".")
        out[cid] = result_of(fake_claim(cid), v, reason=f"{cid} says so")
    return out


def test_statement_holds_only_when_everything_holds():
    thm = fake_claim("thm", uses=("s.a", "s.b", "step"))
    done = _done(s_a=H, s_b=H, step=H)
    assert claims.statement_result(thm, done, ("s.a", "s.b")).verdict is H


def test_statement_violated_when_its_own_claim_is():
    thm = fake_claim("thm", uses=("s.a", "step"))
    r = claims.statement_result(thm, _done(s_a=V, step=H), ("s.a",))
    assert r.verdict is V and "s.a" in r.reason


def test_statement_inconclusive_when_a_step_fails():
    thm = fake_claim("thm", uses=("s.a", "step"))
    r = claims.statement_result(thm, _done(s_a=H, step=V), ("s.a",))
    assert r.verdict is I and "proof as written" in r.reason and "step (violated)" in r.reason
    r = claims.statement_result(thm, _done(s_a=I, step=V), ("s.a",))
    assert r.verdict is I and "proof as written" not in r.reason


def test_statement_missing_use_is_inconclusive():
    thm = fake_claim("thm", uses=("s.a", "step"))
    r = claims.statement_result(thm, _done(s_a=H), ("s.a",))
    assert r.verdict is I and "not all it uses was run: step" in r.reason


def test_statement_not_applicable_when_a_hypothesis_fails():
    thm = fake_claim("thm", uses=("cond.x", "s.a"))
    r = claims.statement_result(thm, _done(cond_x=NA, s_a=NA), ("s.a",))
    assert r.verdict is NA and "cond.x" in r.reason
    # a statement claim that was checked and holds where the hypothesis holds (another graph)
    # holds there, and the reason names the hypothesis that failed elsewhere
    r = claims.statement_result(thm, _done(cond_x=NA, s_a=H), ("s.a",))
    assert r.verdict is H and "not applicable: cond.x" in r.reason
    # and the part with hypotheses decides applicability, not the whole statement
    thm2 = fake_claim("thm", uses=("cond.x", "s.a", "nec.y"))
    r = claims.statement_result(thm2, _done(cond_x=NA, s_a=NA, nec_y=H), ("s.a", "nec.y"),
                                applies=("s.a",))
    assert r.verdict is NA and r.reason.startswith("a hypothesis fails: cond.x")


def test_statement_names_the_condition_that_fails_before_other_not_applicable_uses():
    # the cond.* hypothesis is named even when a step that did not apply comes first
    thm = fake_claim("thm", uses=("s.a", "cond.x", "cond.y"))
    r = claims.statement_result(thm, _done(s_a=NA, cond_x=NA, cond_y=NA), ("s.a",))
    assert r.reason == "a hypothesis fails: cond.x: cond.x says so"
    # without a cond.* among them, the first that did not apply
    thm = fake_claim("thm", uses=("s.a", "s.b"))
    r = claims.statement_result(thm, _done(s_a=NA, s_b=NA), ("s.a",))
    assert r.reason == "a hypothesis fails: s.a: s.a says so"
    thm = fake_claim("thm", uses=("cond.x", "cond.y", "s.a"))
    r = claims.statement_result(thm, _done(cond_x=NA, cond_y=NA, s_a=H), ("s.a",))
    assert r.reason == ("every claim it uses holds where its hypotheses hold (not applicable: "
                        "cond.x, cond.y)")


def test_select_orders_uses_first(registry):
    registry.update({"a": fake_claim("a"), "b": fake_claim("b", uses=("a",)),
                     "c": fake_claim("c", uses=("b",))})
    assert [c.id for c in claims.select(["c"])] == ["a", "b", "c"]
    assert [c.id for c in claims.select(["b"])] == ["a", "b"]
    assert claims.unknown_patterns(["c", "zz*"]) == ["zz*"]


def test_case_to_dict_encodes_non_finite_sides():
    d = Case("g", 1.0, None, float("inf"), float("nan"), H).to_dict()
    assert d["lhs"] == "inf" and d["rhs"] is None and d["verdict"] == "holds"


# ------------------------------------------------------- serialization (read by the CLI/JSON)


def test_case_to_dict_has_every_field():
    c = Case("g", 4.0, 0.5, 1.0, 2.0, V, [0.9, 1.1], [1.9, 2.1], {"reason": "x", "k": 1})
    assert c.to_dict() == {"graph": "g", "rho": 4.0, "delta": 0.5, "lhs": 1.0, "rhs": 2.0,
                           "verdict": "violated", "lhs_enclosure": [0.9, 1.1],
                           "rhs_enclosure": [1.9, 2.1], "reason": "x", "k": 1}


@pytest.mark.parametrize("x, out", [(None, None), (float("nan"), None), (float("inf"), "inf"),
                                    (float("-inf"), "-inf"), (-2.5, -2.5), (0.0, 0.0)])
def test_num_encodes_non_finite_values(x, out):
    assert claims._num(x) == out


def test_result_and_claim_to_dict_have_every_field():
    c = Claim("a.b", "Lemma 1", "it holds", ("x", "y"), None)
    assert c.to_dict() == {"id": "a.b", "ref": "Lemma 1", "statement": "it holds",
                           "uses": ["x", "y"]}
    case = Case("g", 1.0, None, 1.0, 2.0, H)
    r = Result(c, H, Rigor.CERTIFIED, "why", coverage="cov", method="m", margin=float("-inf"),
               margin_kind="absolute", tolerance={"t": 1}, cases=[case], witness={"w": 1},
               details={"d": 2}, proof_scope="cases")
    assert r.to_dict() == {
        "id": "a.b", "ref": "Lemma 1", "statement": "it holds", "uses": ["x", "y"],
        "verdict": "holds", "rigor": "certified", "proof_scope": "cases",
        "coverage": "cov", "method": "m",
        "margin": "-inf", "margin_kind": "absolute", "reason": "why", "tolerance": {"t": 1},
        "cases": [case.to_dict()], "witness": {"w": 1}, "details": {"d": 2}}


# --------------------------------------------------------------- registry and selection


def test_claim_decorator_registers_once(registry):
    def check(ws):
        return None
    assert claims.claim("x.y", "ref", "stmt", uses=["a", "b"])(check) is check
    assert registry == {"x.y": Claim("x.y", "ref", "stmt", ("a", "b"), check)}
    with pytest.raises(RuntimeError, match="'x.y' registered twice"):
        claims.claim("x.y", "ref2", "stmt2")(check)
    claims.claim("x.z", "r", "s")(check)
    assert registry["x.z"].uses == ()


def test_load_all_registers_the_real_claims_in_module_order():
    reg = claims.load_all()
    assert reg is claims.REGISTRY
    assert "thm1.bound_M" in reg and "cond.spanning_tree" in reg


def test_select_without_patterns_takes_everything_once_in_dependency_order(registry):
    registry.update({"a": fake_claim("a"), "b": fake_claim("b", uses=("a",)),
                     "c": fake_claim("c", uses=("a", "unregistered")),
                     "d": fake_claim("d", uses=("b", "c", "a"))})
    for patterns in (None, []):
        assert [c.id for c in claims.select(patterns)] == ["a", "b", "c", "d"]
    # a diamond: "a" appears once; a use that is not registered is skipped
    assert [c.id for c in claims.select(["d"])] == ["a", "b", "c", "d"]
    assert [c.id for c in claims.select(["c"])] == ["a", "c"]


def test_case_verdict_is_strict_by_default():
    assert claims.case_verdict(1.0, 1.0, 0.0) is I
    assert claims.case_verdict(1.0, 1.5, 0.5) is I
    assert claims.case_verdict(1.0, 1.0, 0.0, strict=False) is H


# ------------------------------------------------------------------- gates and run_claims


def test_gate_names_every_weak_use(registry):
    a, b = fake_claim("a", verdict=V), fake_claim("b", verdict=I)
    c = fake_claim("c", uses=("a", "b", "missing"))
    registry.update(a=a, b=b, c=c)
    out = {r.claim.id: r for r in claims.run_claims([a, b, c], FakeWorkspace())}
    assert out["c"].reason == ("its own cases hold, but it uses a (violated), b (inconclusive), "
                               "missing (not run); c ok")


def test_failing_hypothesis_skips_per_graph_hypotheses_and_keeps_looking(registry):
    st, cx = fake_claim("cond.spanning_tree", verdict=NA), fake_claim("cond.x", verdict=NA)
    step = fake_claim("step", uses=("cond.spanning_tree", "cond.x"))
    registry.update({"cond.spanning_tree": st, "cond.x": cx, "step": step})
    done = {"cond.spanning_tree": result_of(st, NA), "cond.x": result_of(cx, NA, "fails")}
    cid, r = claims.failing_hypothesis(step, done)
    assert cid == "cond.x" and r is done["cond.x"]
    assert claims.failing_hypothesis(step, {"cond.spanning_tree": done["cond.spanning_tree"]}) \
        is None
    out = {r.claim.id: r for r in claims.run_claims([st, cx, step], FakeWorkspace())}
    assert out["step"].verdict is NA


def test_not_applicable_result_carries_the_condition(registry):
    cond = Claim("cond.x", "r", "s", (), lambda ws: Result(cond, NA, Rigor.SYMBOLIC, "no way"))
    step = fake_claim("step", uses=("cond.x",))
    registry.update({"cond.x": cond, "step": step})
    out = {r.claim.id: r for r in claims.run_claims([cond, step], FakeWorkspace())}
    r = out["step"]
    assert r.claim is step and r.verdict is NA and r.rigor is Rigor.SYMBOLIC
    assert r.reason == "hypothesis fails: cond.x: no way"
    assert r.coverage == "not evaluated: a hypothesis of the theorem fails for this input"
    assert r.details == {"failing_hypothesis": "cond.x"}
    r.to_dict()


def test_internal_error_result_records_the_traceback():
    c = fake_claim("a")
    try:
        raise KeyError("agent_norm")
    except KeyError as exc:
        r = claims.internal_error_result(c, exc)
    assert r.claim is c and r.verdict is I and r.rigor is Rigor.NUMERICAL
    assert r.reason == "internal error: KeyError: 'agent_norm'"
    lines = r.details["traceback"].splitlines()
    assert lines[0] == "Traceback (most recent call last):" and lines[1].startswith("  File ")
    assert lines[-1] == "KeyError: 'agent_norm'"
    assert r.details["internal_error"] is True and claims.is_internal_error(r)
    r.to_dict()


def test_checked_passes_the_workspace_and_keeps_the_claim(registry):
    ws = FakeWorkspace()
    seen = []

    def check(ws_):
        seen.append(ws_)
        return result_of(ok, H)
    ok = Claim("ok", "r", "s", (), check)
    r = claims._checked(ok, ws)
    assert seen == [ws] and r.verdict is H

    def fails(ws_):
        raise SolverError("no convergence")
    bad = Claim("bad", "r", "s", (), fails)
    r = claims._checked(bad, ws)
    assert r.claim is bad and r.rigor is Rigor.NUMERICAL and r.verdict is I
    assert r.reason == "the check could not complete: no convergence"
    r.to_dict()

    boom = Claim("boom", "r", "s", (), lambda ws_: 1 / 0)
    r = claims._checked(boom, ws)
    assert r.claim is boom and claims.is_internal_error(r) and "ZeroDivisionError" in r.reason

    junk = Claim("junk", "r", "s", (), lambda ws_: "holds")
    r = claims._checked(junk, ws)
    assert r.claim is junk and claims.is_internal_error(r)
    assert r.reason == ("internal error: TypeError: the check returned str, not a Result with "
                        "a Verdict")
    half = Claim("half", "r", "s", (), lambda ws_: Result(half, "holds", Rigor.NUMERICAL, "x"))
    r = claims._checked(half, ws)
    assert claims.is_internal_error(r) and "returned Result" in r.reason


def test_run_claims_shares_results_with_later_checks_and_reports_each(registry):
    ws = FakeWorkspace()
    seen = {}

    def b_check(ws_):
        seen["ws"] = ws_
        seen["a"] = ws_.results.get("a")
        return result_of(b, H)
    a = fake_claim("a")
    b = Claim("b", "r", "s", ("a",), b_check)
    registry.update(a=a, b=b)
    reported = []
    results = claims.run_claims([a, b], ws, on_result=reported.append)
    assert seen["ws"] is ws and seen["a"] is results[0] and seen["a"].claim is a
    assert ws.results == {"a": results[0], "b": results[1]}
    assert reported == results and all(isinstance(r, Result) for r in reported)


# ------------------------------------------------------------------- summarize_cases


def _summ(cases, **kw):
    kw.setdefault("holds_reason", "fine")
    return claims.summarize_cases(fake_claim("a"), cases, Rigor.CERTIFIED, "m", "cov", DEFAULT,
                                  **kw)


def test_summarize_cases_fills_every_field():
    c = fake_claim("a")
    cases = [_case(1.0, 2.0, H)]
    r = claims.summarize_cases(c, cases, Rigor.CERTIFIED, "meth", "cov", DEFAULT, "fine",
                               details={"k": 1})
    assert r.claim is c and r.verdict is H and r.rigor is Rigor.CERTIFIED
    assert r.method == "meth" and r.coverage == "cov" and r.margin_kind == "relative"
    assert r.tolerance == DEFAULT.as_dict() and r.cases is cases and r.details == {"k": 1}
    assert r.reason == "fine" and r.margin == 0.5
    r = claims.summarize_cases(c, cases, Rigor.CERTIFIED, "meth", "cov", DEFAULT, "fine",
                               margin_kind="absolute")
    assert r.margin_kind == "absolute" and r.details == {}
    r.to_dict()


def test_summarize_worst_case_by_the_margin_kind():
    # relative margins 0.5 and 1/3, absolute margins 1 and 5: the two kinds pick different cases
    cases = [_case(1.0, 2.0, H, 1.0), _case(10.0, 15.0, H, 2.0)]
    assert _summ(cases).margin == pytest.approx(1 / 3)
    assert _summ(cases, margin_kind="absolute").margin == 1.0


def test_summarize_margin_skips_cases_without_both_sides_and_not_applicable_ones():
    cases = [_case(1.0, 2.0, H), _case(None, 2.0, I), _case(2.0, None, I),
             _case(5.0, 1.0, NA)]
    r = _summ(cases)
    assert r.verdict is I and r.margin == 0.5


def test_summarize_witness_of_a_single_violated_case_and_of_cases_without_sides():
    r = _summ([_case(1.0, 2.0, H, 1.0), _case(3.0, 2.0, V, 2.0, "bad")])
    assert r.witness["rho"] == 2.0 and r.margin == -0.5
    # violated cases without a lhs (a witness from a solver, say): the first one
    cases = [Case("g", 5.0, None, None, None, V, extra={"reason": "first"}),
             Case("g", 6.0, None, None, None, V, extra={"reason": "second"})]
    r = _summ(cases)
    assert r.verdict is V and r.witness["rho"] == 5.0 and r.margin is None
    assert r.reason == "2 case(s) violated; worst at graph=g, rho=5: first"


def test_summarize_uses_witness_of():
    seen = []

    def witness_of(case):
        seen.append(case)
        return {"rho": case.rho, "custom": True}
    cases = [_case(3.0, 2.0, V, 2.0), _case(5.0, 2.0, V, 3.0)]
    r = _summ(cases, witness_of=witness_of)
    assert r.witness == {"rho": 3.0, "custom": True} and seen == [cases[1]]


def test_summarize_reasons_name_the_case():
    r = _summ([Case("g", 10 ** 0.5, 0.5, 3.0, 2.0, V, extra={"reason": "bad"})])
    assert r.reason == "1 case(s) violated; worst at graph=g, rho=3.16228, delta=0.5: bad"
    r = _summ([_case(1.0, 2.0, H), Case("g", 2.0, None, 1.0, 1.0, I)])
    # no reason recorded: the sentence ends at the case, without a dangling colon
    assert r.reason == "1 case(s) inconclusive; first at graph=g, rho=2"
    r = _summ([Case(None, None, None, None, None, NA, extra={"reason": "hyp"})])
    assert r.reason == "1 case(s) not applicable; first at : hyp"
    assert _summ([]).reason == "no case could be checked"


# ---------------------------------------------------------------- statement-level verdicts


def _check_statement(r, thm, done, verdict, reason):
    uses = [done[d] for d in thm.uses if d in done]
    assert r.claim is thm and r.verdict is verdict and r.reason == reason
    assert r.rigor is claims.weakest_rigor([u.rigor for u in uses])
    assert r.details == {"uses": {u.claim.id: u.verdict.value for u in uses}}
    r.to_dict()


def _done_rigor(**spec):
    out = {}
    for cid, (v, rigor) in spec.items():
        cid = cid.replace("_", ".")
        out[cid] = Result(fake_claim(cid), v, rigor, f"{cid} says so")
    return out


S, C = Rigor.SYMBOLIC, Rigor.CERTIFIED


def test_statement_result_every_branch_fills_every_field():
    thm = fake_claim("thm", uses=("cond.x", "s.a", "s.b", "step"))
    own = ("s.a", "s.b")
    done = _done_rigor(cond_x=(H, S), s_a=(V, C), s_b=(V, S), step=(H, S))
    _check_statement(claims.statement_result(thm, done, own), thm, done, V,
                     "its statement fails: s.a, s.b")
    done = _done_rigor(cond_x=(H, S), s_a=(H, C))
    _check_statement(claims.statement_result(thm, done, own), thm, done, I,
                     "not all it uses was run: s.b, step")
    done = _done_rigor(cond_x=(NA, C), s_a=(NA, S), s_b=(NA, S), step=(H, S))
    _check_statement(claims.statement_result(thm, done, own), thm, done, NA,
                     "a hypothesis fails: cond.x: cond.x says so")
    done = _done_rigor(cond_x=(H, S), s_a=(H, C), s_b=(H, S), step=(H, S))
    _check_statement(claims.statement_result(thm, done, own), thm, done, H,
                     "every claim it uses holds")
    done = _done_rigor(cond_x=(H, S), s_a=(H, C), s_b=(H, S), step=(I, S))
    _check_statement(claims.statement_result(thm, done, own), thm, done, I,
                     "its statement's own checks hold, but its proof as written does not: "
                     "step (inconclusive)")
    done = _done_rigor(cond_x=(H, S), s_a=(I, C), s_b=(H, S), step=(V, S))
    _check_statement(claims.statement_result(thm, done, own), thm, done, I,
                     "s.a (inconclusive), step (violated)")


def test_summarize_a_violated_case_without_a_rhs_is_violated():
    """A violation without two sides (the 'almost' claims: lhs = the last value, rhs = None)
    is violated with itself as the witness, alone or beside sided violations."""
    cases = [Case("g", 1e6, None, 0.5, None, V, extra={"reason": "plateau"})]
    r = _summ(cases)
    assert r.verdict is V and r.witness["rho"] == 1e6
    mixed = cases + [Case("h", 2.0, None, 3.0, 1.0, V, extra={"reason": "sided"})]
    r = _summ(mixed)
    assert r.verdict is V and r.witness["rho"] == 2.0      # the sided one, by its margin


def test_a_not_applicable_step_keeps_a_claim_from_holding(registry):
    """A proof step that did not apply to the selection (not_applicable, not a cond.*) is no
    step of this proof: the claim using it is inconclusive; a not_applicable cond.* (decided
    per graph inside the claim) does not weaken it."""
    step = fake_claim("step", verdict=NA)
    cond = fake_claim("cond.spanning_tree", verdict=NA)
    top = fake_claim("top", uses=("step",))
    other = fake_claim("other", uses=("cond.spanning_tree",))
    registry.update({"step": step, "cond.spanning_tree": cond, "top": top, "other": other})
    out = {r.claim.id: r for r in claims.run_claims([step, cond, top, other], FakeWorkspace())}
    assert out["top"].verdict is I and "step (not_applicable)" in out["top"].reason
    assert out["other"].verdict is H


def test_holding_beside_not_applicable_cases_says_where_it_does_not_apply():
    cases = [_case(1.0, 2.0, H), Case("nospan", None, None, None, None, NA,
                                      extra={"reason": "no spanning tree"})]
    r = claims.summarize_cases(fake_claim("a"), cases, Rigor.NUMERICAL, "m", "c", DEFAULT,
                               "fine")
    assert r.verdict is H
    assert r.reason == ("fine; not applicable on 1 case(s), first at graph=nospan: "
                        "no spanning tree")


@pytest.mark.parametrize("claim_id, pattern, expected", [
    ("thm1.sync", "thm1.*", True), ("thm1", "thm1.*", True), ("thm2.sync", "thm1.*", False),
    ("thm", "thm1.*", False), ("thm1x", "thm1.*", False), ("thm1.sync", "thm1.sync", True),
    ("thm1", "thm1", True), ("thm1", "thm1.sync", False)])
def test_matches_takes_the_statement_with_its_steps_and_nothing_else(claim_id, pattern,
                                                                      expected):
    assert claims.matches(claim_id, pattern) is expected


# ------------------------------------------------------------------------ proof scope


def test_a_proof_covers_only_its_cases_unless_the_check_says_more(registry):
    """Fail-closed: a certified 'holds' without an explicit scope covers its cases only; a
    proved violation settles the statement; a numerical result has no scope."""
    def certified(scope=None, verdict=H):
        def check(ws):
            return Result(claims.REGISTRY["a"], verdict, Rigor.CERTIFIED, "proved",
                          proof_scope=scope)
        return check
    for scope, verdict, want in ((None, H, "cases"), ("statement", H, "statement"),
                                 (None, V, "statement")):
        a = fake_claim("a", check=certified(scope, verdict))
        registry.update(a=a)
        r, = claims.run_claims([a], FakeWorkspace())
        assert r.proof_scope == want and claims.rigor_label(r) == (
            "certified (cases)" if want == "cases" else "certified")
    b = fake_claim("a")
    registry.update(a=b)
    r, = claims.run_claims([b], FakeWorkspace())
    assert r.rigor is Rigor.NUMERICAL and r.proof_scope is None


def test_a_certified_verdict_on_a_numerical_hypothesis_is_numerical(registry):
    """A claim proved on its own but resting on a cond.* decided in floating point only is
    numerical, and its reason names that hypothesis."""
    def numerical_hypothesis(ws):
        return Result(claims.REGISTRY["cond.x"], H, Rigor.NUMERICAL, "float64 rank test")

    def proved(ws):
        return Result(claims.REGISTRY["t.proved"], H, Rigor.CERTIFIED, "proved",
                      proof_scope="statement")
    cond = fake_claim("cond.x", check=numerical_hypothesis)
    t = fake_claim("t.proved", uses=("cond.x",), check=proved)
    registry.update({"cond.x": cond, "t.proved": t})
    out = {r.claim.id: r for r in claims.run_claims([cond, t], FakeWorkspace())}
    r = out["t.proved"]
    assert r.verdict is H and r.rigor is Rigor.NUMERICAL and r.proof_scope is None
    assert "cond.x" in r.reason and "floating point" in r.reason
    # control: the same hypothesis decided exactly leaves the proof certified
    cond2 = fake_claim("cond.x", check=lambda ws: Result(claims.REGISTRY["cond.x"], H,
                                                          Rigor.SYMBOLIC, "exact"))
    registry.update({"cond.x": cond2})
    out = {r.claim.id: r for r in claims.run_claims([cond2, t], FakeWorkspace())}
    assert out["t.proved"].rigor is Rigor.CERTIFIED


def test_witness_numbers_are_python_numbers():
    # issue 21: a witness read from the API prints 0.5, not np.float64(0.5)
    import numpy as np

    from verify.claims import Result, Rigor, Verdict

    r = Result(claim=None, verdict=Verdict.VIOLATED, rigor=Rigor.NUMERICAL, reason="",
               witness={"lhs": np.float64(0.5), "cases": [np.int64(3), (np.float32(2.0),)],
                        "name": "g"})
    assert repr(r.witness) == "{'lhs': 0.5, 'cases': [3, (2.0,)], 'name': 'g'}"


def test_a_checks_warnings_are_recorded_not_printed(capsys):
    # numpy's overflow inside a check: in the result's details, counted once per place,
    # and nothing on the terminal among the table's lines
    import warnings

    import numpy as np

    from verify.claims import Claim, Result, Rigor, Verdict, _checked

    def noisy(ws):
        for _ in range(5):
            np.float64(1e300) * np.float64(1e300)
        warnings.warn("a note", UserWarning)
        return Result(claim_, Verdict.HOLDS, Rigor.NUMERICAL, "fine")

    claim_ = Claim("test.noisy", "ref", "statement", (), noisy)
    result = _checked(claim_, None)
    captured = capsys.readouterr()
    assert captured.err == "" and captured.out == ""
    records = {r["category"]: r for r in result.details["warnings"]}
    assert records["RuntimeWarning"]["count"] == 5
    assert "overflow" in records["RuntimeWarning"]["message"]
    assert records["UserWarning"]["message"] == "a note"
    # negative control: a quiet check has no warnings entry
    quiet = Claim("test.quiet", "ref", "statement", (),
                  lambda ws: Result(quiet, Verdict.HOLDS, Rigor.NUMERICAL, "fine"))
    assert "warnings" not in _checked(quiet, None).details
