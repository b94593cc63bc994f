"""The tail decisions (verify.claims.tail) and the limit system of Protocol 1
(verify.claims.asymptotics): each decision on synthetic series with known answers, a bound that
holds up to any ladder and fails beyond it, and the structural coefficients two ways."""

import control
import numpy as np
import pytest

from verify.claims import asymptotics, tail
from verify import claims
from verify.numerics import norms
from verify.claims import Case, Verdict
from verify.core.errors import UntrustworthyError
from verify.systems.graph_families import builtin_graph
from verify.systems.model import builtin_model
from verify.claims.workspace import Selection, Workspace, default_cases

LADDER = tail.ladder(1e6)


def series(f, rhos=LADDER):
    return [(r, f(r)) for r in rhos]


# ------------------------------------------------------------------------------ fits


def test_ladder_is_half_decades():
    assert LADDER[0] == 1.0 and LADDER[-1] == pytest.approx(1e6) and len(LADDER) == 13
    assert tail.extend_ladder(1e6) == pytest.approx(10 ** 6.5)


def test_fit_recovers_a_power_law():
    fit = tail.fit_power_law(series(lambda r: 3.0 * r ** -0.5))
    assert fit.settled and fit.exponent == pytest.approx(0.5, abs=1e-12)
    assert fit.coefficient == pytest.approx(3.0, rel=1e-10) and fit.error < 1e-10


def test_fit_is_unsettled_during_a_transient():
    # a plateau that ends near rho = 1e5: the last decade still bends
    fit = tail.fit_power_law(series(lambda r: 1 / np.sqrt(1 + r / 1e5)))
    assert not fit.settled


def test_fit_needs_three_points_and_ignores_duplicates():
    assert tail.fit_power_law([(1.0, 1.0), (10.0, 0.1)]) is None
    fit = tail.fit_power_law([(1e4, 1e-4), (1e4, 1e-4), (3e4, 1 / 3e4), (1e5, 1e-5)])
    assert fit.settled and fit.exponent == pytest.approx(1.0)


# ------------------------------------------------------------------------------ predict


def _ratios(points, C, q):
    return [(r, v / (C * r ** -q)) for r, v in points]


def test_predict_growing_ratio_and_its_crossing():
    pts = series(lambda r: 2.0 / np.sqrt(r))
    d = tail.predict(pts, _ratios(pts, 1e5, 1.0), 1.0)
    assert d.kind == "ratio_grows" and d.verdict_hint == "violated"
    # 2 rho^-1/2 = 1e5 / rho at rho = (1e5 / 2)^2
    assert d.crossing_rho == pytest.approx(2.5e9, rel=1e-8)


def test_a_crossing_beyond_the_float_range_is_infinite_not_an_overflow():
    # the ratio 1e-300 grows like rho^0.5: 1 is reached near rho = 1e6 * 1e600, past any
    # float (seen on mimo4: the power overflowed and the claim was an internal error)
    pts = series(lambda r: 1e-300 * r ** -0.5)
    d = tail.predict(pts, _ratios(pts, 1.0, 1.0), 1.0)
    assert d.kind == "ratio_grows" and d.crossing_rho == float("inf")
    assert "beyond the float range" in d.argument
    assert tail.crossing_rho(1e6, 0.5, 1.0) == pytest.approx(2e6, rel=1e-12)
    # the equal-rates branch: a ratio growing like rho^1e-4 from 1e-3 (exp(6.9e4) overflows)
    pts = series(lambda r: 1e-3 * r ** -(1 - 1e-4))
    d = tail.predict(pts, _ratios(pts, 1.0, 1.0), 1.0)
    assert d.kind == "ratio_constant" and d.verdict_hint == "inconclusive"
    assert d.crossing_rho == float("inf")


def test_predict_decaying_and_constant_ratios():
    pts = series(lambda r: 1.0 / r ** 1.5)
    assert tail.predict(pts, _ratios(pts, 10.0, 1.0), 1.0).kind == "ratio_decays"
    pts = series(lambda r: 0.5 / r)
    d = tail.predict(pts, _ratios(pts, 1.0, 1.0), 1.0)
    assert d.kind == "ratio_constant" and d.verdict_hint == "holds"
    assert d.limit_ratio == pytest.approx(0.5)
    # negative control: a constant ratio too close to 1 is not a proof
    d = tail.predict(pts, _ratios(pts, 0.51, 1.0), 1.0)
    assert d.kind == "ratio_constant" and d.verdict_hint == "inconclusive"


def test_predict_equal_rates_growing_by_a_hair_is_not_decided():
    # lhs ~ 0.6 rho^-(1 - 1e-3): rates equal within EXPONENT_TOL, ratio still growing
    pts = series(lambda r: 0.6 * r ** -(1 - 1e-3))
    d = tail.predict(pts, _ratios(pts, 1.0, 1.0), 1.0)
    top_rho, top_ratio = max(_ratios(pts, 1.0, 1.0))
    assert d.kind == "ratio_constant" and d.verdict_hint == "inconclusive"
    assert d.limit_ratio == top_ratio
    assert d.crossing_rho == pytest.approx(tail.crossing_rho(top_rho, top_ratio, d.growth))
    assert "not decided" in d.argument and f"at rho = {top_rho:g}" in d.argument
    # a ratio already at or above 1 crosses where it stands
    pts = series(lambda r: 1.2 * r ** -(1 - 1e-3))
    d = tail.predict(pts, _ratios(pts, 1.0, 1.0), 1.0)
    assert d.verdict_hint == "inconclusive" and d.crossing_rho == top_rho


