"""proofs.stochastic (stoch.rms_equals_h2, example.h2_decreases_in_rho) and the paper's
Figures 2 and 3 (verify.report.figures_paper)."""

import warnings

import numpy as np
import pytest
import scipy.linalg as sla

from proofs import stochastic as st
from verify import claims
from verify.numerics import simulate
from verify.claims import Rigor, Verdict
from verify.core.errors import UntrustworthyError
from verify.systems.graph_families import builtin_graph
from verify.systems.model import builtin_model
from verify.claims.workspace import CaseSpec, Selection, Workspace, default_cases


def _ws(model="paper", graphs=("paper-N3",), cases=None, seed=0):
    cases = default_cases() if cases is None else cases
    return Workspace(Selection(builtin_model(model), [builtin_graph(g) for g in graphs],
                               cases, seed=seed))


def _paper_only(rhos=(4.0, 6.0, 10.0)):
    return [CaseSpec(r, 0.0004, "paper") for r in rhos]


@pytest.fixture(scope="module")
def ws3():
    return _ws(cases=_paper_only())


@pytest.fixture(scope="module")
def rms3(ws3):
    claims.load_all()
    return claims.REGISTRY["stoch.rms_equals_h2"].check(ws3)


# ---------------------------------------------------------------------------------------------
# stoch.rms_equals_h2


def test_rms_equals_h2_holds_on_the_paper_cases(rms3):
    assert rms3.verdict is Verdict.HOLDS, rms3.reason
    assert len(rms3.cases) == 3 * 2 * 2  # rho x protocols x outputs
    assert rms3.margin > 0 and rms3.margin_kind == "absolute"
    for c in rms3.cases:
        e = c.extra
        assert {"se", "z", "replicas", "steps", "h", "seed", "output", "protocol"} <= set(e)
        assert e["replicas"] == st.REPLICAS and e["steps"] == st.HORIZON_STEPS
        assert abs(c.lhs - c.rhs) <= st.HOLD_SE * e["se"]
        assert e["stationarity"]["holds"]
        # the H2 error bound is negligible beside the Monte Carlo error
        assert e["h2_error_over_se"] < 1e-3
    outputs = {c.extra["output"] for c in rms3.cases}
    assert "x-bar (stacked)" in outputs and any(o.startswith("pair (") for o in outputs)
    assert {c.extra["protocol"] for c in rms3.cases} == {"full", "partial"}


def test_rms_case_records_are_json_ready(rms3):
    d = rms3.to_dict()
    assert d["id"] == "stoch.rms_equals_h2" and d["uses"] == ["cond.stabilizable"]
    assert all(isinstance(c["seed"], int) for c in d["cases"])
    assert "replicas" in d["coverage"]


def test_negative_control_wrong_intensity_is_violated(ws3):
    cases = st.rms_cases(ws3, intensity=2.0)
    assert cases and all(c.verdict is Verdict.VIOLATED for c in cases)
    # the estimate tracks 2 H2^2, not H2^2
    for c in cases:
        assert c.lhs == pytest.approx(2 * c.rhs, rel=0.15)


def test_negative_control_on_the_result(ws3):
    cases = st.rms_cases(ws3, intensity=0.5)
    res = claims.summarize_cases(claims.REGISTRY["stoch.rms_equals_h2"], cases,
                                 claims.Rigor.NUMERICAL, "m", "c", ws3.tol, "h")
    assert res.verdict is Verdict.VIOLATED and res.witness is not None


@pytest.mark.parametrize("dev, se, err, stationary, expected", [
    (0.0, 1.0, 0.0, True, Verdict.HOLDS),
    (2.9, 1.0, 0.0, True, Verdict.HOLDS),
    (2.9, 1.0, 0.2, True, Verdict.INCONCLUSIVE),   # the H2 error counts against holding
    (4.0, 1.0, 0.0, True, Verdict.INCONCLUSIVE),
    (5.1, 1.0, 0.0, True, Verdict.VIOLATED),
    (5.1, 1.0, 0.2, True, Verdict.INCONCLUSIVE),   # ... and against violating
    (-6.0, 1.0, 0.0, True, Verdict.VIOLATED),
    (0.0, 1.0, 0.0, False, Verdict.INCONCLUSIVE),  # a failing stationarity never holds
    (0.0, 0.0, 0.0, True, Verdict.INCONCLUSIVE),
])
def test_decide(dev, se, err, stationary, expected):
    exact = 10.0
    assert st.decide(exact + dev, se, exact, err, stationary)[0] is expected


