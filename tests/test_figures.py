"""The report's figures (verify.report.figures): what is drawn is what the results document holds.

Two documents: ``tests/data/results_paper.json``, the bound claims (but thm1.h2_T3_B),
thm1.W2 and are.Q of a real default run (``verify run --json``, per-case diagnostics the
figures do not read stripped), and small
synthetic documents for the edge cases (missing claims, null/"nan"/"inf" values, one rho,
graph names with '/' and spaces). One live run (thm1.h2_T3_B and thm1.W2 on paper-N3)
checks the figures read what the current code writes.
"""

import copy
import json
import math
from pathlib import Path

import numpy as np
import pytest

from verify.report import figures
from verify.core.errors import InputError
from verify.report.figures_common import NameRegistry, num, safe_name

DATA = Path(__file__).parent / "data" / "results_paper.json"
#: The bound claims of the stored document (thm1.h2_T3_B is drawn live below).
BOUND_CLAIMS = ("thm1.h2_T3_PiBX", "thm1.bound_M", "thm2.tweinf", "thm2.bound_W")
GRAPHS = ("paper-N3", "paper-N20")
#: The drawn numbers are the document's floats, copied: equal to the last bit.
SAME = 0.0


@pytest.fixture(scope="module")
def real_doc():
    return json.loads(DATA.read_text())


@pytest.fixture(scope="module")
def real(real_doc, tmp_path_factory):
    out = tmp_path_factory.mktemp("figs")
    return {r.name: r for r in figures.bound_figures(real_doc, out)}


def claim_of(doc, cid):
    return next(c for c in doc["claims"] if c["id"] == cid)


def kind_of(case, cid):
    if cid in ("thm1.bound_M", "thm2.bound_W"):
        out = case.get("output", "")
        return "x-bar" if out.startswith("x-bar") else "pair" if out.startswith("pair") else None
    return "network" if cid.startswith("thm1.h2_T3") else "e-bar"


def drawable_cases(doc, cid, graph, kind):
    """(rho, lhs) of the cases a figure must draw, read straight from the document."""
    out = []
    for c in claim_of(doc, cid)["cases"]:
        rho, lhs = c["rho"], c["lhs"]
        if (c["graph"] == graph and kind_of(c, cid) == kind and isinstance(rho, (int, float))
                and isinstance(lhs, (int, float)) and rho > 0 and lhs > 0):
            out.append((rho, lhs, c["verdict"]))
    return sorted(out)


def drawn(panel):
    return sorted((r, v, d) for s in panel["series"].values()
                  for r, v, d in zip(s["rho"], s["lhs"], s["verdict"]))


# ----------------------------------------------------------------------------- real document

def test_real_document_gives_every_figure_as_png_and_svg(real):
    expected = {f"{c}-{g}" for c in BOUND_CLAIMS for g in GRAPHS}
    expected |= {f"thm1.W2-{g}" for g in GRAPHS} | {"are.Q-delta_max"}
    assert set(real) == expected
    for rec in real.values():
        png, svg = Path(rec.files["png"]), Path(rec.files["svg"])
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert "<svg" in svg.read_text()[:2000]
        assert rec.caption and rec.title
        assert rec.section == rec.name.rsplit("-paper-", 1)[0] or rec.section == "are.Q"


@pytest.mark.parametrize("cid", BOUND_CLAIMS)
def test_real_plotted_values_are_the_cases(real, real_doc, cid):
    for graph in GRAPHS:
        rec = real[f"{cid}-{graph}"]
        for kind, panel in rec.data["panels"].items():
            expected = drawable_cases(real_doc, cid, graph, kind)
            assert drawn(panel) == expected, (cid, graph, kind)
            violated = sum(1 for *_, d in expected if d == "violated")
            assert panel["counts"]["violated"] == violated


@pytest.mark.parametrize("cid", BOUND_CLAIMS)
def test_real_crossing_line_is_the_tail_crossing(real, real_doc, cid):
    tail = claim_of(real_doc, cid)["details"]["tail"]
    for graph in GRAPHS:
        for kind, panel in real[f"{cid}-{graph}"].data["panels"].items():
            entry = tail[f"{graph} / {kind}"]
            assert panel["crossing_rho"] == entry["crossing_rho"]
            assert panel["fit"]["coefficient"] == entry["lhs_fit"]["coefficient"]
            assert panel["fit"]["exponent"] == entry["lhs_fit"]["exponent"]