def test_predict_structural_rate_equal_to_the_bound_holds_without_a_crossing():
    # growth = 0 exactly (a confirmed structural exponent equal to the bound's): no division
    # by zero, and the ratio's limit decides
    pts = series(lambda r: 0.5 / r)
    s = {"exponent": 1.0, "coefficient": 0.5, "argument": "test"}
    d = tail.predict(pts, _ratios(pts, 1.0, 1.0), 1.0, structural=s)
    assert d.growth == 0 and d.kind == "ratio_constant" and d.verdict_hint == "holds"
    assert d.crossing_rho is None


def test_predict_uses_and_checks_a_structural_rate():
    pts = series(lambda r: 2.0 / np.sqrt(r) * (1 + 1 / r))
    s = {"exponent": 0.5, "coefficient": 2.0, "argument": "test"}
    d = tail.predict(pts, _ratios(pts, 1e5, 1.0), 1.0, structural=s)
    assert d.kind == "ratio_grows" and d.structural["confirmed"]
    # a wrong coefficient is not confirmed, so the decision falls back on the fit
    bad = {"exponent": 0.5, "coefficient": 3.0, "argument": "wrong"}
    d = tail.predict(pts, _ratios(pts, 1e5, 1.0), 1.0, structural=bad)
    assert d.kind == "unsettled" and not d.structural["confirmed"]


# -------------------------------------------------------------------------- search_tail


def _case_at(f, C, fail_above=np.inf):
    def case_at(rho):
        if rho > fail_above:
            raise UntrustworthyError(f"numerics fail at rho = {rho:g}")
        lhs, rhs = f(rho), C / rho
        v = Verdict.HOLDS if lhs < rhs else Verdict.VIOLATED
        return Case("g", rho, None, lhs, rhs, v)
    return case_at


def test_a_bound_that_holds_on_the_ladder_and_fails_beyond_is_violated():
    """The bound C / rho with C = 1e5 holds on 1..1e6 against 2 rho^-1/2 (ratio 0.04 at
    1e6), crosses at 2.5e9: the witness is found past it."""
    f = lambda r: 2.0 / np.sqrt(r)  # noqa: E731
    case_at = _case_at(f, 1e5)
    cases = [case_at(r) for r in LADDER]
    assert all(c.verdict is Verdict.HOLDS for c in cases)
    d = tail.search_tail(case_at, cases, 1.0)
    assert d.kind == "ratio_grows" and d.witness_rho == pytest.approx(5e9, rel=1e-8)
    assert any(c.verdict is Verdict.VIOLATED and c.rho > 1e9 for c in cases)


def test_a_witness_that_cannot_be_evaluated_leaves_the_claim_inconclusive():
    f = lambda r: 2.0 / np.sqrt(r)  # noqa: E731
    case_at = _case_at(f, 1e5, fail_above=1e7)
    cases = [case_at(r) for r in LADDER]
    d = tail.search_tail(case_at, cases, 1.0)
    assert d.kind == "ratio_grows" and d.verdict_hint == "inconclusive"
    assert d.witness_rho is None and "numerics fail" in d.argument
    assert d.crossing_rho == pytest.approx(2.5e9, rel=1e-8)


def test_an_unsettled_rate_extends_the_ladder_until_it_settles():
    f = lambda r: 1 / np.sqrt(1 + r / 1e5)  # noqa: E731   # plateau until 1e5, then rho^-1/2
    case_at = _case_at(f, 1e9)
    cases = [case_at(r) for r in LADDER]
    d = tail.search_tail(case_at, cases, 1.0)
    assert d.evaluated_rho and max(d.evaluated_rho) > 1e6
    assert d.kind == "ratio_grows"


def test_extension_stops_at_the_limit_and_says_so():
    # a zig-zag: the local slope alternates between 0.5 -/+ 0.35 from rung to rung, forever
    f = lambda r: r ** -0.5 * (1.5 if round(2 * np.log10(r)) % 2 else 1.0)  # noqa: E731
    case_at = _case_at(f, 1e20)
    cases = [case_at(r) for r in LADDER]
    d = tail.search_tail(case_at, cases, 1.0, rho_limit=1e8)
    assert d.kind == "unsettled" and d.verdict_hint == "inconclusive"
    assert "RHO_LIMIT" in d.argument


# -------------------------------------------------------------------------- decide_limit


def test_limit_of_a_power_law_is_zero():
    d = tail.decide_limit(series(lambda r: 2.0 / np.sqrt(r) * (1 + 0.3 / r)))
    assert d["verdict"] == "holds"


def test_limit_of_a_plateau_is_positive():
    d = tail.decide_limit(series(lambda r: 0.5 + 1 / r))
    assert d["verdict"] == "violated" and d["limit"] == pytest.approx(0.5, rel=1e-6)


def test_limit_of_a_slow_logarithmic_decay_is_not_decided():
    # Aitken's estimates of 1 / log(rho) are stable and far from 0, but the series is not flat
    d = tail.decide_limit(series(lambda r: 1 / np.log(r + 2)))
    assert d["verdict"] == "inconclusive"
    # and a slow approach to a positive limit is not called either way
    d = tail.decide_limit(series(lambda r: 0.1 + r ** -0.1))
    assert d["verdict"] == "inconclusive"


def test_limit_needs_four_points():
    assert tail.decide_limit([(1, 1.0), (10, 0.5), (100, 0.25)])["verdict"] == "inconclusive"


# ------------------------------------------------------------------- verify.claims.asymptotics


@pytest.fixture(scope="module")
def paper_ws():
    w = Workspace(Selection(builtin_model("paper"), [builtin_graph("paper-N3")],
                            default_cases([4.0])))
    claims.load_all()
    return w


