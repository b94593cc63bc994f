"""verify.design: the smallest rho meeting a target H2 norm, beside the paper's prescription.

Every rho the search returns is re-checked by an independent computation of the H2 norm
(python-control's norm on the sync-error realization in the original coordinates, with P
from scipy's CARE solver), against the module's Gramian in the proof's coordinates.
"""

import json

import control
import numpy as np
import pytest
import scipy.linalg as sla

from verify import design, design_search
from verify.systems import protocols
from verify.numerics import riccati
from verify.core.errors import InputError, SolverError
from verify.systems.graph_families import builtin_graph
from verify.systems.model import builtin_model
from verify.claims.workspace import Selection, Workspace

# The independent H2 (python-control, original coordinates) must agree with the module's to
# this relative accuracy: both are accurate to ~1e-10 here, far inside every margin tested.
AGREE = 1e-7


@pytest.fixture(scope="module")
def ws():
    """The paper's model on paper-N3 (paper-N20's W2 alone costs ~20 s)."""
    return Workspace(Selection(builtin_model("paper"), [builtin_graph("paper-N3")], []))


@pytest.fixture(scope="module")
def n3(ws):
    return ws.graphs[0]


def independent_h2(protocol, graph, rho, delta=None, Q=None):
    """(||T_{w x-bar}||_H2, max over pairs of ||T_{w (x_i - x_j)}||_H2) by python-control on
    the sync-error realization (x-bar, chi-bar[, x-tilde]), P from scipy's CARE, Q_rho from
    the CARE route of verify.numerics.riccati (or the given Q where float64's CARE is refused): no
    Gramian, coordinates or cache of verify.design."""
    model = builtin_model("paper")
    A, B = model.A, model.B
    P = sla.solve_continuous_are(A, B, np.eye(model.n), np.eye(B.shape[1]))
    if protocol == "full":
        loop = protocols.protocol1(model.with_full_state(), graph, rho, P)
    else:
        Q = riccati.solve_Q(model, rho, delta, method="care").X if Q is None else Q
        loop = protocols.protocol2(model, graph, rho, delta, P, Q)
    red = loop.sync_error

    def h2(C):
        return control.norm(control.ss(red.A, red.B, C, 0), p=2)

    pair = max(h2(protocols.pairwise_selector(i, j, graph.N, model.n) @ red.C)
               for i, j in protocols.pairs(graph.N))
    return h2(red.C), pair


def _value(out, output):
    return out[0] if output == "x-bar" else out[1]


def grid_point_below(protocol, rho):
    grid = design_search.rho_grid(design_search.GRID_PER_DECADE[protocol],
                                  design_search.SCAN_CAP[protocol])
    return max(g for g in grid if g < rho)


# ---------------------------------------------------------------------------------------------
# input


@pytest.mark.parametrize("bad", [0, -1, -0.1, float("nan"), float("inf"), "abc", "", None,
                                 True, "-inf", [0.1]])
def test_bad_gamma_is_an_input_error(ws, bad):
    with pytest.raises(InputError) as exc:
        design.design(ws, bad)
    assert exc.value.field == "--gamma"
    assert "\n" not in str(exc.value)


def test_gamma_as_text_is_accepted():
    assert design_search.parse_gamma(" 0.1 ") == 0.1
    assert design_search.parse_gamma(2) == 2.0


def test_bad_protocol_and_output_are_input_errors(ws):
    with pytest.raises(InputError):
        design.design(ws, 0.1, protocols=("fullstate",))
    with pytest.raises(InputError):
        design.design(ws, 0.1, outputs=("x",))


# ---------------------------------------------------------------------------------------------
# the search


@pytest.mark.parametrize("output", design_search.OUTPUTS)
def test_rho_true_meets_and_the_grid_point_below_does_not(ws, n3, output):
    gamma = 0.1
    res = design.design_one(ws, n3, "full", output, gamma)
    assert res.status == "ok", res.reason
    # independently: H2 < G at rho_true, H2 >= G at the bracket's lower end and at the grid
    # point just below the one that closed the bracket
    assert _value(independent_h2("full", n3, res.rho_true), output) < gamma
    assert res.h2_at_rho_true == pytest.approx(
        _value(independent_h2("full", n3, res.rho_true), output), rel=AGREE)
    lo = res.bracket["lo"]
    assert _value(independent_h2("full", n3, lo), output) >= gamma
    assert res.rho_true / lo - 1 <= design_search.RHO_REL_TOL["full"]
    below = grid_point_below("full", res.rho_true)
    assert below <= lo
    grid = design_search.rho_grid(design_search.GRID_PER_DECADE["full"], below)
    assert all(_value(independent_h2("full", n3, r), output) >= gamma for r in grid)
    assert "not proved monotone" in " ".join(res.notes)