def test_real_extrapolation_reaches_the_crossing_where_the_cases_stop_short(real, real_doc):
    """paper-N20, thm1.bound_M: the crossing (4.4e6) is past the ladder (1e6): both fitted
    lines are extrapolated, and they meet at the tail's crossing rho (computed here from the
    drawn lines, independently of verify.claims.tail's formula)."""
    panel = real["thm1.bound_M-paper-N20"].data["panels"]["x-bar"]
    ext = panel["extrapolated"]
    assert ext is not None and max(ext["rho"]) > panel["crossing_rho"] > 1e6
    # the two drawn power laws, each from its first and last point, solved for their meeting
    rho = np.log(np.array(ext["rho"])[[0, -1]])
    lines = [np.log(np.array(ext[k])[[0, -1]]) for k in ("true_fit", "bound")]
    slope = [(y[1] - y[0]) / (rho[1] - rho[0]) for y in lines]
    meet = math.exp((lines[1][0] - lines[0][0]) / (slope[0] - slope[1]) + rho[0])
    assert meet == pytest.approx(panel["crossing_rho"], rel=1e-9)
    assert -slope[0] == pytest.approx(0.5, abs=1e-12)  # the structural rate the tail used
    # the bound's coefficient read from the cases is M of the constants
    M = claim_of(real_doc, "thm1.bound_M")["details"]["constants"]["paper-N20"]["M"]
    assert panel["bound_coefficient"] == pytest.approx(M, rel=1e-12)
    # paper-N3 crosses inside the ladder: nothing extrapolated
    assert real["thm1.bound_M-paper-N3"].data["panels"]["x-bar"]["extrapolated"] is None


def test_real_corrected_T3_bound_is_the_root_of_the_squared_bound(real, real_doc):
    series = real["thm1.h2_T3_PiBX-paper-N3"].data["panels"]["network"]["series"][""]
    cases = {c["rho"]: c for c in claim_of(real_doc, "thm1.h2_T3_PiBX")["cases"]
             if c["graph"] == "paper-N3"}
    for rho, cor in zip(series["rho"], series["corrected"]):
        assert cor == pytest.approx(math.sqrt(cases[rho]["corrected_bound_squared"]),
                                    rel=1e-15)
        assert cor ** 2 == pytest.approx(cases[rho]["corrected_bound_squared"], rel=1e-14)


def test_real_protocol2_series_split_by_delta(real):
    panel = real["thm2.bound_W-paper-N3"].data["panels"]["x-bar"]
    assert set(panel["series"]) == {"delta = auto", "delta = 0.0004"}
    assert panel["series"]["delta = 0.0004"]["rho"] == [4.0, 6.0, 10.0]


def test_real_inconclusive_tail_is_said(real):
    rec = real["thm2.bound_W-paper-N20"]
    assert rec.data["panels"]["x-bar"]["undrawn"] == 1  # the tail case without a rho
    assert "inconclusive" in rec.caption


def test_real_W2_figure_is_the_samples(real, real_doc):
    entry = claim_of(real_doc, "thm1.W2")["details"]["W2"]["paper-N20"]
    data = real["thm1.W2-paper-N20"].data
    eps = [s["epsilon"] for s in entry["samples"] if s["epsilon"] > 0]
    np.testing.assert_allclose(data["rho"], sorted(1 / e for e in eps), rtol=1e-15)
    limit = next(s for s in entry["samples"] if s["epsilon"] == 0)
    assert data["limit"] == [limit["lower"], limit["upper"]]
    assert data["W2"] == entry["upper"] == max(data["upper"])
    assert data["rho_at_sup"] == entry["rho_at_sup"]


def test_real_delta_max_figure_marks_the_paper_delta(real, real_doc):
    data = real["are.Q-delta_max"].data
    details = claim_of(real_doc, "are.Q")["details"]
    assert dict(zip(data["rho"], data["delta_max"])) == {
        float(k): v for k, v in details["delta_max"].items()}
    at10 = next(e for e in data["explicit"] if e["rho"] == 10.0)
    assert at10["delta"] == 0.0004
    # 0.0004 / delta_max(10) two ways: the case's own ratio and the details' delta_max
    assert at10["delta_over_delta_max"] == pytest.approx(
        0.0004 / details["delta_max"]["10.0"], rel=1e-12)
    assert 0.96 < at10["delta_over_delta_max"] < 0.98
    assert data["fit"]["exponent"] == details["delta_max_fit"]["exponent"]
    assert "97" in real["are.Q-delta_max"].caption


