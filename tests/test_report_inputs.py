"""What a report shows of its inputs and of a failed hypothesis, and the paper's labels read as
names (issue 21): on hand-made documents, each with the case that must not pass."""

import re
from pathlib import Path

from verify.claims import paper_names
from verify.report import report_doc, report_html, report_inputs

PAPER = Path(__file__).resolve().parents[1].parent / "shared" / "seed"


def _claim(cid, verdict="holds", reason="fine", ref="Theorem 1 (mainthm2)"):
    return {"id": cid, "ref": ref, "statement": f"{cid} (arespecial3)", "uses": [],
            "verdict": verdict, "rigor": "symbolic", "coverage": "", "method": "",
            "margin": None, "reason": reason, "cases": [], "witness": None, "details": {}}


def _doc(claims, graphs=None):
    model = {"name": "mine", "A": [[0.0, 1.0], [-2.0, -0.5]], "B": [[0.0], [1.0]],
             "C": [[1.0, 0.0]], "E": [[0.0], [0.1]]}
    graphs = graphs or [{"name": "ring:4", "N": 4,
                         "edges": [[2, 1, 1], [3, 2, 1], [4, 3, 1], [1, 4, 2.5]]}]
    return {"schema": "verify.results/1", "provenance": {}, "claims": claims,
            "inputs": {"model": model, "graphs": graphs, "rho": [4.0], "delta": "auto",
                       "claims": [], "seed": 0}}


def test_inputs_show_the_matrices_and_the_edges():
    content = report_doc.ReportContent(_doc([_claim("cond.stabilizable")]))
    md = report_doc.markdown(content)
    assert "## Inputs" in md and "[-2.0, -0.5]" in md and "[0.1]" in md
    assert "3 <- 2" in md and "1 <- 4 (2.5)" in md
    page = report_html.html_page(content)
    assert '<h2 id="inputs">' in page and "[-2.0, -0.5]" in page and "1 &lt;- 4 (2.5)" in page


def test_long_edge_lists_are_cut_and_say_so():
    edges = [[i + 1, i, 1] for i in range(1, report_inputs.EDGES_SHOWN + 11)]
    doc = _doc([_claim("cond.stabilizable")],
               [{"name": "path:big", "N": len(edges) + 1, "edges": edges}])
    md = report_doc.markdown(report_doc.ReportContent(doc))
    assert "... and 10 more (all in results.json)" in md


def test_graph_drawings_only_up_to_fifty_nodes(tmp_path):
    small = {"name": "ring:4", "N": 4, "edges": [[2, 1, 1], [1, 2, 1]]}
    big = {"name": "path:60", "N": 60, "edges": [[i + 1, i, 1] for i in range(1, 60)]}
    recs = report_inputs.graph_figures(_doc([], [small, big]), tmp_path)
    assert [r.data["graph"] for r in recs] == ["ring:4"]
    assert recs[0].section == "inputs" and recs[0].files["png"].stat().st_size > 5000
    content = report_doc.ReportContent(_doc([], [small, big]), recs)
    assert "graph-1-ring_4.png" in report_doc.markdown(content)
    # drawn in the Inputs section, not again among the claims' sections
    assert all(f.section != "inputs" for *_, figs in content.sections() for f in figs)


def test_a_failed_hypothesis_is_a_finding():
    na = _claim("cond.spanning_tree", "not_applicable",
                "hypothesis fails for this input: nospan:5:1: no directed spanning tree")
    content = report_doc.ReportContent(_doc([_claim("cond.stabilizable"), na]))
    md = report_doc.markdown(content)
    assert "Every claim holds or does not apply" not in md
    assert "**`cond.spanning_tree` hypothesis fails**" in md
    assert "unless A is Hurwitz (not decided here) no protocol synchronizes these agents" in md
    assert "hypothesis fails" in report_html.html_page(content)
    # negative control: a theorem claim that does not apply is not a finding of its own
    other = _claim("thm1.sync", "not_applicable", "hypothesis (c) fails")
    content = report_doc.ReportContent(_doc([_claim("cond.stabilizable"), other]))
    assert "Every claim holds or does not apply" in report_doc.markdown(content)


def test_findings_and_reasons_whole():
    long = "the reason " + " ".join(f"word{i}" for i in range(200)) + " THE END"
    content = report_doc.ReportContent(_doc([_claim("thm1.bound_M", "violated", long)]))
    assert "THE END" in report_doc.markdown(content).split("## Inputs")[0]   # the finding
    page = report_html.html_page(content)
    finding = page.split('<h2 id="findings">')[1].split("</ul>")[0]
    assert "<details>" in finding and "THE END" in finding