def test_seed_comes_from_the_selection():
    c0 = st.rms_cases(_ws(cases=_paper_only((4.0,)), seed=0))
    c0b = st.rms_cases(_ws(cases=_paper_only((4.0,)), seed=0))
    c1 = st.rms_cases(_ws(cases=_paper_only((4.0,)), seed=1))
    assert [c.lhs for c in c0] == [c.lhs for c in c0b]
    assert [c.lhs for c in c0] != [c.lhs for c in c1]
    assert len({c.extra["seed"] for c in c0}) == 2  # one stream per protocol


def test_specs_prefer_paper_cases_and_cap_user_selections():
    assert [s[0] for s in st.rms_specs(_ws())] == [4.0, 6.0, 10.0]
    user = _ws(cases=default_cases([1.0, 2.0, 5.0, 7.0, 9.0]))
    assert [s[0] for s in st.rms_specs(user)] == [1.0, 2.0, 5.0]


@pytest.mark.parametrize("model, graph", [("double-integrator", "ring:5"),
                                          ("mimo4", "path:3"), ("paper", "star:4")])
def test_user_models_and_graphs_do_not_crash(model, graph):
    ws = _ws(model, (graph,), default_cases([2.0, 5.0]))
    res = claims.run_claims(claims.select(["stoch.rms_equals_h2",
                                           "example.h2_decreases_in_rho"]), ws)
    for r in res:
        assert not claims.is_internal_error(r), r.reason
        assert r.verdict is not Verdict.VIOLATED, r.reason


def test_graph_without_spanning_tree_is_not_applicable():
    ws = _ws("paper", ("nospan:4:1",), default_cases([2.0]))
    res = claims.REGISTRY["stoch.rms_equals_h2"].check(ws)
    assert res.verdict is Verdict.NOT_APPLICABLE
    assert "spanning tree" in res.reason


def test_failed_loop_gives_an_inconclusive_case(monkeypatch):
    ws = _ws(cases=_paper_only((4.0,)))

    def fail(*args, **kwargs):
        raise UntrustworthyError("injected: Gramian error bound too wide")

    monkeypatch.setattr(ws, "h2", fail)
    cases = st.rms_cases(ws)
    assert cases and all(c.verdict is Verdict.INCONCLUSIVE for c in cases)
    assert all("injected" in c.extra["reason"] for c in cases)


def test_unadmissible_delta_is_not_applicable():
    # delta far above delta_max(10) ~ 4.1e-4: no Q_rho > 0
    ws = _ws(cases=[CaseSpec(10.0, 0.01, "user")])
    cases = [c for c in st.rms_cases(ws) if c.extra["protocol"] == "partial"]
    assert cases and all(c.verdict is Verdict.NOT_APPLICABLE for c in cases)


def test_certified_unstable_loop_is_not_applicable():
    # Protocol 1 is unstable below rho* = 3 - 2 sqrt 2 (thm1.rho_range)
    ws = _ws(cases=[CaseSpec(0.1, "auto", "user")])
    cases = [c for c in st.rms_cases(ws) if c.extra["protocol"] == "full"]
    assert cases and all(c.verdict is Verdict.NOT_APPLICABLE for c in cases)
    assert "unstable" in cases[0].extra["reason"]


# ---------------------------------------------------------------------------------------------
# the headline numbers, two ways


@pytest.mark.parametrize("protocol, rho", [("partial", 4.0), ("partial", 10.0), ("full", 6.0)])
def test_h2_squared_gramian_vs_python_control_and_discrete_lyapunov(ws3, protocol, rho):
    control = pytest.importorskip("control")
    g = ws3.graphs[0]
    delta = 0.0004 if protocol == "partial" else None
    h2 = ws3.h2(protocol, g, rho, delta)
    red = ws3.loop(protocol, g, rho, delta).proof
    # (1) python-control (slycot's Lyapunov solver)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        other = control.norm(control.ss(red.A, red.B, red.C, 0), p=2)
    assert other == pytest.approx(h2.value, rel=1e-6)
    # (2) the stationary covariance of the exact discretization, from the discrete equation
    a = simulate.slowest_decay_rate(red.A)
    d = simulate.discretize(red.A, red.B, 1 / a)
    Xd = sla.solve_discrete_lyapunov(d.Phi, d.Q)
    assert np.trace(red.C @ Xd @ red.C.T) == pytest.approx(h2.value**2, rel=1e-6)


def test_monte_carlo_matches_the_exact_value(rms3):
    # the relative Monte Carlo error is a few per cent on every case
    for c in rms3.cases:
        assert abs(c.lhs - c.rhs) / c.rhs < 0.1
        assert c.extra["se"] / c.rhs < 0.05


