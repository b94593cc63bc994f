"""The report writers (Markdown, HTML, LaTeX) and the report folder, on hand-made documents:
what they show must be what the document says, and a folder is never half-written or mixed."""

import html.parser
import json
import os
import re

import pytest

from verify.report import report_doc
from verify.report import report_folder
from verify.report import report_html
from verify.core.errors import InputError
from verify.report.figure_files import new_figure, save_figure


def claim(cid, verdict="holds", margin=0.5, witness=None, details=None, cases=(), **kw):
    return {"id": cid, "ref": kw.get("ref", f"ref of {cid}"), "statement": f"{cid} says so",
            "uses": [], "verdict": verdict, "rigor": "numerical", "coverage": "2 graphs",
            "method": "by hand", "margin": margin, "margin_kind": "relative",
            "reason": kw.get("reason", f"reason of {cid} | with a pipe & <tag>"),
            "tolerance": {}, "cases": list(cases), "witness": witness,
            "details": details or {}}


def document(claims):
    return {"schema": "verify.results/1",
            "provenance": {"verify": "0.1.0", "python": "3.11", "packages": {"numpy": "2"},
                           "platform": "linux", "git": None, "seed": 7, "started": "now",
                           "command": ["verify", "report", "--out", "r"]},
            "inputs": {"model": {"name": "paper"}, "graphs": [{"name": "paper-N3", "N": 3,
                                                                 "edges": []}],
                       "rho": [4.0, 10.0], "delta": 0.0004, "claims": [], "seed": 7},
            "claims": claims}


WITNESS = {"graph": "paper-N3", "rho": 1e6, "delta": None, "lhs": 0.00208, "rhs": 9.53e-5,
           "verdict": "violated", "lhs_enclosure": [0.002079, 0.002081]}
MC_CASE = {"graph": "paper-N3", "rho": 4.0, "delta": 0.0004, "lhs": 5.9, "rhs": 5.84,
           "verdict": "holds", "se": 0.05, "z": 1.2, "protocol": "partial",
           "output": "x-bar (stacked)", "replicas": 400}


@pytest.fixture
def content(tmp_path):
    claims = [claim("cond.spanning_tree"), claim("lemma1.spectrum"),
              claim("thm1.bound_M", "violated", -20.8, WITNESS,
                    {"corrected_statement": "||T|| < M_c / sqrt(rho)",
                     "corrected_holds_on_every_case": True}),
              claim("thm2.bound_W", "inconclusive", None),
              claim("stoch.rms_equals_h2", cases=[MC_CASE])]
    fig = new_figure()
    fig.add_subplot().plot([1, 2], [2, 1])
    rec = save_figure(fig, tmp_path / "stage" / "figures", "thm1.bound_M-paper-N3",
                      "thm1.bound_M", "The bound M / rho", "Where it fails.")
    ex = save_figure(fig, tmp_path / "stage" / "figures", "example-N3", "example",
                     "Figure 2 regenerated", "Case I.")
    return report_doc.ReportContent(document(claims), [rec, ex],
                                    [{"graph": "paper-N3", "protocol": "full", "gamma": 0.1,
                                      "rho_true": 40.5, "paper_meets_target": False}],
                                    "targets 0.1", 1)


