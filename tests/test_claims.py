"""The verdict logic itself (verify.claims): combination, margins, gates, fail-safe runs,
statement-level verdicts and exit codes. Fast and free of numerics, so that a mutation of
any branch of the verdict logic makes one of these fail."""

import pytest

from verify import claims
from verify.claims import Case, Claim, Result, Rigor, Verdict
from verify.errors import SolverError
from verify.tolerances import DEFAULT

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
    # but a statement claim that was checked and holds is not hidden by it
    r = claims.statement_result(thm, _done(cond_x=NA, s_a=H), ("s.a",))
    assert r.verdict is I


def test_select_orders_uses_first(registry):
    registry.update({"a": fake_claim("a"), "b": fake_claim("b", uses=("a",)),
                     "c": fake_claim("c", uses=("b",))})
    assert [c.id for c in claims.select(["c"])] == ["a", "b", "c"]
    assert [c.id for c in claims.select(["b"])] == ["a", "b"]
    assert claims.unknown_patterns(["c", "zz*"]) == ["zz*"]


def test_case_to_dict_encodes_non_finite_sides():
    d = Case("g", 1.0, None, float("inf"), float("nan"), H).to_dict()
    assert d["lhs"] == "inf" and d["rhs"] is None and d["verdict"] == "holds"
