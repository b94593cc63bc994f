"""The case builders and tail wiring the theorem modules share (proofs.cases): each branch of
every decision, without numerics."""

import pytest

from proofs import cases as pc
from verify import tail
from verify.claims import Case, Verdict

H, V, I, NA = Verdict.HOLDS, Verdict.VIOLATED, Verdict.INCONCLUSIVE, Verdict.NOT_APPLICABLE


@pytest.mark.parametrize("lhs, rhs, err, verdict", [
    ((1.0, 0.9, 1.1), 2.0, 0.1, H),        # upper 1.1 < 1.9
    ((1.0, 0.9, 1.95), 2.0, 0.1, I),       # upper inside the band
    ((3.0, 2.2, 3.1), 2.0, 0.1, V),        # lower 2.2 > 2.1
    ((3.0, 2.05, 3.1), 2.0, 0.1, I),       # lower inside the band
    ((2.0, 1.9, 2.1), 2.0, 0.0, I)])       # enclosure straddles
def test_bound_case(lhs, rhs, err, verdict):
    c = pc.bound_case("g", 1.0, lhs, rhs, err, extra={"k": 1})
    assert c.verdict is verdict
    assert c.lhs == lhs[0] and c.lhs_enclosure == [lhs[1], lhs[2]]
    assert c.rhs_enclosure == [rhs - err, rhs + err] and c.extra == {"k": 1}


def test_corrected_verdict_needs_both_sides():
    assert pc.corrected_verdict(1.0, 2.0) is True
    assert pc.corrected_verdict(2.0, 2.0) is False
    assert pc.corrected_verdict(None, 2.0) is False
    assert pc.corrected_verdict(1.0, None) is False


def _c(verdict=H, **extra):
    return Case("g", 1.0, None, 1.0, 2.0, verdict, extra=extra)


def test_all_corrected_hold_counts_missing_evidence_as_failing():
    assert pc.all_corrected_hold([_c(corrected_holds=True), _c(corrected_holds=True)])
    assert not pc.all_corrected_hold([_c(corrected_holds=True), _c()])          # missing
    assert not pc.all_corrected_hold([_c(corrected_holds=True), _c(corrected_holds=False)])
    assert not pc.all_corrected_hold([])
    assert not pc.all_corrected_hold([_c(NA)])
    assert pc.all_corrected_hold([_c(corrected_holds=True), _c(NA)])


def test_drop_search_failures_only_beyond_the_selection():
    fail = Case("g", 1e7, None, None, 2.0, I, extra={"origin": "search", "reason": "float"})
    tailfail = Case("g", 1e8, None, None, 2.0, I, extra={"origin": "tail", "reason": "x"})
    user = Case("g", 4.0, None, None, 2.0, I, extra={"origin": "user", "reason": "float"})
    ok = Case("g", 1e7, None, 1.0, 2.0, H, extra={"origin": "search"})
    bad = Case("g", 1e7, None, 3.0, 2.0, V, extra={"origin": "search"})
    kept, failures = pc.drop_search_failures([fail, tailfail, user, ok, bad])
    assert kept == [user, ok, bad]
    assert [f["rho"] for f in failures] == [1e7, 1e8] and failures[0]["reason"] == "float"


def test_worst_ratio():
    cs = [Case("a", 1.0, None, 1.0, 2.0, H), Case("b", 2.0, None, 3.0, 2.0, V),
          Case("c", 3.0, None, None, 2.0, I)]
    w = pc.worst_ratio(cs)
    assert w["graph"] == "b" and w["ratio"] == pytest.approx(1.5)
    assert pc.worst_ratio([]) is None


def _decision(kind, hint, rhos=(), growth=None):
    return tail.TailDecision(kind, hint, f"{kind} argument", growth=growth,
                             evaluated_rho=list(rhos))


def test_tail_verdict_cases_only_for_undecided_tails():
    decisions = {("g", "x-bar"): _decision("unsettled", "inconclusive"),
                 ("h", "pair"): _decision("ratio_grows", "violated"),
                 ("k", "x-bar"): _decision("ratio_decays", "holds")}
    out = pc.tail_verdict_cases(decisions)
    assert len(out) == 1 and out[0].verdict is I and out[0].graph == "g"
    assert "tail undecided" in out[0].extra["reason"] and out[0].extra["output"] == "x-bar"


def test_largest_growth_and_format():
    d = {"a": _decision("ratio_grows", "violated", growth=0.5),
         "b": _decision("ratio_decays", "holds", growth=-0.2),
         "c": _decision("unsettled", "inconclusive")}
    assert pc.largest_growth(d) == 0.5
    assert pc.largest_growth({}) is None
    assert pc.fmt_exponent(None) == "?" and pc.fmt_exponent(0.5) == "0.5"


class _Sel:
    def __init__(self, rhos):
        self.rhos = rhos


class _WS:
    def __init__(self, rhos):
        self.selection = _Sel(rhos)


def test_searched_beyond():
    ws = _WS([4.0, 10.0])
    out = pc.searched_beyond(ws, {"a": _decision("ratio_grows", "violated", rhos=[5e6])},
                             extra_rhos=(4.0, 1e6))
    assert out["rho_max"] == 5e6 and out["count"] == 2
    assert pc.searched_beyond(ws, {}, extra_rhos=(4.0,)) is None


def test_tail_coverage_names_the_range_and_kinds():
    ws = _WS([4.0])
    text = pc.tail_coverage(ws, {"a": _decision("ratio_grows", "violated", rhos=[5e6])}, "base")
    assert text.startswith("base; beyond the grid (1..5e+06)") and "ratio_grows" in text


def test_decide_tails_marks_the_rungs_it_adds():
    f = lambda r: 2.0 / r ** 0.5  # noqa: E731

    def case_at(key, rho):
        lhs, rhs = f(rho), 1e5 / rho
        return Case(key[0], rho, None, lhs, rhs, H if lhs < rhs else V)

    group = [case_at(("g", "x"), r) for r in tail.ladder(1e6)]
    cases = list(group)
    out = pc.decide_tails(cases, {("g", "x"): group}, 1.0, case_at)
    d = out[("g", "x")]
    assert d.witness_rho and d.witness_rho > 1e9
    added = [c for c in cases if c.extra.get("origin") == "tail"]
    assert added and all(c.rho > 1e6 for c in added)


def test_decide_tails_seeks_one_witness_only_once_the_claim_is_violated():
    calls = []

    def case_at(key, rho):
        calls.append(rho)
        raise tail.VerifyError("no numerics here")

    f = lambda r: 2.0 / r ** 0.5  # noqa: E731
    group = [Case("g", r, None, f(r), 1e5 / r, H) for r in tail.ladder(1e6)]
    other = Case("h", 1.0, None, 3.0, 1.0, V)
    pc.decide_tails([other] + group, {("g", "x"): group}, 1.0, case_at)
    assert len(calls) == 1
    calls.clear()
    pc.decide_tails(list(group), {("g", "x"): list(group)}, 1.0, case_at)
    assert len(calls) == len(tail.WITNESS_FACTORS)