class _Collector(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.stack, self.errors, self.images, self.text = [], [], [], []

    VOID = {"meta", "img", "br", "hr", "link", "input", "wbr"}

    def handle_starttag(self, tag, attrs):
        if tag == "img":
            self.images.append(dict(attrs))
        if tag not in self.VOID:
            self.stack.append(tag)

    def handle_endtag(self, tag):
        if tag in self.VOID:
            return
        if not self.stack or self.stack[-1] != tag:
            self.errors.append(f"</{tag}> closes {self.stack[-1:] or 'nothing'}")
        else:
            self.stack.pop()

    def handle_data(self, data):
        self.text.append(data)


def test_html_is_well_formed_self_contained_and_shows_every_verdict(content):
    page = report_html.html_page(content)
    p = _Collector()
    p.feed(page)
    assert p.errors == [] and p.stack == []
    assert len(p.images) == 2 and all(i["src"].startswith("data:image/png;base64,")
                                      for i in p.images)
    assert not re.search(r'(src|href)="(https?:|//)', page)  # nothing fetched: opens offline
    text = " ".join(p.text)
    glued = "".join(p.text)            # an id breaks after its dots (<wbr>), not in words
    for c in content.claims():
        assert c["id"] in glued and c["verdict"] in text
    assert "<tag>" not in page and "&lt;tag&gt;" in page  # reasons are escaped
    assert 'name="viewport"' in page and "@media print" in page
    assert page.count('<table class="verdicts">') == 1  # the phone styles find it
    assert all(t in ("<table>", '<table class="verdicts">')
               for t in re.findall(r"<table[^>]*>", page))


def test_violated_claim_shows_witness_beside_the_corrected_statement(content):
    page = report_html.html_page(content)
    block = page[page.index('id="claim-thm1.bound_M"'):]
    block = block[:block.index('id="claim-thm2.bound_W"')]
    assert "Witness" in block and "Corrected statement" in block
    assert "M_c / sqrt(rho)" in block and "checked: holds" in block
    # the margin of the witness is computed from its two sides, not copied
    assert report_doc.fmt_number((9.53e-5 - 0.00208) / 9.53e-5) in block
    md = report_doc.markdown(content)
    assert "**Witness**" in md and "**Corrected statement**" in md


def test_findings_list_violated_before_inconclusive(content):
    found = [c["id"] for c in report_doc.findings(content)]
    assert found == ["thm1.bound_M", "thm2.bound_W"]
    md = report_doc.markdown(content)
    assert md.index("## Findings") < md.index("## Verdicts")


def test_markdown_table_rows_and_escaped_pipes(content):
    md = report_doc.markdown(content)
    rows = [line for line in md.splitlines() if line.startswith("| `") or
            line.startswith("| cond.") or line.startswith("| thm") or line.startswith("| stoch")
            or line.startswith("| lemma")]
    table = [r for r in rows if r.count(" | ") >= 6]
    assert len(table) == len(content.claims())
    assert "\\| with a pipe & &lt;tag&gt;" in md
    assert "![The bound M / rho](figures/thm1.bound_M-paper-N3.png)" in md


def test_monte_carlo_table_carries_the_standard_errors(content):
    rows = report_doc.monte_carlo_rows(content)
    assert rows == [{"graph": "paper-N3", "protocol": "partial", "rho": 4.0, "delta": 0.0004,
                     "output": "x-bar (stacked)", "estimate": 5.9, "se": 0.05,
                     "h2_squared": 5.84, "z": 1.2, "replicas": 400, "verdict": "holds"}]
    assert "standard error" in report_doc.markdown(content)
    assert "0.05" in report_html.html_page(content)


def test_latex_table_has_one_row_per_claim_and_escapes(content):
    tex = report_html.latex_table(content)
    body = [line for line in tex.splitlines() if line.endswith("\\\\")]
    assert len(body) == len(content.claims()) + 1  # + the header row
    assert all(line.count(" & ") == 4 for line in body)
    # an id breaks only after a dot or an underscore
    assert "\\texttt{thm1.\\allowbreak{}bound\\_\\allowbreak{}M}" in tex
    assert "\\textbf{violated} (numerical)" in tex
    assert "\\textbar{}" in tex and "\\&" in tex
    assert tex.count("{") == tex.count("}")
    # it breaks across pages and its columns are fractions of the text width
    assert "\\begin{longtable}" in tex and "\\end{longtable}" in tex and "\\endhead" in tex
    assert "cm}" not in tex


def test_latex_table_fits_the_text_width(content, tmp_path):
    # compiled where a LaTeX is installed: no overfull line in the table or the theorems
    import shutil
    import subprocess

    if shutil.which("pdflatex") is None:
        pytest.skip("no pdflatex on this machine")
    (tmp_path / "claims.tex").write_text(report_html.latex_table(content))
    (tmp_path / "doc.tex").write_text("\\documentclass{article}\\usepackage{longtable}"
                                      "\\begin{document}\\input{claims.tex}\\end{document}\n")
    subprocess.run(["pdflatex", "-interaction=nonstopmode", "doc.tex"], cwd=tmp_path,
                   capture_output=True, timeout=120)
    log = (tmp_path / "doc.log").read_text(errors="replace")
    assert "Output written" in log and "Overfull" not in log


def test_provenance_lists_every_package_and_the_seed(content):
    rows = dict(report_doc.provenance_rows(content.doc))
    assert rows["seed"] == 7 and rows["package numpy"] == "2"
    assert rows["git commit"] == "(not a git checkout)"


def test_folder_is_written_whole_and_replaces_an_older_report(content, tmp_path):
    out = tmp_path / "report"
    files = report_folder.write_report_dir(out, content, tmp_path / "stage")
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [*report_doc.REPORT_FILES, "figures", report_doc.MARKER])
    assert json.loads(files["results.json"].read_text())["schema"] == "verify.results/1"
    assert not (tmp_path / "stage").exists()
    old_figure = out / "figures" / "thm1.bound_M-paper-N3.png"
    assert old_figure.is_file()
    report_folder.check_report_dir(out)  # an older report may be replaced
    stage = report_folder.staging_dir(out)
    (stage / "figures").mkdir()  # the new run draws no figures
    report_folder.write_report_dir(out, content, stage)
    assert not old_figure.exists()  # nothing of the older report is mixed in
    leftovers = [p.name for p in tmp_path.iterdir() if p.name.startswith(".report.")]
    assert leftovers == []
    assert oct(os.stat(out / "report.html").st_mode & 0o044) == oct(0o044 & ~_umask())


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_an_older_report_holding_a_file_of_yours_is_refused(content, tmp_path):
    out = tmp_path / "report"
    report_folder.write_report_dir(out, content, tmp_path / "stage")
    (out / "figures" / "my-notes.txt").write_text("keep me")
    with pytest.raises(InputError, match="figures/my-notes.txt' was not written by verify"):
        report_folder.check_report_dir(out)
    assert (out / "figures" / "my-notes.txt").read_text() == "keep me"