# ---------------------------------------------------------------------------------------------
# example.h2_decreases_in_rho


def test_h2_decreases_in_rho_holds_on_paper_cases(ws3):
    res = claims.REGISTRY["example.h2_decreases_in_rho"].check(ws3)
    assert res.verdict is Verdict.HOLDS, res.reason
    assert len(res.cases) == 2 * 2  # (4, 6), (6, 10) x 2 outputs
    for c in res.cases:
        assert c.lhs_enclosure[1] < c.rhs_enclosure[0]
        assert c.extra["rho_smaller"] < c.extra["rho_larger"]
    assert res.margin > 0


def test_h2_decreases_negative_control(ws3):
    # doubling the norm at the larger rho must come out violated (ratio H2(6)/H2(4) ~ 0.74),
    # and the violation is proved on the enclosures of the doubled norm
    cases = st.decrease_cases(ws3, scale=2.0)
    assert all(c.verdict is Verdict.VIOLATED for c in cases)
    assert all(c.extra["proof"]["proved"] for c in cases)


def test_h2_decreases_is_proved_for_the_statement(ws3):
    res = claims.REGISTRY["example.h2_decreases_in_rho"].check(ws3)
    assert res.rigor is Rigor.CERTIFIED and res.proof_scope == claims.STATEMENT
    for c in res.cases:
        assert c.extra["proof"]["proved"], c.extra["proof"]
        # the float value (Gramian with its a-priori error bound) inside the ball enclosure,
        # up to that bound: two ways to the same norm
        assert c.lhs_enclosure[0] <= c.lhs * (1 + 1e-6)
        assert c.lhs <= c.lhs_enclosure[1] * (1 + 1e-6)


def test_h2_decreases_on_other_cases_is_proved_for_those_cases_only():
    ws = _ws(cases=[CaseSpec(r, 0.001, "paper") for r in (4.0, 6.0, 10.0)])
    res = claims.REGISTRY["example.h2_decreases_in_rho"].check(ws)
    assert res.verdict is Verdict.HOLDS and res.rigor is Rigor.CERTIFIED
    assert res.proof_scope == claims.CASES  # delta = 0.001 is not the example's


def test_h2_decreases_on_another_model_is_proved_for_those_cases_only():
    # the example's rho and delta, but not the example's model: the statement (about the
    # paper's example) is not evaluated, whatever the model is called
    ws = _ws("double-integrator", cases=_paper_only())
    res = claims.REGISTRY["example.h2_decreases_in_rho"].check(ws)
    assert res.verdict is Verdict.HOLDS and res.rigor is Rigor.CERTIFIED
    assert res.proof_scope == claims.CASES
    assert "not the example's model" in res.coverage
    from dataclasses import replace

    model = replace(builtin_model("paper"), name="my triple integrator")
    renamed = Workspace(Selection(model, [builtin_graph("paper-N3")], _paper_only()))
    res = claims.REGISTRY["example.h2_decreases_in_rho"].check(renamed)
    assert res.proof_scope == claims.STATEMENT  # the paper's matrices, by content


def test_h2_decreases_without_a_proof_stays_numerical(monkeypatch):
    # negative control of the proof step alone: the float verdicts hold, but enclosures that
    # overlap prove nothing, so the claim is not certified
    from proofs import bound_proofs

    real = bound_proofs.loop_h2_enclosures

    def widened(*args, **kwargs):
        gram, xbar, pair = real(*args, **kwargs)
        return gram, xbar, [pair[0] * 0.5, pair[1] * 2.0]

    monkeypatch.setattr(bound_proofs, "loop_h2_enclosures", widened)
    res = claims.REGISTRY["example.h2_decreases_in_rho"].check(_ws(cases=_paper_only()))
    assert res.verdict is Verdict.HOLDS and res.rigor is Rigor.NUMERICAL
    pairs = [c for c in res.cases if c.extra["output"] == "largest pair"]
    assert pairs and not any(c.extra["proof"]["proved"] for c in pairs)
    assert "overlap" in pairs[0].extra["proof"]["reason"]


def test_h2_decreases_independently_of_the_case_order():
    ws = _ws(cases=_paper_only((10.0, 4.0, 6.0)))
    rhos = [c.rho for c in st.decrease_cases(ws) if c.extra["output"].startswith("x-bar")]
    assert rhos == [6.0, 10.0]


def test_h2_decreases_needs_two_rho():
    res = claims.REGISTRY["example.h2_decreases_in_rho"].check(_ws(cases=_paper_only((4.0,))))
    assert res.verdict is Verdict.NOT_APPLICABLE