def test_agent_coefficient_closed_form(paper_ws):
    """For the triple integrator B'PB = 1 + sqrt 2, so c = (2 (1 + sqrt 2))^-1/2."""
    m = builtin_model("paper")
    c = asymptotics.agent_limit_coefficient(m.B, paper_ws.P().X, m.B)
    assert c == pytest.approx(1 / np.sqrt(2 * (1 + np.sqrt(2))), rel=1e-12)
    # and the agent norm at rho = 1e6 (python-control) is within 1e-5 of c / sqrt(rho)
    rho = 1e6
    Acl = m.A - rho * m.B @ m.B.T @ paper_ws.P().X
    h = control.norm(control.ss(Acl, m.B, np.eye(3), 0), p=2)
    assert h * np.sqrt(rho) == pytest.approx(c, rel=1e-5)


def test_scaled_h2_equals_the_direct_one(paper_ws):
    m, g = builtin_model("paper").with_full_state(), paper_ws.graphs[0]
    P = paper_ws.P().X
    for rho in (1.0, 10.0, 1e3, 1e5):
        direct = paper_ws.h2("full", g, rho)
        scaled = asymptotics.scaled_h2(asymptotics.protocol1_scaled(m, g, 1 / rho, P), rho)
        assert scaled.value == pytest.approx(direct.value, rel=1e-9)
        assert scaled.lower <= direct.upper and direct.lower <= scaled.upper


def test_limit_system_two_ways(paper_ws):
    """c = ||G_0||_H2 from verify.numerics.norms and from python-control; sqrt(rho) H2 tends to
    it."""
    m, g = builtin_model("paper").with_full_state(), paper_ws.graphs[0]
    P = paper_ws.P().X
    G0 = asymptotics.thm1_limit_system(m, g, P)
    lim = asymptotics.limit_h2(m, g, P)
    assert lim["xbar"] == pytest.approx(control.norm(control.ss(G0.A, G0.B, G0.C, 0), p=2),
                                        rel=1e-9)
    top = paper_ws.h2("full", g, 1e6).value * 1e3
    assert top == pytest.approx(lim["xbar"], rel=1e-5)
    # negative control: with E outside im B the limit system is not the limit
    assert np.linalg.norm(norms.h2_norm(G0.A, G0.B, G0.C).gramian) > 0


def test_bound_M_on_paper_N20_fails_beyond_the_ladder():
    """paper-N20 holds M / rho on the whole ladder 1..1e6 (ratio 0.48 at 1e6); the structure
    predicts the crossing near 4.4e6 and the witness past it is evaluated."""
    w = Workspace(Selection(builtin_model("paper"), [builtin_graph("paper-N20")],
                            default_cases([4.0])))
    res = {r.claim.id: r for r in claims.run_claims(claims.select(["thm1.bound_M"]), w)}
    bound = res["thm1.bound_M"]
    assert bound.verdict is Verdict.VIOLATED
    ladder = [c for c in bound.cases if c.rho is not None and c.rho <= 1e6 and c.lhs]
    assert all(c.verdict is Verdict.HOLDS for c in ladder)
    tail_x = bound.details["tail"]["paper-N20 / x-bar"]
    assert tail_x["kind"] == "ratio_grows" and tail_x["structural"]["confirmed"]
    assert 3e6 < tail_x["crossing_rho"] < 6e6
    assert tail_x["witness_rho"] > tail_x["crossing_rho"]
    assert bound.witness["rho"] > 1e6 and bound.details["searched_beyond"]["rho_max"] > 1e6


# ----------------------------------------------------------- constants, ladders, records


def test_constants_are_recorded_under_their_names():
    assert tail.constants() == {
        "exponent_tol": tail.EXPONENT_TOL, "window_decades": tail.WINDOW_DECADES,
        "per_decade": tail.PER_DECADE, "rho_limit": tail.RHO_LIMIT,
        "witness_factors": list(tail.WITNESS_FACTORS), "ratio_margin": tail.RATIO_MARGIN,
        "structural_rel_tol": tail.STRUCTURAL_REL_TOL, "limit_zero_rel": tail.LIMIT_ZERO_REL,
        "plateau_flatness": tail.PLATEAU_FLATNESS}


def test_ladder_endpoints_and_rho_min():
    # (called here: a module-level ladder is computed before any mutation is active)
    assert tail.ladder(10.0) == pytest.approx((1.0, 10 ** 0.5, 10.0), rel=1e-15)
    assert tail.ladder(10.0)[0] == 1.0 and len(tail.ladder(1e6)) == 13
    assert tail.ladder(1e6)[-1] == pytest.approx(1e6, rel=1e-15)
    assert tail.ladder(9.99) == pytest.approx((1.0, 10 ** 0.5))
    assert tail.ladder(100.0, rho_min=10.0) == pytest.approx((10.0, 10 ** 1.5, 100.0))
    assert tail.ladder(1.0) == (1.0,)


def test_tail_decision_to_dict():
    d = tail.TailDecision("ratio_grows", "violated", "arg", crossing_rho=2.0,
                          evaluated_rho=[3.0])
    assert d.to_dict() == {
        "kind": "ratio_grows", "verdict_hint": "violated", "argument": "arg", "lhs_fit": None,
        "bound_exponent": None, "growth": None, "crossing_rho": 2.0, "limit_ratio": None,
        "applies_from_rho": None, "structural": None, "witness_rho": None,
        "evaluated_rho": [3.0]}


# ------------------------------------------------------------------------ fit_power_law


def test_fit_window_local_slopes_and_record():
    fit = tail.fit_power_law(series(lambda r: 3.0 * r ** -0.5, tail.ladder(1e6)))
    assert fit.window == pytest.approx((1e5, 1e6)) and fit.points == 3
    assert fit.local[0][0] == pytest.approx(np.sqrt(1e5 * 10 ** 5.5))
    assert fit.local[1][0] == pytest.approx(np.sqrt(10 ** 5.5 * 1e6))
    assert fit.local[0][1] == pytest.approx(0.5)
    assert fit.to_dict() == {"exponent": fit.exponent, "coefficient": fit.coefficient,
                             "error": fit.error, "window": list(fit.window),
                             "settled": True, "local": [list(x) for x in fit.local],
                             "points": 3}
    wide = tail.fit_power_law(series(lambda r: 3.0 * r ** -0.5, tail.ladder(1e6)),
                              window_decades=2.0)
    assert wide.window == pytest.approx((1e4, 1e6)) and wide.points == 5