def test_an_internal_error_says_the_run_is_incomplete(content):
    content.doc["claims"][1]["details"] = {"internal_error": True}
    content.doc["claims"][1]["verdict"] = "inconclusive"
    warning = report_doc.incomplete_warning(content)
    assert "incomplete (exit code 4)" in warning and "lemma1.spectrum" in warning
    assert warning in report_html.html_page(content).replace("&#x27;", "'")
    assert "inconclusive (toolkit failure)" in report_doc.markdown(content)


def test_folder_with_other_files_is_refused(tmp_path):
    (tmp_path / "mine.txt").write_text("keep me")
    with pytest.raises(InputError, match="--out: .* is not a verify report folder"):
        report_folder.check_report_dir(tmp_path)
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(InputError, match="expected a folder"):
        report_folder.check_report_dir(f)
    report_folder.check_report_dir(tmp_path / "new" / "deeper")  # created when written
    empty = tmp_path / "empty"
    empty.mkdir()
    report_folder.check_report_dir(empty)


@pytest.mark.parametrize("value, text", [(None, "-"), ("inf", "inf"), (float("nan"), "nan"),
                                         (float("-inf"), "-inf"), (1.23456789, "1.235"),
                                         (True, "True")])
def test_numbers_are_formatted_without_inventing_values(value, text):
    assert report_doc.fmt_number(value) == text