def test_real_holds_claim_is_drawn_with_its_margin(real):
    rec = real["thm2.tweinf-paper-N3"]
    assert rec.data["verdict"] == "holds"
    assert rec.data["panels"]["e-bar"]["counts"]["violated"] == 0
    assert rec.data["panels"]["e-bar"]["crossing_rho"] is None
    assert "margin 0.341" in rec.caption


# ----------------------------------------------------------------------------- synthetic

def case(graph, rho, lhs, rhs, verdict="holds", **extra):
    return {"graph": graph, "rho": rho, "delta": None, "lhs": lhs, "rhs": rhs,
            "verdict": verdict, "lhs_enclosure": None if not isinstance(lhs, float) else
            [lhs * (1 - 1e-9), lhs * (1 + 1e-9)], "rhs_enclosure": None, **extra}


def claim(cid, cases, verdict="violated", details=None):
    return {"id": cid, "ref": "Theorem 1 (mainthm2), end of the proof: x < y", "statement": "",
            "uses": [], "verdict": verdict, "rigor": "numerical", "coverage": "", "method": "",
            "margin": -1.0, "reason": "synthetic.", "tolerance": {}, "cases": cases,
            "witness": None, "details": details or {}}


def doc(*claims):
    return {"schema": "verify.results/1", "provenance": {}, "inputs": {}, "claims": list(claims)}


WEIRD = "my graph/2"


def synthetic_bound_M():
    """x-bar: sqrt decay against 1/rho with a crossing at rho = 100; pair: one value, and
    cases with a null, "nan" and "inf" side."""
    xb = "x-bar (stacked, node N as reference)"
    cases = [case(WEIRD, r, 1 / math.sqrt(r), 10 / r, "holds" if r < 100 else "violated",
                  output=xb, corrected_bound=20 / math.sqrt(r)) for r in (1.0, 10.0, 1000.0)]
    cases += [case(WEIRD, 4.0, 0.5, 2.5, output="pairwise x_1 - x_2 (the largest pair)",
                   pair=[1, 2], corrected_bound="nan"),
              case(WEIRD, 8.0, None, 1.25, "inconclusive", output="pairwise x_1 - x_2"),
              case(WEIRD, 9.0, "nan", "inf", "inconclusive", output="pairwise x_1 - x_2"),
              case(WEIRD, 16.0, "inf", 0.625, "inconclusive", output="pairwise x_1 - x_2"),
              case(WEIRD, None, None, None, "not_applicable", output="x-bar")]
    tail = {f"{WEIRD} / x-bar": {"kind": "ratio_grows", "verdict_hint": "violated",
                                 "lhs_fit": {"exponent": 0.5, "coefficient": 1.0,
                                             "window": [10.0, 1000.0]},
                                 "bound_exponent": 1.0, "crossing_rho": 100.0},
            f"{WEIRD} / pair": {"kind": "ratio_grows", "lhs_fit": None, "crossing_rho": "nan"}}
    return claim("thm1.bound_M", cases, details={"tail": tail})


def test_synthetic_weird_values_and_names(tmp_path):
    recs = figures.bound_figures(doc(synthetic_bound_M()), tmp_path)
    assert [r.name for r in recs] == ["thm1.bound_M-my_graph_2"]
    rec = recs[0]
    assert rec.data["graph"] == WEIRD
    xbar, pair = rec.data["panels"]["x-bar"], rec.data["panels"]["pair"]
    assert xbar["series"][""]["rho"] == [1.0, 10.0, 1000.0]
    assert xbar["series"][""]["lhs"] == [1.0, 1 / math.sqrt(10), 1 / math.sqrt(1000)]
    assert xbar["crossing_rho"] == 100.0 and xbar["counts"]["violated"] == 1
    assert xbar["undrawn"] == 1  # the not_applicable case without rho
    # only the one finite pair case is drawn; null, "nan" and "inf" values are not
    assert pair["series"][""]["rho"] == [4.0] and pair["undrawn"] == 3
    assert math.isnan(pair["series"][""]["corrected"][0])
    assert pair["crossing_rho"] is None and pair["extrapolated"] is None
    assert "3 case(s) without a drawable rho or value" in rec.caption
    for fmt in ("png", "svg"):
        assert Path(rec.files[fmt]).stat().st_size > 0