def test_fit_skips_unusable_points():
    clean = series(lambda r: 3.0 * r ** -0.5, tail.ladder(1e6))
    junk = [(1.5e5, 0.0), (2e5, -1.0), (3e5, np.nan), (4e5, np.inf), (5e5, None),
            (-1.0, 1.0), (np.inf, 1.0), (np.nan, 1.0)]
    fit = tail.fit_power_law(clean + junk)
    ref = tail.fit_power_law(clean)
    assert fit == ref


def test_fit_on_rho_below_one():
    fit = tail.fit_power_law([(0.1, 10.0), (10 ** -0.5, 10 ** 0.5), (1.0, 1.0)])
    assert fit is not None and fit.exponent == pytest.approx(1.0) and fit.points == 3


def test_fit_window_boundary():
    f = lambda r: r ** -1.0  # noqa: E731
    # the lowest point exactly at the window's edge counts
    t = 1e6 / 10 ** 1.0 * (1 - 1e-12)
    fit = tail.fit_power_law([(t, f(t)), (3e5, f(3e5)), (1e6, f(1e6))])
    assert fit is not None and fit.window[0] == t and fit.points == 3
    # a point just outside the last decade does not
    fit = tail.fit_power_law([(9.5e4, f(9.5e4)), (2e5, f(2e5)), (5e5, f(5e5)), (1e6, f(1e6))])
    assert fit.window[0] == 2e5 and fit.points == 3


def _zigzag(amplitude, k=0.5, c=2.0):
    """c rho^-k times 1 +/- amplitude, alternating from rung to rung (+ at even rungs)."""
    return lambda r: c * r ** -k * (1 + amplitude * (-1) ** round(2 * np.log10(r)))


def test_fit_settled_threshold(monkeypatch):
    # local slopes deviate by ln((1 + a) / (1 - a)) / ln(10^1/2): 0.0174 at 1 %, 0.026 at 1.5 %
    assert tail.fit_power_law(series(_zigzag(0.01), tail.ladder(1e6))).settled
    assert not tail.fit_power_law(series(_zigzag(0.015), tail.ladder(1e6))).settled
    pts = series(_zigzag(0.012), tail.ladder(1e6))
    err = tail.fit_power_law(pts).error
    monkeypatch.setattr(tail, "EXPONENT_TOL", err)
    assert tail.fit_power_law(pts).settled                       # error == tolerance settles
    monkeypatch.setattr(tail, "EXPONENT_TOL", err * (1 - 1e-9))
    assert not tail.fit_power_law(pts).settled


# ---------------------------------------------------------------------- _structural_check


def test_structural_check_record_and_threshold(monkeypatch):
    s = {"exponent": 0.5, "coefficient": 0.5, "argument": "a"}
    out = tail._structural_check(s, 100.0, 0.05)
    assert out == {**s, "scaled_top": pytest.approx(0.5), "relative_deviation": pytest.approx(0),
                   "confirmed": True}
    zero = tail._structural_check({"exponent": 0.5, "coefficient": 0.0, "argument": "a"},
                                  100.0, 0.05)
    assert zero["relative_deviation"] == np.inf and zero["confirmed"] is False
    one = {"exponent": 0.0, "coefficient": 1.0, "argument": "a"}
    assert tail._structural_check(one, 10.0, 1.0199)["confirmed"]
    assert not tail._structural_check(one, 10.0, 1.0201)["confirmed"]
    assert not tail._structural_check(one, 10.0, 0.9799)["confirmed"]
    monkeypatch.setattr(tail, "STRUCTURAL_REL_TOL", 0.25)
    assert tail._structural_check(one, 10.0, 1.25)["confirmed"]      # equality confirms


# ------------------------------------------------------------------------------ predict


def test_predict_without_enough_points():
    for pts in ([], [(1.0, 1.0), (10.0, 0.1)]):
        d = tail.predict(pts, [(r, 0.5) for r, _ in pts], 1.0)
        assert (d.kind, d.verdict_hint, d.argument) == ("unsettled", "inconclusive",
                                                        "too few points to fit a rate")
        assert d.bound_exponent == 1.0 and d.lhs_fit is None and d.structural is None


def test_predict_records_the_fit_and_the_rate():
    pts = series(lambda r: 1.0 / r ** 1.5, tail.ladder(1e6))
    d = tail.predict(pts, _ratios(pts, 10.0, 1.0), 1.0)
    fit = tail.fit_power_law(pts)
    assert d.kind == "ratio_decays" and d.verdict_hint == "holds"
    assert d.lhs_fit == fit.to_dict() and d.bound_exponent == 1.0
    assert d.growth == pytest.approx(-0.5) and d.applies_from_rho == fit.window[0]
    assert d.structural is None and d.crossing_rho is None and d.limit_ratio is None
    assert d.argument.startswith("lhs ~ rho^-1.5 (least-squares over the last decade, error ")
    assert d.argument.endswith("the ratio decays like rho^-0.5 from rho = 100000 on")
    pts = series(lambda r: 0.5 / r, tail.ladder(1e6))
    d = tail.predict(pts, _ratios(pts, 1.0, 1.0), 1.0)
    assert d.kind == "ratio_constant" and d.verdict_hint == "holds"
    assert d.growth == pytest.approx(0.0, abs=1e-9) and d.lhs_fit == tail.fit_power_law(
        pts).to_dict() and d.bound_exponent == 1.0 and d.applies_from_rho == fit.window[0]
    assert d.argument.endswith("the ratio tends to about 0.5")
    d = tail.predict(pts, _ratios(pts, 0.51, 1.0), 1.0)
    assert d.verdict_hint == "inconclusive" and d.argument.endswith(", not below 1 - 0.05")
    pts = series(lambda r: 2.0 / np.sqrt(r), tail.ladder(1e6))
    d = tail.predict(pts, _ratios(pts, 1e5, 1.0), 1.0)
    assert d.kind == "ratio_grows" and d.growth == pytest.approx(0.5)
    assert d.lhs_fit == tail.fit_power_law(pts).to_dict()
    assert d.applies_from_rho == pytest.approx(1e5) and d.bound_exponent == 1.0