def test_corrected_statement_fares_by_its_cases_and_missing_values_are_not_failures():
    base = {"corrected_statement": "||T|| < M_c / sqrt(rho)",
            "corrected_holds_on_every_case": False}
    cases = [{"verdict": "holds", "corrected_holds": True},
             {"verdict": "violated", "corrected_holds": True},
             {"verdict": "inconclusive", "corrected_holds": None}]
    c = claim("thm1.bound_M", "violated", details=base, cases=cases)
    assert report_doc._corrected(c)[1] == ("checked: holds on every evaluated case (2); "
                                           "1 case(s) without values not checked")
    cases[0]["corrected_holds"] = False
    assert report_doc._corrected(c)[1].startswith("checked: FAILS on 1 of 2 evaluated cases")
    assert report_doc._corrected(claim("x", details={})) is None


# --------------------------------------------------------------------- the corrected theorems

def corrected_claim(cid, proof_scope="statement", verdict="holds", rigor="certified",
                    enclosures=(("paper-N3", 130.12316798276794, 130.7550079532254),)):
    args = {g: {"proved": True, "K_enclosure": [lo, hi], "K": hi} for g, lo, hi in enclosures}
    c = claim(cid, verdict, 0.9, details={"arguments": args})
    c.update(rigor=rigor, proof_scope=proof_scope)
    return c


def theorems_of(*claims):
    return report_doc.corrected_theorems(report_doc.ReportContent(document(list(claims))))


def test_a_corrected_theorem_proved_for_its_statement_is_printed_with_its_constants():
    (t,) = theorems_of(corrected_claim("thm1.corrected"))
    assert t["proved"] and t["title"] == "Theorem 1" and "every rho >= 1" in t["scope"]
    assert t["constants"] == [("paper-N3", 130.12316798276794, 130.7550079532254)]
    content = report_doc.ReportContent(document([corrected_claim("thm1.corrected")]))
    tex = report_html.latex_table(content)
    # the constant rounded up, never below the proved upper end
    assert r"\textbf{Theorem 1 (corrected).}" in tex and r"$M_c \le 130.756$" in tex
    md = report_doc.markdown(content)
    assert "## Corrected theorems" in md and "| paper-N3 | 130.123 | 130.756 |" in md
    assert "Corrected theorems" in report_html.html_page(content)


@pytest.mark.parametrize("change, says", [
    ({"proof_scope": "cases"}, "evaluated cases only"),
    ({"rigor": "numerical", "proof_scope": None}, "evaluated cases only"),
    ({"verdict": "violated"}, "not proved: violated")])
def test_a_corrected_theorem_not_proved_for_every_rho_says_so(change, says):
    c = corrected_claim("thm2.corrected")
    c.update(change)
    (t,) = theorems_of(c)
    assert not t["proved"] and says in t["scope"]
    tex = report_html.latex_table(report_doc.ReportContent(document([c])))
    assert r"\emph{proved for every rho" not in tex and "(corrected; not proved here)" in tex


def test_a_graph_whose_constant_is_not_proved_keeps_the_theorem_unproved():
    c = corrected_claim("thm1.corrected")
    c["details"]["arguments"]["paper-N20"] = {"proved": False, "K_enclosure": None}
    (t,) = theorems_of(c)
    assert not t["proved"] and [g for g, _, _ in t["constants"]] == ["paper-N3"]


def test_no_corrected_claim_in_the_run_prints_no_theorem():
    assert theorems_of(claim("cond.spanning_tree")) == []
    assert "Corrected theorems" not in report_doc.markdown(
        report_doc.ReportContent(document([claim("cond.spanning_tree")])))


@pytest.mark.parametrize("x", [130.7550079532254, 1.23e-7, 66464.91186459284, 2.0, -3.14159265,
                               9.999999999e5, 1e-300, 7.0e22])
def test_outward_rounding_never_crosses_the_value(x):
    from decimal import Decimal

    assert Decimal(report_doc.fmt_outward(x, True)) >= Decimal(x)
    assert Decimal(report_doc.fmt_outward(x, False)) <= Decimal(x)
    assert len(Decimal(report_doc.fmt_outward(x, True)).normalize().as_tuple().digits) <= 6