def test_synthetic_crossing_past_the_cases_is_extrapolated(tmp_path):
    c = synthetic_bound_M()
    c["cases"] = [k for k in c["cases"] if k["rho"] in (1.0, 10.0)]
    c["details"]["tail"][f"{WEIRD} / x-bar"]["window"] = [1.0, 10.0]
    rec, = figures.bound_figures(doc(c), tmp_path)
    ext = rec.data["panels"]["x-bar"]["extrapolated"]
    assert ext["rho"][0] == 10.0 and ext["rho"][-1] == pytest.approx(300.0)
    np.testing.assert_allclose(ext["true_fit"], np.array(ext["rho"]) ** -0.5, rtol=1e-12)
    np.testing.assert_allclose(ext["bound"], 10 / np.array(ext["rho"]), rtol=1e-12)
    assert "extrapolated" in rec.caption


def test_bound_of_another_form_is_not_extrapolated(tmp_path):
    """rhs not C / rho (a perturbed case): the bound's coefficient is refused, so no bound
    line is extended into the unknown."""
    c = synthetic_bound_M()
    c["cases"] = [k for k in c["cases"] if k["rho"] in (1.0, 10.0)]
    c["cases"][1]["rhs"] *= 1.01
    rec, = figures.bound_figures(doc(c), tmp_path)
    panel = rec.data["panels"]["x-bar"]
    assert panel["bound_coefficient"] is None
    assert "bound" not in panel["extrapolated"]


def test_verdict_marks_follow_the_cases_negative_control(tmp_path):
    """A case the document calls violated gets a red mark; flipping it to holds removes it."""
    c = synthetic_bound_M()
    rec, = figures.bound_figures(doc(c), tmp_path / "a")
    assert rec.data["panels"]["x-bar"]["counts"]["violated"] == 1
    flipped = copy.deepcopy(c)
    for k in flipped["cases"]:
        k["verdict"] = "holds" if k["verdict"] == "violated" else k["verdict"]
    rec, = figures.bound_figures(doc(flipped), tmp_path / "b")
    assert rec.data["panels"]["x-bar"]["counts"]["violated"] == 0
    assert "holds at every drawn case" in rec.caption


def test_single_rho_and_missing_or_empty_claims(tmp_path):
    one = claim("thm2.tweinf", [case("g", 4.0, 0.3, 1.0, delta_spec=0.0004)], "holds")
    empty = claim("thm1.h2_T3_B", [], "inconclusive")
    na = claim("thm1.h2_T3_PiBX", [case("g", None, None, None, "not_applicable")],
               "not_applicable")
    recs = figures.bound_figures(doc(one, empty, na), tmp_path)
    assert [r.name for r in recs] == ["thm2.tweinf-g"]
    assert recs[0].data["panels"]["e-bar"]["series"]["delta = 0.0004"]["lhs"] == [0.3]
    assert figures.bound_figures(doc(), tmp_path) == []
    assert figures.bound_figures({"schema": "verify.results/1"}, tmp_path) == []


def test_not_a_document_is_refused(tmp_path):
    with pytest.raises(InputError):
        figures.bound_figures([1, 2], tmp_path)


def test_W2_and_delta_max_with_non_finite_values(tmp_path):
    w2 = claim("thm1.W2", [], "holds", details={"W2": {"a b": {
        "upper": 3.0, "lower": 2.9, "rho_at_sup": "inf",
        "samples": [{"epsilon": 0.0, "lower": 2.9, "upper": 3.0},
                    {"epsilon": 0.5, "lower": "nan", "upper": 2.5},
                    {"epsilon": 1.0, "lower": 1.0, "upper": "inf"}]}}})
    q = claim("are.Q", [{"graph": None, "rho": 10.0, "delta": 0.0004, "lhs": 0, "rhs": 1,
                         "verdict": "holds", "lhs_enclosure": None, "rhs_enclosure": None,
                         "delta_how": "explicit", "delta_over_delta_max": "nan",
                         "origin": "paper"}], "holds",
              details={"delta_max": {"1.0": 0.25, "10.0": 4e-4, "100.0": "inf", "x": 1}})
    recs = {r.name: r for r in figures.bound_figures(doc(w2, q), tmp_path)}
    assert set(recs) == {"thm1.W2-a_b", "are.Q-delta_max"}
    w = recs["thm1.W2-a_b"].data
    assert w["rho"] == [2.0] and w["limit"] == [2.9, 3.0] and w["rho_at_sup"] is None
    d = recs["are.Q-delta_max"].data
    assert d["rho"] == [1.0, 10.0] and d["undrawn"] == 1 and d["fit"] is None
    assert math.isnan(d["explicit"][0]["delta_over_delta_max"])


