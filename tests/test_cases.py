"""The case builders and tail wiring the theorem modules share (proofs.cases): each branch of
every decision, without numerics."""

import numpy as np
import pytest

from proofs import cases as pc
from verify.claims import tail
from verify.claims import Case, Verdict
from verify.systems.graph_families import builtin_graph
from verify.systems.model import builtin_model
from verify.core.tolerances import DEFAULT, Tolerances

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
    """An unsettled tail, and a tail said to hold by a fitted rate alone, are undecided: the
    sign of a fitted rate never decides. A structural rate confirmed on the ladder decides; a
    growing ratio decides only through its evaluated witness (no case here)."""
    structural = _decision("ratio_decays", "holds")
    structural.structural = {"confirmed": True}
    decisions = {("g", "x-bar"): _decision("unsettled", "inconclusive"),
                 ("h", "pair"): _decision("ratio_grows", "violated"),
                 ("k", "x-bar"): _decision("ratio_decays", "holds"),
                 ("s", "x-bar"): structural}
    out = pc.tail_verdict_cases(decisions)
    assert [c.graph for c in out] == ["g", "k"] and all(c.verdict is I for c in out)
    assert "tail undecided" in out[0].extra["reason"] and out[0].extra["output"] == "x-bar"
    assert "fitted rate never decides" in out[1].extra["reason"]
    # an argument that covers every rho beyond the grid leaves the tails a cross-check
    assert pc.tail_verdict_cases(decisions, covered=True) == []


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


# ------------------------------------------------------------------ hypotheses and grid


class _Model:
    def __init__(self, A, B, E):
        self.A, self.B, self.E = np.asarray(A, float), np.asarray(B, float), np.asarray(E, float)


class _HypWS:
    def __init__(self, model, tol=DEFAULT):
        self.model, self.tol = model, tol


def test_hypotheses_per_graph_and_model():
    good = _HypWS(builtin_model("paper"))
    assert pc.hypotheses(good, builtin_graph("path:3")) == []
    assert pc.hypotheses(good, builtin_graph("path:3"), disturbance=True) == []
    nospan = builtin_graph("nospan:3:0")
    failing = pc.hypotheses(good, nospan)
    assert [c.name for c in failing] == ["spanning_tree"] and failing[0].holds is False
    # E outside im B fails only when the disturbance matters
    outside = _HypWS(_Model([[-1.0, 0.0], [0.0, -1.0]], [[1.0], [0.0]], [[0.0], [1.0]]))
    assert pc.hypotheses(outside, builtin_graph("path:3")) == []
    failing = pc.hypotheses(outside, builtin_graph("path:3"), disturbance=True)
    assert [c.name for c in failing] == ["im_E_in_im_B"]
    unstable = _HypWS(_Model([[1.0]], [[1.0]], [[1.0]]))
    failing = pc.hypotheses(unstable, nospan, disturbance=True)
    assert [c.name for c in failing] == ["spanning_tree", "closed_lhp"]


def test_hypotheses_use_the_workspace_tolerances():
    # n = 41 > EXACT_SPECTRUM_MAX_ORDER: an eigenvalue 0.6 is outside the default band (0.51)
    # but inside a wide one (0.8), where the answer is undecided (None), not failing
    A = np.zeros((41, 41))
    A[0, 0] = 0.6
    model = _Model(A, np.eye(41)[:, :1], np.eye(41)[:, :1])
    g = builtin_graph("path:3")
    assert [c.name for c in pc.hypotheses(_HypWS(model), g)] == ["closed_lhp"]
    assert pc.hypotheses(_HypWS(model, Tolerances(definiteness_factor=1e10)), g) == []


class _Graph:
    name = "G"


class _Failing:
    def __init__(self, reason):
        self.reason = reason