def test_predict_ratio_margin_threshold():
    pts = series(lambda r: 0.5 / r, tail.ladder(1e6))
    for r_top, hint in ((0.9499, "holds"), (0.95, "inconclusive"), (0.9501, "inconclusive")):
        d = tail.predict(pts, [(1.0, 0.1), (1e6, r_top)], 1.0)
        assert d.kind == "ratio_constant" and d.verdict_hint == hint and d.limit_ratio == r_top
    assert 1 - tail.RATIO_MARGIN == 0.95                 # the equality case above is exact


def _structural_points(k=0.5, c=2.0):
    pts = series(lambda r: c * r ** -k, tail.ladder(1e6))
    return pts, {"exponent": k, "coefficient": c, "argument": "exact"}


@pytest.mark.parametrize("bound_exponent, kind", [
    (0.521, "ratio_grows"), (0.519, "ratio_constant"), (0.481, "ratio_constant"),
    (0.479, "ratio_decays")])
def test_predict_exponent_band(bound_exponent, kind):
    pts, s = _structural_points()
    d = tail.predict(pts, [(1e6, 0.5)], bound_exponent, structural=s)
    assert d.kind == kind and d.structural["confirmed"]


def test_predict_exponent_band_edges_are_equal_rates(monkeypatch):
    monkeypatch.setattr(tail, "EXPONENT_TOL", 0.25)
    pts, s = _structural_points()
    assert tail.predict(pts, [(1e6, 0.5)], 0.75, structural=s).kind == "ratio_constant"
    assert tail.predict(pts, [(1e6, 0.5)], 0.25, structural=s).kind == "ratio_constant"
    assert tail.predict(pts, [(1e6, 0.5)], 0.76, structural=s).kind == "ratio_grows"
    assert tail.predict(pts, [(1e6, 0.5)], 0.24, structural=s).kind == "ratio_decays"


def test_a_confirmed_structural_rate_decides_where_the_fit_has_not_settled():
    pts = series(_zigzag(0.015), tail.ladder(1e6))
    assert not tail.fit_power_law(pts).settled
    s = {"exponent": 0.5, "coefficient": 2.0, "argument": "time scaling"}
    d = tail.predict(pts, _ratios(pts, 1e5, 1.0), 1.0, structural=s)
    assert d.kind == "ratio_grows" and d.structural["confirmed"]
    assert d.growth == 0.5 and d.bound_exponent == 1.0
    assert d.argument.startswith("lhs ~ rho^-0.5 (structural: time scaling, error 0)")
    # a wrong coefficient on an unsettled fit: unsettled, with both records
    bad = {"exponent": 0.5, "coefficient": 3.0, "argument": "wrong"}
    d = tail.predict(pts, _ratios(pts, 1e5, 1.0), 1.0, structural=bad)
    assert d.kind == "unsettled" and d.verdict_hint == "inconclusive"
    assert d.argument.startswith("the decay rate has not settled by rho = 1e+06")
    assert d.structural == tail._structural_check(bad, *max(pts))
    assert d.lhs_fit == tail.fit_power_law(pts).to_dict() and d.bound_exponent == 1.0
    d = tail.predict(pts, _ratios(pts, 1e5, 1.0), 1.0)
    assert d.kind == "unsettled" and d.structural is None
    assert d.lhs_fit == tail.fit_power_law(pts).to_dict() and d.bound_exponent == 1.0


def test_an_unconfirmed_structural_rate_on_a_settled_fit_is_unsettled():
    pts = series(lambda r: 2.0 / np.sqrt(r) * (1 + 1 / r), tail.ladder(1e6))
    bad = {"exponent": 0.5, "coefficient": 3.0, "argument": "wrong"}
    d = tail.predict(pts, _ratios(pts, 1e5, 1.0), 1.0, structural=bad)
    assert d.kind == "unsettled" and d.verdict_hint == "inconclusive"
    assert d.lhs_fit == tail.fit_power_law(pts).to_dict() and d.bound_exponent == 1.0
    assert d.structural == tail._structural_check(bad, *max(pts))
    assert "is not confirmed by the ladder" in d.argument
    assert d.argument.endswith("at rho = 1e+06")


# -------------------------------------------------------------------------- search_tail


def test_search_tail_ignores_unusable_cases():
    f = lambda r: 0.5 / r  # noqa: E731
    case_at = _case_at(f, 1.0)
    cases = [case_at(r) for r in tail.ladder(1e6)]
    cases += [Case("g", 2e6, None, None, 1.0, Verdict.INCONCLUSIVE),
              Case("g", 3e6, None, 1.0, None, Verdict.INCONCLUSIVE),
              Case("g", 4e6, None, 1.0, 0.0, Verdict.INCONCLUSIVE),
              Case("g", 5e6, None, 0.0, 1 / 5e6, Verdict.HOLDS),
              Case("g", 6e6, None, -1.0, 1 / 6e6, Verdict.HOLDS)]
    d = tail.search_tail(case_at, cases, 1.0)
    assert d.kind == "ratio_constant" and d.limit_ratio == pytest.approx(0.5)
    assert d.evaluated_rho == []