def test_names_stay_unique_and_file_safe():
    names = NameRegistry()
    assert names("thm1.bound_M", "a b") == "thm1.bound_M-a_b"
    assert names("thm1.bound_M", "a_b") == "thm1.bound_M-a_b-2"
    assert names("thm1.bound_M", "A_B") == "thm1.bound_M-A_B-3"
    assert safe_name("../x/y") == "x_y"
    assert num("inf") == math.inf and num("-inf") == -math.inf
    assert math.isnan(num("nan")) and math.isnan(num(None)) and math.isnan(num(True))
    assert math.isnan(num("1.5"))  # a string is not a number the document wrote


# ----------------------------------------------------------------------------- H2 vs delta, design

def delta_records(delta_max=1e-3):
    out = []
    for q in (0.01, 0.1, 0.4, 0.5, 0.9):
        out.append({"delta": q * delta_max, "delta_over_delta_max": q, "h2_xbar": 2 - q,
                    "h2_pairwise_max": 1.5 - q, "status": "ok"})
    out.append({"delta": 0.99 * delta_max, "delta_over_delta_max": 0.99, "h2_xbar": None,
                "h2_pairwise_max": "nan", "status": "no Q_rho > 0"})
    return out


def test_h2_against_delta_figure(tmp_path):
    rec = figures.h2_against_delta_figure(delta_records(), tmp_path, "my graph", 10.0)
    assert rec.name == "h2-vs-delta-my_graph-rho10" and rec.section == "design"
    assert rec.data["x"] == "delta_over_delta_max"
    assert rec.data["delta_max"] == pytest.approx(1e-3, rel=1e-12)
    assert rec.data["h2_xbar"]["x"] == [0.01, 0.1, 0.4, 0.5, 0.9]
    assert rec.data["h2_xbar"]["h2"] == [1.99, 1.9, 1.6, 1.5, 2 - 0.9]
    assert "delta_max / 2" in rec.caption and "0.0004" in rec.caption  # 0.4 delta_max
    assert "1 delta(s) gave no value" in rec.caption
    for fmt in ("png", "svg"):
        assert Path(rec.files[fmt]).exists()


def test_h2_against_delta_without_a_shared_delta_max_uses_delta(tmp_path):
    recs = delta_records()
    recs[0]["delta_over_delta_max"] = 0.02  # inconsistent with the others
    rec = figures.h2_against_delta_figure(recs, tmp_path, "g", 4.0, section="thm2.bound_W")
    assert rec.data["x"] == "delta" and rec.data["delta_max"] is None
    assert rec.section == "thm2.bound_W" and "delta_max / 2" not in rec.caption


def test_h2_against_delta_nothing_drawable(tmp_path):
    bad = [{"delta": 1e-4, "delta_over_delta_max": 0.1, "h2_xbar": "inf",
            "h2_pairwise_max": None, "status": "ok"}]
    assert figures.h2_against_delta_figure(bad, tmp_path, "g", 4.0) is None
    assert figures.h2_against_delta_figure([], tmp_path, "g", 4.0) is None


def test_design_figure(tmp_path):
    rows = [{"graph": "paper-N3", "gamma": 0.1, "rho_true": 120.0, "rho_paper": 950.0,
             "rho_corrected": 1.7e6},
            {"graph": "paper-N20", "gamma": 0.1, "rho_true": 5e3, "rho_paper": "inf",
             "rho_corrected": None}]
    rec = figures.design_figure(rows, tmp_path)
    assert rec.data["rho_true"] == [120.0, 5e3]
    assert rec.data["rho_paper"] == [950.0, None]
    assert "2 value(s) missing" in rec.caption
    assert figures.design_figure([{"graph": "g", "gamma": 1, "rho_true": "nan"}],
                                 tmp_path) is None