def test_grid_and_not_applicable_case():
    ws = _WS([0.5, 1.0, 4.0, 4.0])
    assert pc.grid(ws) == [1.0, 4.0]
    assert pc.grid(ws, (10.0, 4.0)) == [1.0, 4.0, 10.0]
    assert pc.grid(_WS([0.5]), (2.0,)) == [2.0]
    c = pc.not_applicable_case(_Graph(), 4.0, [_Failing("no tree"), _Failing("other")])
    assert c == Case("G", 4.0, None, None, None, NA, extra={"reason": "hypothesis fails: no tree"})


def test_result_summarizes_under_the_registered_claim(monkeypatch):
    from verify import claims
    from verify.claims import Claim, Rigor
    cl = Claim("x.bound", "ref", "s", (), None)
    monkeypatch.setattr(claims, "REGISTRY", {"x.bound": cl})

    class WS:
        tol = DEFAULT
    cases = [Case("g", 1.0, None, 1.0, 2.0, H), Case("g", 2.0, None, 10.0, 15.0, H)]
    r = pc.result(WS(), "x.bound", cases, Rigor.CERTIFIED, "meth", "cov", "holds because")
    assert r.claim is cl and r.verdict is H and r.rigor is Rigor.CERTIFIED
    assert (r.method, r.coverage, r.reason, r.margin_kind) == ("meth", "cov", "holds because",
                                                               "relative")
    assert r.margin == pytest.approx(1 / 3) and r.cases is cases and r.details == {}
    assert r.tolerance == DEFAULT.as_dict()
    r = pc.result(WS(), "x.bound", cases, Rigor.CERTIFIED, "meth", "cov", "ok",
                  margin_kind="absolute", details={"k": 1})
    assert r.margin_kind == "absolute" and r.margin == 1.0 and r.details == {"k": 1}


# ------------------------------------------------------------------- bound_case edges


@pytest.mark.parametrize("lhs, rhs, err, verdict", [
    ((1.0, 1.0, 1.5), 2.0, 0.5, I),        # upper == rhs - error: not below
    ((1.0, 1.0, 1.4375), 2.0, 0.5, H),
    ((3.0, 2.5, 3.0), 2.0, 0.5, I),        # lower == rhs + error: not above
    ((3.0, 2.5625, 3.0), 2.0, 0.5, V)])
def test_bound_case_edges(lhs, rhs, err, verdict):
    c = pc.bound_case("g", 4.0, lhs, rhs, err)
    assert c.verdict is verdict and (c.graph, c.rho, c.rhs) == ("g", 4.0, rhs)
    assert c.extra == {}


def test_bound_case_default_error_is_zero():
    c = pc.bound_case("g", 4.0, (1.0, 0.9, 1.5), 2.0)
    assert c.verdict is H and c.rhs_enclosure == [2.0, 2.0]
    assert pc.bound_case("g", 4.0, (2.0, 2.0, 2.0), 2.0).verdict is I


def test_worst_ratio_is_by_ratio_not_product():
    cs = [Case("a", 1.0, None, 1.0, 0.5, V), Case("b", 2.0, None, 3.0, 2.0, V),
          Case("c", 3.0, None, 1.0, 0.0, H)]
    assert pc.worst_ratio(cs) == {"graph": "a", "rho": 1.0, "ratio": 2.0, "lhs": 1.0, "rhs": 0.5}


# ------------------------------------------------------------------- final_bound_cases


class _Cert:
    def __init__(self, Y, residual):
        self.Y, self.residual = Y, residual


class _H2:
    """What final_bound_cases reads of an H2 result (N = 3, n = 1)."""

    def __init__(self, value, lower, upper):
        self.value, self.lower, self.upper = value, lower, upper
        # pairs: (1, 2) -> 1 + 9 - 1.8 = 8.2, (1, 3) -> 1, (2, 3) -> 9 (the largest)
        self.gramian = np.array([[1.0, 0.9], [0.9, 9.0]])
        self.residual = 0.01
        self.certificate = _Cert(np.eye(2), 0.5)          # scale 0.01 / (1 - 0.5) = 0.02