def test_labels_and_citation_keys_read_as_names():
    content = report_doc.ReportContent(_doc([_claim(
        "nec.x", ref="Theorem 2 (mainthm4) 1 'only if' (e) ([saberi-lin-stoorvogel, "
                     "Theorem 2.3])")]))
    (c,) = content.claims()
    assert c["ref"] == ("Theorem 2, part 1 'only if' (e) ([Saberi, Lin and Stoorvogel, "
                        "Theorem 2.3])")
    assert c["statement"] == "nec.x (the Riccati equation of Q_rho)"
    # results.json keeps what was recorded
    assert content.doc["claims"][0]["ref"].startswith("Theorem 2 (mainthm4)")


#: The paper's \label{...} keys, as read from its LaTeX source (checked against the source
#: itself where it is at hand, beside the checkout).
PAPER_LABELS = {"Architecture", "CaseII", "CaseI", "LbarL", "arespecial3", "arespecial",
                "ass1a", "ass1b", "boundapl", "eqa1", "eqtc", "homst-agent-model",
                "homst-zeta", "info1", "mainthm2", "mainthm4", "newsystem22", "newsystem2",
                "newsystem3", "prob4", "protoco1", "pscp1", "pscp3", "rms-s-s", "rms-s",
                "synch_org", "tweinf"}


def test_the_label_list_is_the_papers():
    sources = list(PAPER.glob("*.txt")) if PAPER.is_dir() else []
    if not sources:
        import pytest

        pytest.skip("the paper's source is not beside this checkout")
    text = sources[0].read_text(encoding="utf-8", errors="replace")
    assert set(re.findall(r"\\label\{([^}]*)\}", text)) == PAPER_LABELS


def test_every_label_of_the_paper_has_a_name():
    labels = PAPER_LABELS
    assert labels and labels <= set(paper_names.LABELS)
    # negative control: an unknown label is left as it is, not guessed
    assert paper_names.readable("see (nosuchlabel)") == "see (nosuchlabel)"


def test_claim_ids_break_only_after_dots():
    assert report_html._claim_id_html("thm1.bound_M") == "<code>thm1<wbr>.bound_M</code>"


def test_a_reference_opening_with_a_label_is_not_double_bracketed():
    assert paper_names.readable("(arespecial3), Protocol 2") == (
        "the Riccati equation of Q_rho, Protocol 2")
    # negative control: a label inside the text keeps its parentheses, a numbered name too
    assert paper_names.readable("from (arespecial)") == "from (the Riccati equation of P)"
    assert paper_names.readable("(mainthm2) 1(a)") == "(Theorem 1) 1(a)"


def test_the_example_section_says_whose_example_it_draws():
    from verify.report.figure_files import FigureRecord

    def content(title):
        fig = FigureRecord("example-g", "example", title, "caption", {}, {})
        return report_doc.ReportContent(_doc([_claim("stoch.rms_equals_h2")]), [fig])

    title = report_doc.SECTIONS[-1][1]
    paper = dict((t, i) for t, i, *_ in content("Figure 2 (Case I, N = 3): ...").sections())
    other = dict((t, i) for t, i, *_ in content("Example on graph ring:4 (N = 4)").sections())
    assert paper[title].startswith("The paper's Figures 2 and 3 (whose images")
    assert other[title] == report_doc.EXAMPLE_INTRO_OTHER


def test_a_weighted_graph_shows_its_weights(tmp_path):
    weighted = {"name": "w", "N": 3, "edges": [[2, 1, 2.5], [3, 2, 1]]}
    plain = {"name": "p", "N": 3, "edges": [[2, 1, 1], [3, 2, 1]]}
    recs = report_inputs.graph_figures(_doc([], [weighted, plain]), tmp_path)
    by = {r.data["graph"]: r for r in recs}
    assert by["w"].data["weights_drawn"] and "weight a_ij" in by["w"].caption
    # negative control: unit weights are not written
    assert not by["p"].data["weights_drawn"] and "weight" not in by["p"].caption


def test_the_design_section_says_why_a_cell_is_empty():
    row = {"graph": "g", "protocol": "partial", "output": "x-bar", "gamma": 0.1,
           "status": "ok", "rho_true": 4486.4, "rho_corrected": 1.63e6,
           "h2_at_rho_corrected": None, "reason": "rho = 4486.41: H2 < G",
           "notes": ["rho = 1.63e+06 is beyond the evaluation limit 1e+06 of Protocol 2: "
                     "not evaluated"]}
    content = report_doc.ReportContent(_doc([_claim("cond.stabilizable")]), [],
                                       design=[row], design_note="how")
    md = report_doc.markdown(content)
    assert "- **g partial x-bar, G = 0.1**: rho = 4486.41: H2 < G" in md
    assert "  - rho = 1.63e+06 is beyond the evaluation limit" in md
    page = report_html.html_page(content)
    assert "<summary>notes</summary>" in page and "beyond the evaluation limit" in page