# ----------------------------------------------------------------------------- live

def test_live_claims_are_drawn(tmp_path):
    """What the current code writes (thm1.h2_T3_B and thm1.W2 on paper-N3, through the
    document's JSON rule) is what the figures draw."""
    from proofs import theorem1_h2
    from verify.systems.graph_families import builtin_graph
    from verify.systems.model import builtin_model
    from verify.report import to_json
    from verify.claims.workspace import Selection, Workspace, default_cases

    ws = Workspace(Selection(builtin_model("paper"), [builtin_graph("paper-N3")],
                             default_cases([4.0, 10.0])))
    results = [theorem1_h2.thm1_h2_T3_B(ws), theorem1_h2.thm1_W2(ws)]
    d = json.loads(to_json(doc(*[r.to_dict() for r in results])))
    recs = {r.name: r for r in figures.bound_figures(d, tmp_path)}
    assert set(recs) == {"thm1.h2_T3_B-paper-N3", "thm1.W2-paper-N3"}
    panel = recs["thm1.h2_T3_B-paper-N3"].data["panels"]["network"]
    assert drawn(panel) == drawable_cases(d, "thm1.h2_T3_B", "paper-N3", "network")
    assert panel["crossing_rho"] == (
        claim_of(d, "thm1.h2_T3_B")["details"]["tail"]["paper-N3 / network"]["crossing_rho"])
    entry = claim_of(d, "thm1.W2")["details"]["W2"]["paper-N3"]
    assert recs["thm1.W2-paper-N3"].data["W2"] == entry["upper"]


def test_a_flat_w2_curve_is_drawn_flat_not_zoomed_onto_its_noise():
    # the oscillator's rho ||T2^-1|| is constant to 2e-6: an axis fitted to the data showed
    # the enclosures' width as a jagged curve with an offset label (seen by a new user)
    from verify.report import figures_misc
    from verify.report.figure_files import new_figure

    ax = new_figure().add_subplot()
    values = [1.7371823, 1.7371800, 1.7371827]
    ax.plot([1, 10, 100], values)
    figures_misc._flat_y(ax, values)
    lo, hi = ax.get_ylim()
    assert lo == pytest.approx(1.7371813 * 0.9, rel=1e-6)
    assert hi == pytest.approx(1.7371813 * 1.1, rel=1e-6)
    assert not ax.yaxis.get_major_formatter().get_useOffset()


def test_h2_against_delta_without_the_paper_mark(tmp_path):
    # issue 21: on another model the paper's delta = 0.0004 is not marked
    rec = figures.h2_against_delta_figure(delta_records(), tmp_path, "g", 10.0,
                                          paper_mark=False)
    assert "the paper's" not in rec.caption and "delta_max / 2" in rec.caption
    marked = figures.h2_against_delta_figure(delta_records(), tmp_path, "g", 10.0)
    assert "the paper's delta" in marked.caption


def test_a_figure_names_the_papers_labels_in_its_texts(tmp_path):
    # titles built from a claim's reference carry the paper's labels; the image, its title
    # and its caption name them, a citation in short form where room is scarce
    import matplotlib.pyplot as plt

    from verify.report.figure_files import save_figure

    fig, ax = plt.subplots()
    ax.set_title("thm1.bound_M (Theorem 1 (mainthm2), end of the proof)")
    ax.set_xlabel(r"$\rho$ via [stoorvogel-saberi-zhang-liu-ejc, Lemma 3]")
    ax.plot([1, 2], [1, 2], label="from (arespecial3)")
    ax.legend()
    rec = save_figure(fig, tmp_path, "f", "s", "via (tweinf) and [saberi-lin-stoorvogel]",
                      "caption with (mainthm4) and [stoorvogel-saberi-zhang-liu-ejc]")
    texts = [t.get_text() for t in fig.findobj(plt.Text)]
    plt.close(fig)
    assert "thm1.bound_M (Theorem 1, end of the proof)" in texts
    assert r"$\rho$ via [Stoorvogel et al., Lemma 3]" in texts          # math text untouched
    assert "from (the Riccati equation of Q_rho)" in texts
    assert rec.title == "via (the L2 bound on e-bar in Theorem 2's proof) and [Saberi et al.]"
    assert rec.caption == ("caption with (Theorem 2) and [Stoorvogel, Saberi, Zhang and Liu "
                           "(European Journal of Control)]")