def test_final_bound_cases_both_outputs():
    g = builtin_graph("path:3")
    h2 = _H2(3.5, 3.4, 3.6)
    case, pair = pc.final_bound_cases(g, 4.0, h2, 1, 4.0, 3.55, "M", 16.0,
                                      extra={"origin": "selection"})
    err = pc.FINAL_BOUND_REL_ERROR * 4.0
    assert (case.graph, case.rho, case.lhs, case.rhs) == ("path:3", 4.0, 3.5, 4.0)
    assert case.lhs_enclosure == [3.4, 3.6] and case.rhs_enclosure == [4.0 - err, 4.0 + err]
    assert case.verdict is H
    assert case.extra == {
        "origin": "selection", "output": "x-bar (stacked, node N as reference)", "M": 16.0,
        "corrected_bound": 3.55, "corrected_holds": False, "ratio": 3.5 / 4.0,
        "reason": "x-bar (stacked, node N as reference): H2 3.5 vs M/rho 4 (ratio 0.875)"}
    lo, hi = np.sqrt(9.0 - 0.02), np.sqrt(9.0 + 0.02)
    assert (pair.graph, pair.rho, pair.lhs, pair.rhs) == ("path:3", 4.0, 3.0, 4.0)
    assert pair.lhs_enclosure == [pytest.approx(lo), pytest.approx(hi)]
    assert pair.rhs_enclosure == [4.0 - err, 4.0 + err] and pair.verdict is H
    assert pair.extra == {
        "origin": "selection", "output": "pairwise x_2 - x_3 (the largest pair)", "pair": [2, 3],
        "M": 16.0, "corrected_bound": 3.55, "corrected_holds": True, "ratio": 0.75,
        "reason": "pairwise x_2 - x_3 (the largest pair): H2 3 vs M/rho 4 (ratio 0.75)"}


def test_final_bound_cases_verdicts_and_defaults():
    g = builtin_graph("path:3")
    case, pair = pc.final_bound_cases(g, 10.0, _H2(3.5, 3.4, 3.6), 1, 3.2, None, "W", 32.0)
    assert case.verdict is V and pair.verdict is H       # 3.4 > 3.2; pair 2.997..3.003 < 3.2
    assert case.extra["output"].startswith("x-bar") and "origin" not in case.extra
    assert case.extra["corrected_holds"] is False and pair.extra["corrected_holds"] is False
    assert case.extra["W"] == 32.0 and pair.extra["ratio"] == 3.0 / 3.2
    case, pair = pc.final_bound_cases(g, 10.0, _H2(3.5, 3.4, 3.6), 1, 3.0, 4.0, "W", 32.0)
    assert pair.verdict is I and case.verdict is V       # the pair's enclosure straddles 3
    assert case.extra["corrected_holds"] is True and pair.extra["corrected_holds"] is True
    # the largest pair by its H2 value, not by its indices: (1, 2) -> 1 + 4 + 2 = 7
    h2 = _H2(3.5, 3.4, 3.6)
    h2.gramian = np.array([[1.0, -1.0], [-1.0, 4.0]])
    _, pair = pc.final_bound_cases(g, 10.0, h2, 1, 3.0, 4.0, "W", 32.0)
    assert pair.extra["pair"] == [1, 2] and pair.lhs == pytest.approx(np.sqrt(7.0))
    assert pair.extra["output"] == "pairwise x_1 - x_2 (the largest pair)"


# --------------------------------------------------------------------- tail wiring