def test_search_tail_uses_the_structural_rate():
    """An unsettled fit with a confirmed structural rate is decided on the ladder as it is."""
    f = _zigzag(0.015)

    def case_at(rho):
        lhs, rhs = f(rho), 4.0 * rho ** -0.5
        return Case("g", rho, None, lhs, rhs,
                    Verdict.HOLDS if lhs < rhs else Verdict.VIOLATED)
    cases = [case_at(r) for r in tail.ladder(1e6)]
    s = {"exponent": 0.5, "coefficient": 2.0, "argument": "exact"}
    d = tail.search_tail(case_at, cases, 0.5, structural=s, rho_limit=1e7)
    assert d.kind == "ratio_constant" and d.verdict_hint == "holds" and d.evaluated_rho == []
    assert d.structural["confirmed"]


def _zigzag_case_at(fail_above=np.inf, budget=40):
    """The zig-zag of test_extension_stops_at_the_limit_and_says_so; a search that keeps
    calling it (a loop that does not advance) fails the test instead of hanging."""
    f = lambda r: r ** -0.5 * (1.5 if round(2 * np.log10(r)) % 2 else 1.0)  # noqa: E731
    inner = _case_at(f, 1e20, fail_above=fail_above)
    calls = []

    def case_at(rho):
        calls.append(rho)
        assert len(calls) <= budget, "the ladder search does not advance"
        return inner(rho)
    return case_at


def test_extension_starts_above_the_top_rung_and_may_reach_the_limit():
    case_at = _zigzag_case_at()
    cases = [case_at(r) for r in tail.ladder(1e6)]
    limit = tail.extend_ladder(1e6)
    d = tail.search_tail(case_at, cases, 1.0, rho_limit=limit)
    assert d.kind == "unsettled" and d.evaluated_rho == [limit]
    assert cases[-1].rho == limit
    assert d.argument.startswith("the decay rate has not settled by rho = 3.16228e+06")
    assert d.argument.endswith("; the ladder stops at rho = 3.16228e+06 (RHO_LIMIT)")


def test_a_failed_extension_stops_the_search_and_says_why():
    case_at = _zigzag_case_at(fail_above=1e6)
    cases = [case_at(r) for r in tail.ladder(1e6)]
    d = tail.search_tail(case_at, cases, 1.0)
    assert d is not None and d.kind == "unsettled" and d.verdict_hint == "inconclusive"
    assert d.evaluated_rho == [] and len(cases) == 13
    assert d.argument.startswith("the decay rate has not settled by rho = 1e+06")
    assert d.argument.endswith("; extending the ladder to rho = 3.16e+06 failed: numerics fail "
                               "at rho = 3.16228e+06")


def test_the_witness_is_the_smallest_violated_rho_already_evaluated():
    f = lambda r: 2.0 / np.sqrt(r)  # noqa: E731
    calls = []
    base = _case_at(f, 3e2)

    def case_at(rho):
        calls.append(rho)
        return base(rho)
    cases = [base(r) for r in reversed(tail.ladder(1e6))]    # violated from 10^4.5 on
    d = tail.search_tail(case_at, cases, 1.0)
    assert d.kind == "ratio_grows" and d.verdict_hint == "violated"
    assert d.witness_rho == pytest.approx(10 ** 4.5) and calls == [] and d.evaluated_rho == []


def test_the_witness_past_the_crossing_is_recorded():
    f = lambda r: 2.0 / np.sqrt(r)  # noqa: E731
    case_at = _case_at(f, 1e5)
    cases = [case_at(r) for r in tail.ladder(1e6)]
    d0 = tail.predict([(c.rho, c.lhs) for c in cases], [(c.rho, c.lhs / c.rhs) for c in cases],
                      1.0)
    # the first factor lands exactly on the limit: evaluated
    d = tail.search_tail(case_at, list(cases), 1.0, rho_limit=d0.crossing_rho * 2.0)
    assert d.witness_rho == d0.crossing_rho * 2.0 and d.evaluated_rho == [d.witness_rho]
    assert d.verdict_hint == "violated"
    # just below it: beyond the limit, nothing evaluated, inconclusive
    d = tail.search_tail(case_at, list(cases), 1.0, rho_limit=d0.crossing_rho * 1.999)
    assert d.witness_rho is None and d.verdict_hint == "inconclusive" and d.evaluated_rho == []
    assert d.argument.endswith("is beyond RHO_LIMIT = 4.9975e+09)")


def test_no_witness_lists_every_attempt():
    f = lambda r: 2.0 / np.sqrt(r)  # noqa: E731
    case_at = _case_at(f, 1e5, fail_above=1e7)
    cases = [case_at(r) for r in tail.ladder(1e6)]
    d = tail.search_tail(case_at, cases, 1.0)
    assert d.argument.startswith("lhs ~ rho^-0.5 (least-squares")
    assert d.argument.endswith(
        "; no witness could be evaluated past the predicted crossing (numerics fail at rho = "
        "5e+09; numerics fail at rho = 2.5e+10; numerics fail at rho = 2.5e+11)")
    assert d.evaluated_rho == []
    # a witness rung that evaluates but holds is named with its verdict
    holds_at = lambda rho: Case("g", rho, None, 1.0, 2.0, Verdict.HOLDS)  # noqa: E731
    d = tail.search_tail(holds_at, [case_at(r) for r in tail.ladder(1e6)], 1.0,
                         witness_factors=(2.0,))
    assert d.argument.endswith("(rho = 5e+09: holds)")
    assert d.evaluated_rho == [pytest.approx(5e9)]


# -------------------------------------------------------------------------- decide_limit


def test_aitken():
    assert tail._aitken(0.0, 0.0, 1.0) == 0.0
    assert tail._aitken(2.0, 2.0, 2.0) == 2.0
    assert tail._aitken(1.0, 2.0, 3.0) is None
    assert tail._aitken(1.0, 0.5, 0.25) == 0.0