def test_h2_decreases_uses_consecutive_user_rho():
    ws = _ws("double-integrator", ("ring:4",), default_cases([1.0, 3.0, 9.0]))
    res = claims.REGISTRY["example.h2_decreases_in_rho"].check(ws)
    assert res.verdict is not Verdict.VIOLATED and len(res.cases) == 4


# ---------------------------------------------------------------------------------------------
# Figures 2 and 3


def test_paper_figure_case_I(tmp_path, ws3):
    from verify.report.figures_paper import paper_figures

    recs = paper_figures(ws3, tmp_path)
    assert len(recs) == 1
    r = recs[0]
    assert r.section == "example" and r.title.startswith("Figure 2 (Case I, N = 3)")
    assert r.files["png"].stat().st_size > 10_000 and r.files["svg"].exists()
    noise = r.data["noise"]
    assert [n["rho"] for n in noise] == [4.0, 6.0, 10.0]
    h2 = [n["h2_xbar"] for n in noise]
    assert h2 == sorted(h2, reverse=True)
    assert h2[0] == pytest.approx(ws3.h2("partial", ws3.graphs[0], 4.0, 0.0004).value)
    # without disturbance the sync error has decayed by orders of magnitude
    assert r.data["sync"]["final_xbar_norm"] < 1e-3 * r.data["sync"]["initial_xbar_norm"]
    assert r.data["seed"] == 0 and r.data["sync"]["horizon"] > 0


def test_figures_of_a_user_model_at_the_selections_rho(tmp_path):
    # issue 21: the Figures 2-3 panels for any model, at the selection's rho, delta = auto
    from verify.report.figures_paper import example_cases, paper_figures

    ws = _ws("double-integrator", ("ring:4",), default_cases([2.0, 5.0]))
    cases = example_cases(ws)
    assert [r for r, _ in cases] == [2.0, 5.0]
    for rho, delta in cases:
        assert delta == pytest.approx(ws.delta_max(rho)[0] / 2)
    (rec,) = paper_figures(ws, tmp_path)
    assert rec.title.startswith("Example on graph ring:4") and "0.0004" not in rec.caption
    noise = rec.data["noise"]
    assert [n["rho"] for n in noise] == [2.0, 5.0]
    # the H2 norm drawn is the toolkit's, at the resolved delta
    assert noise[1]["h2_xbar"] == pytest.approx(
        ws.h2("partial", ws.graphs[0], 5.0, cases[1][1]).value)


def test_user_model_cases_three_at_most_and_inadmissible_delta_left_out():
    from verify.report.figures_paper import example_cases

    ws = _ws("double-integrator", ("ring:4",), default_cases([1.0, 2.0, 4.0, 8.0, 16.0]))
    assert [r for r, _ in example_cases(ws)] == [1.0, 4.0, 16.0]
    # negative control: an explicit delta far above delta_max(4) admits no Q_rho; the case
    # falls back to delta = auto rather than drawing a loop that does not exist
    ws = _ws("double-integrator", ("ring:4",), default_cases([4.0], delta=1e3))
    ((rho, delta),) = example_cases(ws)
    assert rho == 4.0 and delta == pytest.approx(ws.delta_max(4.0)[0] / 2)


def test_figures_skip_a_graph_that_cannot_synchronize(tmp_path):
    from verify.report.figures_paper import paper_figures

    ws = _ws("double-integrator", ("nospan:5:1",), default_cases([2.0]))
    assert paper_figures(ws, tmp_path) == []
    assert not any(tmp_path.iterdir())


def test_figures_skip_large_graphs(tmp_path):
    from verify.report.figures_paper import paper_figures

    ws = _ws("paper", ("path:31",), _paper_only())
    assert paper_figures(ws, tmp_path) == []


@pytest.mark.slow
def test_rms_equals_h2_default_selection():
    ws = _ws(graphs=("paper-N3", "paper-N20"))
    res = claims.REGISTRY["stoch.rms_equals_h2"].check(ws)
    assert res.verdict is Verdict.HOLDS, res.reason
    assert len(res.cases) == 2 * 3 * 2 * 2


def test_an_undecided_estimate_says_both_distances():
    # 3.00 standard errors off, pushed over the hold threshold by the H2 error bound: the
    # reason shows both numbers, not "3.00 standard errors: between 3 and 5"
    verdict, reason = st.decide(estimate=1.0 + 3.0, exact=1.0, se=1.0, exact_error=0.01,
                                 stationary=True)
    assert verdict is Verdict.INCONCLUSIVE
    assert "off by 3.000 standard errors, 3.010 with the H2 norm's error bound" in reason