def test_decide_tails_passes_the_structural_rate_of_each_group():
    f = lambda r: 2.0 * r ** -0.5 * (1 + 0.015 * (-1) ** round(2 * np.log10(r)))  # noqa: E731

    def case_at(key, rho):
        lhs, rhs = f(rho), 4.0 * rho ** -0.5
        return Case(key[0], rho, None, lhs, rhs, H if lhs < rhs else V)
    keys = []

    def structural_of(key):
        keys.append(key)
        return {"exponent": 0.5, "coefficient": 2.0, "argument": "exact"}
    group = [case_at(("g", "x"), r) for r in tail.ladder(1e6)]
    out = pc.decide_tails(list(group), {("g", "x"): group}, 0.5, case_at, structural_of)
    d = out[("g", "x")]
    assert keys == [("g", "x")] and d.structural["confirmed"]
    assert d.kind == "ratio_constant" and d.evaluated_rho == []


def test_tail_verdict_cases_with_plain_keys():
    out = pc.tail_verdict_cases({"graph-a": _decision("unsettled", "inconclusive")})
    assert len(out) == 1 and out[0].graph == "graph-a" and out[0].extra["output"] is None
    assert out[0].extra["reason"] == "tail undecided: unsettled argument"


def test_tail_summary_names():
    d1, d2 = _decision("ratio_grows", "violated"), _decision("unsettled", "inconclusive")
    assert pc.tail_summary({("g", "x-bar"): d1, "path:3": d2}) == {"g / x-bar": d1.to_dict(),
                                                                    "path:3": d2.to_dict()}


def test_tail_coverage_range():
    decisions = {"a": _decision("ratio_grows", "violated"),
                 "b": _decision("ratio_decays", "holds")}
    assert pc.tail_coverage(_WS([4.0]), decisions, "base") == (
        "base; beyond the grid (1..1e+06): the rate argument (ratio_decays, ratio_grows; "
        "see details.tail)")
    assert pc.tail_coverage(_WS([]), {}, "b").startswith("b; beyond the grid (1..1e+06)")
    assert pc.tail_coverage(_WS([1e7]), {}, "b").startswith("b; beyond the grid (1..1e+07)")


def test_searched_beyond_defaults():
    out = pc.searched_beyond(_WS([4.0, 1.0]))
    assert out == {"rho_max": 1e6, "count": 12,
                   "why": "the bound claims search rho beyond the selection to decide 'for "
                          "every rho >= 1'"}
    out = pc.searched_beyond(_WS([]), {"a": _decision("k", "h", rhos=[2e7, 3e6])},
                             extra_rhos=(5.0,), why="w")
    assert out == {"rho_max": 2e7, "count": 3, "why": "w"}


def test_drop_search_failures_records():
    fail = Case("g", 1e7, None, None, 2.0, I, extra={"origin": "tail", "output": "pair",
                                                      "reason": "float"})
    kept, failures = pc.drop_search_failures([fail])
    assert kept == [] and failures == [{"graph": "g", "rho": 1e7, "output": "pair",
                                        "reason": "float"}]


def test_corrected_phrase_never_calls_missing_evidence_a_failure():
    from proofs.cases import corrected_phrase

    def case(holds, verdict=Verdict.HOLDS, rho=4.0):
        return Case("g", rho, None, 1.0 if holds is not None else None,
                    2.0 if holds is not None else None, verdict,
                    extra={} if holds is None else {"corrected_holds": holds})

    assert corrected_phrase([case(True), case(True)]) == "holds on every case"
    assert corrected_phrase([case(True), case(None, Verdict.INCONCLUSIVE, None)]).startswith(
        "holds on every evaluated case (1); 1 case(s) without values")
    assert corrected_phrase([case(True), case(False, rho=1e6), case(False)]) == \
        "FAILS at graph=g, rho=1e+06 and 1 more case(s)"
    assert corrected_phrase([case(True), case(False, rho=2.0)]) == "FAILS at graph=g, rho=2"
    assert corrected_phrase([case(None, Verdict.INCONCLUSIVE)]) == "not evaluated on any case"
    assert corrected_phrase([case(False, Verdict.NOT_APPLICABLE)]) == "not evaluated on any case"