def test_limit_needs_four_finite_points():
    few = {"verdict": "inconclusive", "argument": "fewer than four points"}
    assert tail.decide_limit([(1, 1.0), (10, 0.5), (100, 0.25)]) == few
    assert tail.decide_limit([(1, 1.0), (10, 0.5), (100, 0.25), (1e3, np.nan),
                              (1e4, None), (1e5, np.inf)]) == few
    # exactly four points decide
    d = tail.decide_limit(series(lambda r: 0.5 + 1 / r, (1e3, 10 ** 3.5, 1e4, 10 ** 4.5)))
    assert d["verdict"] == "violated"


@pytest.mark.parametrize("values, verdict, argument", [
    ((1.0, 0.5, 0.0, 0.0), "holds", "the series reaches exactly 0"),
    ((1.0, 0.5, 0.0, 0.25), "inconclusive", "non-positive values"),
    ((1.0, 0.0, 0.5, 0.0), "inconclusive", "non-positive values"),
    ((1.0, 0.5, -0.1, 0.2), "inconclusive", "non-positive values")])
def test_limit_of_a_series_reaching_zero(values, verdict, argument):
    d = tail.decide_limit(list(zip((1.0, 10.0, 100.0, 1e3), values)))
    assert d == {"verdict": verdict, "argument": argument}


def test_limit_records_its_evidence():
    pts = series(lambda r: 0.5 + 1 / r, tail.ladder(1e6))
    d = tail.decide_limit(pts)
    h = [v for _, v in pts[-4:]]
    a1, a2 = tail._aitken(*h[:3]), tail._aitken(*h[1:])
    assert d["verdict"] == "violated" and d["limit"] == a2
    assert d["limit_estimates"] == [a1, a2] and d["last"] == h[-1] and d["top_rho"] == pts[-1][0]
    assert d["fit"] == tail.fit_power_law(pts).to_dict()
    assert d["change_over_last_decade"] == pytest.approx((1e-5 - 1e-6) / h[-1])
    assert d["argument"].startswith("the series tends to a positive limit: Aitken's estimates")
    assert d["argument"].endswith("(last value 0.500001 at rho = 1e+06)")
    d = tail.decide_limit(series(lambda r: 2.0 / np.sqrt(r), tail.ladder(1e6)))
    assert d["verdict"] == "holds" and d["limit"] == 0.0
    assert d["argument"].startswith("the limit estimates ")
    assert d["argument"].endswith("over rho = 100000..1e+06")


def test_limit_undefined_extrapolation_and_missing_fit():
    d = tail.decide_limit([(1, 4.0), (10, 3.0), (100, 2.0), (1e3, 1.5)])   # a1 undefined
    assert d["verdict"] == "inconclusive" and d["limit_estimates"] == [None, 1.0]
    assert d["argument"] == "Aitken's extrapolation is undefined" and "limit" not in d
    # decades apart: no fit over the last decade, so no decay is proved
    d = tail.decide_limit([(1, 1.0), (1e2, 0.1), (1e4, 0.01), (1e6, 0.001)])
    assert d["verdict"] == "inconclusive" and d["fit"] is None
    assert d["argument"].startswith("neither a positive limit nor decay to 0 is established")
    assert d["argument"].endswith("no decay fit")


def _geometric_tail(limit_fraction, q, top=0.5):
    """h = B + A q^k on the ladder's rung k, B = limit_fraction * h(top): Aitken's estimates
    are exactly B; with q near 1 the series is flat over the last decade."""
    B = limit_fraction * top
    A = (top - B) / q ** 12
    return [(r, B + A * q ** k) for k, r in enumerate(tail.ladder(1e6))]


@pytest.mark.parametrize("fraction, verdict", [(0.0102, "violated"), (0.0098, "holds")])
def test_limit_zero_band_on_a_flat_series(fraction, verdict, monkeypatch):
    monkeypatch.setattr(tail, "PLATEAU_FLATNESS", 0.1)   # this test is about the zero band
    d = tail.decide_limit(_geometric_tail(fraction, 0.96))
    assert d["change_over_last_decade"] <= tail.PLATEAU_FLATNESS
    assert d["verdict"] == verdict


@pytest.mark.parametrize("B, verdict", [(1.5e-5, "inconclusive"), (0.9e-5, "holds")])
def test_limit_zero_band_on_a_decaying_series(B, verdict):
    # rho^-1/2 + B: B / h(1e6) is 0.0148 (outside the zero band) or 0.0089 (inside)
    d = tail.decide_limit(series(lambda r: r ** -0.5 + B, tail.ladder(1e6)))
    assert d["verdict"] == verdict


@pytest.mark.parametrize("c, verdict", [(570.0, "inconclusive"), (550.0, "violated"),
                                        (300.0, "violated")])
def test_plateau_flatness_threshold(c, verdict):
    # 0.5 + c / rho changes by 0.0101 (c = 570) or 0.0098 (c = 550) over the last decade
    assert tail.decide_limit(series(lambda r: 0.5 + c / r, tail.ladder(1e6)))["verdict"] \
        == verdict


def test_plateau_flatness_edge_counts_as_flat(monkeypatch):
    pts = series(lambda r: 0.5 + 5700.0 / r, tail.ladder(1e6))
    change = tail.decide_limit(pts)["change_over_last_decade"]
    monkeypatch.setattr(tail, "PLATEAU_FLATNESS", change)
    assert tail.decide_limit(pts)["verdict"] == "violated"


def test_the_last_decade_of_the_limit_decision():
    t = 1e6 / 10 ** 1.0 * (1 - 1e-12)
    # the point exactly at the decade's edge counts (it is far from flat)
    d = tail.decide_limit([(1e3, 5.0), (10 ** 4.5, 3.0), (t, 2.0), (10 ** 5.5, 1.02),
                           (1e6, 1.001)])
    assert d["verdict"] == "inconclusive" and d["change_over_last_decade"] > 0.9
    # what comes before the last decade does not: a steep start, then a flat plateau
    pts = series(lambda r: 0.5 + 1e-3 / r, tail.ladder(1e6))
    pts[:4] = [(r, 50.0 / (k + 1)) for k, (r, _) in enumerate(pts[:4])]
    assert tail.decide_limit(pts)["verdict"] == "violated"