def test_pairwise_needs_less_rho_than_x_bar(ws, n3):
    """The largest pairwise norm is below the stacked x-bar's on paper-N3 at every rho
    computed (x-bar stacks two differences), so its design rho is smaller."""
    xbar, pair = (design.design_one(ws, n3, "full", o, 0.1) for o in design_search.OUTPUTS)
    assert pair.rho_true < xbar.rho_true


def test_rho_is_one_when_gamma_is_huge(ws, n3):
    res = design.design_one(ws, n3, "full", "x-bar", 100.0)
    assert res.status == "ok" and res.rho_true == 1.0 and res.bracket is None
    assert independent_h2("full", n3, 1.0)[0] < 100.0


def test_not_met_below_a_small_cap(ws, n3):
    res = design.design_one(ws, n3, "full", "x-bar", 1e-3, cap=100.0)
    assert res.status == "not_met" and res.rho_true is None
    assert res.rho_reached == 100.0 and res.h2_reached >= 1e-3
    assert independent_h2("full", n3, 100.0)[0] >= 1e-3
    # the paper's prescription is still evaluated (it is not limited by the scan's cap)
    assert res.rho_paper == pytest.approx(ws.constants(n3)["M"] / 1e-3)


def _synthetic_point(rho, value):
    return design_search.H2Point(rho, None, None, value, (value, value), value, (value, value),
                          (1, 2), "synthetic")


@pytest.mark.parametrize("wiggle", [0.0, 0.3])
def test_refine_closes_the_bracket_on_synthetic_curves(wiggle):
    """c rho^-1/2 (straight in log-log: two steps) and a wiggly curve (the safeguard)."""
    calls = []

    def at(rho):
        calls.append(rho)
        return _synthetic_point(rho, 2.0 / np.sqrt(rho) * (1 + wiggle * np.sin(3 * np.log(rho))))

    gamma = 0.1
    grid = design_search.rho_grid(8, 1e8)
    k = next(k for k, r in enumerate(grid) if 2.0 / np.sqrt(r) * (
        1 + wiggle * np.sin(3 * np.log(r))) < gamma)
    lo, hi = at(grid[k - 1]), at(grid[k])
    assert design_search.meets(lo, "x-bar", gamma) is False
    assert design_search.meets(hi, "x-bar", gamma)
    lo, hi, steps = design_search.refine(at, lo, hi, "x-bar", gamma, rel_tol=1e-6)
    assert hi.value("x-bar") < gamma <= lo.value("x-bar")
    assert hi.rho / lo.rho - 1 <= 1e-6
    # straight: two steps (one each side of the crossing); wiggly: no worse than bisection
    bisection = int(np.ceil(np.log2(np.log(grid[k] / grid[k - 1]) / np.log1p(1e-6))))
    assert steps <= (2 if wiggle == 0 else bisection)


def test_refine_refuses_when_it_cannot_converge():
    def at(rho):
        return _synthetic_point(rho, 1 / rho)

    with pytest.raises(SolverError):
        design_search.refine(at, at(5.0), at(20.0), "x-bar", 0.1, rel_tol=1e-3, max_steps=1)


def test_a_bad_bracket_is_refused():
    """Negative control of the post-condition: a bracket whose upper end does not meet G."""
    res = design.DesignResult("g", "full", "x-bar", 0.1)
    with pytest.raises(SolverError):
        design._set_true(res, _synthetic_point(10, 0.2), _synthetic_point(20, 0.15), "x-bar",
                         0.1)


def test_in_band_gamma_is_not_counted_as_met():
    p = design_search.H2Point(1.0, None, None, 0.1, (0.099, 0.101), 0.1, (0.099, 0.101),
                              (1, 2), "")
    assert design_search.meets(p, "x-bar", 0.1) is None
    assert design_search.meets(p, "pairwise", 0.2) is True
    assert design_search.meets(p, "pairwise", 0.05) is False


# ---------------------------------------------------------------------------------------------
# the paper's prescription and the corrected one


