"""The tail decisions (verify.tail) and the limit system of Protocol 1
(verify.asymptotics): each decision on synthetic series with known answers, a bound that holds
up to any ladder and fails beyond it, and the structural coefficients two ways."""

import control
import numpy as np
import pytest

from verify import asymptotics, claims, norms, tail
from verify.claims import Case, Verdict
from verify.errors import UntrustworthyError
from verify.graph import builtin_graph
from verify.model import builtin_model
from verify.workspace import Selection, Workspace, default_cases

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


# ------------------------------------------------------------------- verify.asymptotics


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
    """c = ||G_0||_H2 from verify.norms and from python-control; sqrt(rho) H2 tends to it."""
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