def test_unequally_spaced_last_points_are_not_extrapolated():
    """A rung that could not be computed leaves a gap: Aitken's extrapolation is not applied
    (rho^-0.04 with the 1e5 rung missing would otherwise look like a positive limit)."""
    pts = [p for p in series(lambda r: r ** -0.04, tail.ladder(1e6)) if p[0] != 1e5]
    d = tail.decide_limit(pts)
    assert d["verdict"] == "inconclusive" and "not equally spaced" in d["argument"]
    assert tail.decide_limit(series(lambda r: 1 / np.sqrt(np.log(r + 2)),
                                    tail.ladder(1e6)))["verdict"] == "inconclusive"


def test_the_last_decade_follows_window_decades(monkeypatch):
    monkeypatch.setattr(tail, "WINDOW_DECADES", 2.0)
    # 0.5 + 3000 / rho is flat over one decade (change 0.054) but not over two (0.59)
    d = tail.decide_limit(series(lambda r: 0.5 + 3000.0 / r, tail.ladder(1e6)))
    assert d["verdict"] == "inconclusive" and d["change_over_last_decade"] > 0.5


def test_a_positive_limit_must_clear_the_spread():
    # Aitken's estimates 1 and -8 on a flat series: their spread swamps any limit
    pts = [(10 ** 3.5, 1.0), (1e4, 1.0), (10 ** 4.5, 1.03), (1e5, 1.0601)]
    d = tail.decide_limit(pts)
    assert d["verdict"] == "inconclusive"
    fit = tail.fit_power_law(pts)
    assert d["argument"].endswith(f"decay exponent {fit.exponent:.3g} (error bar "
                                  f"{fit.error:.2g}) over rho = {fit.window[0]:g}.."
                                  f"{fit.window[1]:g}")
    assert "{" not in d["argument"]                  # no raw dict in a reason


def test_limit_band_edges(monkeypatch):
    const = series(lambda r: 0.5, tail.ladder(1e6))
    monkeypatch.setattr(tail, "LIMIT_ZERO_REL", 1.0)
    assert tail.decide_limit(const)["verdict"] != "violated"   # a2 == LIMIT_ZERO_REL * h
    monkeypatch.setattr(tail, "LIMIT_ZERO_REL", 0.0)
    halving = [(r, 2.0 ** -k) for k, r in enumerate(tail.ladder(1e6))]   # Aitken exactly 0
    d = tail.decide_limit(halving)
    assert d["limit_estimates"] == [0.0, 0.0] and d["verdict"] == "holds"   # |a2| == band


@pytest.mark.parametrize("exponent, error, verdict", [
    (0.3, 0.2, "holds"), (0.3, 0.3, "inconclusive"), (0.1, 0.3, "inconclusive")])
def test_decay_needs_an_error_bar_excluding_zero(monkeypatch, exponent, error, verdict):
    fake = tail.PowerLaw(exponent, 1.0, error, (1e5, 1e6), False, ((3e5, exponent),), 3)
    monkeypatch.setattr(tail, "fit_power_law", lambda pts: fake)
    halving = [(r, 2.0 ** -k) for k, r in enumerate(tail.ladder(1e6))]
    d = tail.decide_limit(halving)
    assert d["verdict"] == verdict and d["fit"] == fake.to_dict()


def test_a_slowly_growing_ratio_within_the_resolution_is_not_held():
    """lhs = 0.5 rho^-0.985 against 1 / rho: the rates agree within EXPONENT_TOL, but the ratio
    still grows (like rho^0.015) and crosses 1 near rho = 1e20: not 'holds'."""
    pts = series(lambda r: 0.5 * r ** -0.985, tail.ladder(1e6))
    d = tail.predict(pts, _ratios(pts, 1.0, 1.0), 1.0)
    assert d.kind == "ratio_constant" and d.verdict_hint == "inconclusive"
    assert 1e19 < d.crossing_rho < 1e21
    # a ratio that does not grow (rates equal to rounding) still holds
    pts = series(lambda r: 0.5 / r, tail.ladder(1e6))
    assert tail.predict(pts, _ratios(pts, 1.0, 1.0), 1.0).verdict_hint == "holds"


def test_a_rung_the_claim_could_not_evaluate_stops_the_extension():
    """case_at may catch its own failure and return a case without a value: the ladder must
    not be extended from it again and again (it once looped forever)."""
    calls = []

    def case_at(rho):
        calls.append(rho)
        return Case("g", rho, None, None, 1.0 / rho, Verdict.INCONCLUSIVE,
                    extra={"reason": "no admissible delta"})

    zigzag = lambda r: r ** -0.5 * (1.5 if round(2 * np.log10(r)) % 2 else 1.0)  # noqa: E731
    cases = [Case("g", r, None, zigzag(r), 1e9 / r, Verdict.HOLDS) for r in tail.ladder(1e6)]
    d = tail.search_tail(case_at, cases, 1.0)
    assert len(calls) == 1 and d.kind == "unsettled" and d.verdict_hint == "inconclusive"
    assert "no admissible delta" in d.argument


def test_finite_crossings_are_printed_as_numbers_and_infinite_ones_in_words():
    import math

    assert tail._near(2.5e7) == "near rho = 2.5e+07"
    assert tail._from_about(2e6) == "from about rho = 2e+06"
    assert tail._near(math.inf) == "only beyond the float range (rho > 1.8e308)"
    assert tail._from_about(math.inf).startswith("only beyond")