def test_paper_rho_misses_where_its_bound_fails(ws, n3):
    """Theorem 1's M / rho fails on paper-N3 from rho ~ 2.1e3 (thm1.bound_M): at
    G = M / 5000 the paper prescribes rho = 5000, where the true H2 exceeds G."""
    M = ws.constants(n3)["M"]
    gamma = M / 5000
    res = design.design_one(ws, n3, "full", "x-bar", gamma)
    assert res.rho_paper == pytest.approx(5000)
    assert res.paper_meets_target is False
    truth = independent_h2("full", n3, res.rho_paper)[0]
    assert truth >= gamma and res.h2_at_rho_paper == pytest.approx(truth, rel=AGREE)
    assert res.rho_true > res.rho_paper            # the paper's rho is too small
    assert any("misleads" in n for n in res.notes)


def test_paper_rho_meets_where_its_bound_holds(ws, n3):
    M = ws.constants(n3)["M"]
    gamma = M / 500                                 # rho = 500 < 2.1e3: the bound holds
    res = design.design_one(ws, n3, "full", "x-bar", gamma)
    assert res.paper_meets_target is True
    assert independent_h2("full", n3, res.rho_paper)[0] < gamma
    assert res.rho_true < res.rho_paper


@pytest.mark.parametrize("gamma", [1.0, 0.1])
def test_corrected_rho_meets_the_target(ws, n3, gamma):
    res = design.design_one(ws, n3, "full", "x-bar", gamma)
    Mc = ws.constants(n3)["M_corrected"]
    assert res.rho_corrected == pytest.approx((Mc / gamma) ** 2)
    assert res.corrected_meets_target is True
    assert independent_h2("full", n3, res.rho_corrected)[0] < gamma


def test_protocol2_design_and_delta(ws, n3):
    """Protocol 2 at G = 1: rho_true, the corrected prescription and the best delta, each
    re-checked with python-control at the delta the design recorded."""
    gamma = 1.0
    res = design.design_one(ws, n3, "partial", "x-bar", gamma)
    assert res.status == "ok", res.reason
    dmax, _ = ws.delta_max(res.rho_true)
    assert res.delta == pytest.approx(dmax / 2) and res.delta_how.startswith("auto")
    truth = independent_h2("partial", n3, res.rho_true, res.delta)[0]
    assert truth < gamma and res.h2_at_rho_true == pytest.approx(truth, rel=AGREE)
    lo = res.bracket["lo"]
    assert independent_h2("partial", n3, lo, ws.delta_max(lo)[0] / 2)[0] >= gamma
    assert res.rho_paper == pytest.approx(ws.constants(n3)["W"] / gamma)
    assert res.corrected_meets_target is True
    # the best delta of the grid is no worse than auto, and is what the grid says
    assert res.h2_at_delta_best <= res.h2_at_rho_true
    # on the paper's model H2 falls with delta: the best is the grid's edge, and it says so
    assert res.delta_best_fraction == min(design_search.DESIGN_DELTA_FRACTIONS)
    assert any("smaller delta may be better" in n for n in res.notes)
    # (at delta / delta_max = 1e-3 float64's CARE is refused: Q_rho from the workspace,
    # checked at two precisions there; the norm is still python-control's)
    Q = ws.Q(res.rho_true, res.delta_best).X
    assert res.h2_at_delta_best == pytest.approx(
        independent_h2("partial", n3, res.rho_true, res.delta_best, Q)[0], rel=AGREE)
    assert json.dumps(res.to_dict(), allow_nan=False)


def test_a_fixed_delta_is_never_replaced(ws, n3):
    """delta = 0.0004 (the paper's) for every rho: admissible up to rho ~ 10 only."""
    ok = design.design_one(ws, n3, "partial", "x-bar", 2.0, delta=0.0004, delta_fractions=())
    assert ok.status == "ok" and ok.delta == 0.0004 and ok.delta_how == "explicit"
    assert independent_h2("partial", n3, ok.rho_true, 0.0004)[0] < 2.0
    assert independent_h2("partial", n3, ok.bracket["lo"], 0.0004)[0] >= 2.0
    assert ok.paper_meets_target is None          # rho_paper = W / 2 admits no Q_rho > 0
    missed = design.design_one(ws, n3, "partial", "x-bar", 1.0, delta=0.0004,
                               delta_fractions=())
    assert missed.status == "not_met" and "admits no Q_rho > 0" in missed.reason
    assert missed.rho_reached == 10.0 and missed.h2_reached >= 1.0
    with pytest.raises(InputError):
        design.design(ws, 1.0, delta=-1)


# ---------------------------------------------------------------------------------------------
# failures and hypotheses


def test_nospan_graph_is_not_applicable():
    g = builtin_graph("nospan:4:1")
    ws = Workspace(Selection(builtin_model("paper"), [g], []))
    out = design.design(ws, 0.1)
    assert [r.status for r in out] == ["not_applicable"] * 4
    assert all("spanning tree" in r.reason for r in out)
    recs = design_search.h2_against_delta(ws, g, 4.0)
    assert len(recs) == len(design_search.DELTA_FRACTIONS)
    assert {r["status"] for r in recs} == {"not_applicable"}
    assert all(r["h2_xbar"] is None and "spanning tree" in r["reason"] for r in recs)


def test_a_numerical_failure_is_a_status_not_a_crash(monkeypatch, n3):
    ws = Workspace(Selection(builtin_model("paper"), [n3], []))
    real = ws.h2

    def failing(protocol, graph, rho, delta=None):
        if rho > 10:
            raise SolverError("injected failure")
        return real(protocol, graph, rho, delta)

    monkeypatch.setattr(ws, "h2", failing)
    res = design.design_one(ws, n3, "full", "x-bar", 0.01)
    assert res.status == "failed"
    assert "injected failure" in res.reason and "H2 >= G at every grid point below" in res.reason
    assert res.rho_reached == 10.0


# ---------------------------------------------------------------------------------------------
# H2 against delta


def test_h2_against_delta_at_rho_4(ws, n3):
    rho = 4.0
    recs = design_search.h2_against_delta(ws, n3, rho)
    dmax, _ = ws.delta_max(rho)
    assert [r["delta_over_delta_max"] for r in recs] == list(design_search.DELTA_FRACTIONS)
    assert all(r["status"] == "ok" for r in recs), [r["reason"] for r in recs]
    assert all(np.isfinite(r["h2_xbar"]) and np.isfinite(r["h2_pairwise_max"]) for r in recs)
    assert all(r["delta"] == pytest.approx(r["delta_over_delta_max"] * dmax) for r in recs)
    # a second method at one point of the curve
    mid = recs[len(recs) // 2]
    x, pair = independent_h2("partial", n3, rho, mid["delta"])
    assert mid["h2_xbar"] == pytest.approx(x, rel=AGREE)
    assert mid["h2_pairwise_max"] == pytest.approx(pair, rel=AGREE)
    assert json.dumps(recs, allow_nan=False)


def test_h2_against_delta_beyond_delta_max_is_not_applicable(ws, n3):
    """Negative control: no Q_rho > 0 for delta above delta_max."""
    dmax, _ = ws.delta_max(4.0)
    recs = design_search.h2_against_delta(ws, n3, 4.0, deltas=[0.5 * dmax, 1.5 * dmax])
    assert [r["status"] for r in recs] == ["ok", "not_applicable"]
    assert recs[1]["h2_xbar"] is None


def test_h2_against_delta_refuses_bad_input(ws, n3):
    with pytest.raises(InputError):
        design_search.h2_against_delta(ws, n3, -1.0)
    with pytest.raises(InputError):
        design_search.h2_against_delta(ws, n3, 4.0, fractions=[0.5, 1.0])


# ---------------------------------------------------------------------------------------------
# output


def test_table_and_json(ws, n3):
    out = design.design(ws, 0.01, protocols=("full",))
    text = design.format_table(out)
    assert "paper-N3" in text and "NO" in text          # the paper's rho misses at G = 0.01
    assert "not proved" in text
    # every '-' in a row is explained under the table: the row's notes are printed
    for r in out:
        assert all(f"  note: {n}" in text for n in r.notes)
    for r in out:
        json.dumps(r.to_dict(), allow_nan=False)
        assert r.to_dict()["rho_paper_over_true"] < 1
    assert "<table>" in out[0]._repr_html_()


def test_grid_refuses_a_cap_below_one(ws, n3):
    with pytest.raises(InputError):
        design_search.rho_grid(8, 0.5)
    with pytest.raises(InputError):
        design.design(ws, 0.1, cap=0.5)
    assert design_search.rho_grid(2, 1e6)[-1] == 1e6 and design_search.rho_grid(8, 1.0) == (1.0,)


def test_grid_contains_the_claims_ladder():
    """The scan shares the workspace cache with the bound claims' ladder (same floats)."""
    from proofs.cases import SEARCH_RHO
    from proofs.theorem1_h2 import DIRECT_RHO_MAX

    assert design_search.DIRECT_RHO_MAX == DIRECT_RHO_MAX
    for protocol in design_search.PROTOCOLS:
        grid = set(design_search.rho_grid(design_search.GRID_PER_DECADE[protocol], 1e6))
        assert set(SEARCH_RHO) <= grid
