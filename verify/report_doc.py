"""The report a person reads: Markdown, self-contained HTML and a LaTeX verdict table, written
from a results document (``verify.results/1``) and the figures made for it.

Every writer reads the same :class:`ReportContent`: the results document, the figure records
(:class:`verify.figure_files.FigureRecord`) and the extra tables (the design table, the
Monte Carlo table). The report opens with the verdict table (claim, paper reference, verdict,
rigor, coverage, margin, reason), then one section per lemma and theorem with its figures and,
for every violated claim, the witness beside the corrected statement the toolkit checked, then
the provenance. :func:`write_report_dir` writes all of it into a folder so that nothing is
half-written and nothing of an older run is mixed in (see there).
"""

import base64
import html
import math
import os
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from verify.errors import InputError
from verify.report import nearest_existing_folder, readable_mode, to_json

__all__ = ["ReportContent", "SECTIONS", "markdown", "html_page", "latex_table",
           "write_report_dir", "check_report_dir", "REPORT_FILES", "MARKER"]

#: Claim-id prefixes of each section of the report, in order, with its title.
SECTIONS = (
    (("cond.", "nec."), "Hypotheses and their necessity",
     "The conditions of Theorems 1 and 2 on the model and the graph, and the claim that "
     "they are necessary (part 1, 'only if')."),
    (("lemma1",), "Lemma 1: the spectrum of L-bar", ""),
    (("are.",), "The Riccati equations (arespecial) and (arespecial3)", ""),
    (("thm1",), "Theorem 1: Protocol 1 (full-state coupling)", ""),
    (("thm2",), "Theorem 2: Protocol 2 (partial-state coupling)", ""),
    (("stoch.", "example."), "The numerical example and the stochastic interpretation",
     "The paper's Figures 2 and 3 (whose images are missing from its source) regenerated, "
     "and the RMS of the synchronization error under white noise against the H2 norm."),
)
#: The files a report folder holds (besides figures/).
REPORT_FILES = ("results.json", "report.md", "report.html", "claims.tex")
#: The file that marks a folder as a verify report (so a rerun may replace it).
MARKER = ".verify-report"
_REASON_CUT = 220
_VERDICT_COLOURS = {"holds": "#1a7f37", "violated": "#cf222e", "inconclusive": "#9a6700",
                    "not_applicable": "#57606a"}


@dataclass
class ReportContent:
    """What a report shows.

    Attributes
    ----------
    doc : dict
        The results document (``verify.results/1``), as :func:`verify.report.results_document`
        makes it.
    figures : list of FigureRecord
    design : list of dict
        ``verify.design`` results as dicts (may be empty).
    design_note : str
        How the design table was made (targets, grid, what is not proved).
    exit_code : int or None
        The exit code of the run (as ``verify run`` would return it).
    """

    doc: dict
    figures: list = field(default_factory=list)
    design: list = field(default_factory=list)
    design_note: str = ""
    exit_code: int | None = None

    def claims(self):
        return self.doc.get("claims", [])

    def section_of(self, claim_id):
        for prefixes, title, _ in SECTIONS:
            if any(claim_id == p.rstrip(".") or claim_id.startswith(p) for p in prefixes):
                return title
        return "Other claims"

    def sections(self):
        """[(title, intro, claims, figures)] in report order, only the non-empty ones."""
        order = [(title, intro) for _, title, intro in SECTIONS] + [("Other claims", "")]
        out = []
        for title, intro in order:
            cs = [c for c in self.claims() if self.section_of(c["id"]) == title]
            figs = [f for f in self.figures if self.section_of(f.section) == title
                    or (f.section == "example" and title == SECTIONS[-1][1])]
            if cs or figs:
                out.append((title, intro, cs, figs))
        return out

    def internal_errors(self):
        """The claims on which the toolkit itself failed (the run is incomplete: exit 4)."""
        return [c["id"] for c in self.claims() if (c.get("details") or {}).get("internal_error")]

    def counts(self):
        counts = {}
        for c in self.claims():
            counts[c["verdict"]] = counts.get(c["verdict"], 0) + 1
        return counts


# ----------------------------------------------------------------------------- formatting

def fmt_number(x, digits=4):
    """A number as a short string; the JSON strings "inf"/"nan" and None as themselves."""
    if x is None:
        return "-"
    if isinstance(x, str):
        return x
    if isinstance(x, bool):
        return str(x)
    try:
        x = float(x)
    except (TypeError, ValueError):
        return str(x)
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return f"{x:.{digits}g}"


def fmt_margin(claim):
    m = claim.get("margin")
    if m is None:
        return "-"
    text = fmt_number(m, 3)
    if isinstance(m, (int, float)) and not isinstance(m, bool) and m > 0:
        text = "+" + text
    return text + ("" if claim.get("margin_kind", "relative") == "relative" else " (abs)")


def rigor_text(claim):
    """A results document claim's rigor as the table prints it: 'certified (cases)' when its
    proof covers the evaluated cases only (verify.claims.rigor_label)."""
    rigor = claim.get("rigor", "")
    if rigor in ("symbolic", "certified") and claim.get("proof_scope") == "cases":
        return f"{rigor} (cases)"
    return rigor


def short(text, limit=_REASON_CUT):
    text = " ".join(str(text or "").split())
    return text if len(text) <= limit else text[:limit - 3].rstrip() + "..."


def _counts_text(counts):
    return ", ".join(f"{v} {k}" for k, v in sorted(counts.items()))


def summary_line(content):
    n = len(content.claims())
    return f"{n} claims: {_counts_text(content.counts())}"


def incomplete_warning(content):
    """One sentence when the toolkit failed on some claims (exit 4), else ''."""
    failed = content.internal_errors()
    if not failed:
        return ""
    return (f"The run is incomplete (exit code 4): the toolkit itself failed on "
            f"{', '.join(failed)} (internal error; reported inconclusive, which says nothing "
            "about the paper). Please report it with results.json.")


def _corrected(claim):
    """(statement, how it fared) of a claim's corrected statement, or None. How it fared is
    read off the cases (``corrected_holds`` True / False / absent), so that a case without
    values (an undecided tail) is said to be unchecked, not failing."""
    d = claim.get("details") or {}
    statement = d.get("corrected_statement")
    if not statement:
        return None
    cases = [c for c in claim.get("cases", []) if c.get("verdict") != "not_applicable"]
    marks = [c.get("corrected_holds") for c in cases if "corrected_holds" in c]
    failed = sum(m is False for m in marks)
    held = sum(m is True for m in marks)
    unchecked = len(cases) - held - failed
    if not marks:
        how = ("checked: holds" if d.get("corrected_holds_on_every_case") is True else
               "checked by the claim (see its reason)")
    elif failed:
        how = f"checked: FAILS on {failed} of {held + failed} evaluated cases"
    else:
        how = f"checked: holds on every evaluated case ({held})"
    if marks and unchecked:
        how += f"; {unchecked} case(s) without values not checked"
    return statement, how


def _witness_pairs(w):
    """The witness as (key, value) rows: both sides and the margin first."""
    if not isinstance(w, dict):
        return [("witness", str(w))]
    first = [k for k in ("graph", "rho", "delta", "output", "lhs", "rhs", "ratio", "verdict")
             if k in w]
    rows = [(k, w[k]) for k in first]
    lhs, rhs = w.get("lhs"), w.get("rhs")
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (lhs, rhs)) and rhs:
        rows.append(("margin (rhs - lhs)/|rhs|", (rhs - lhs) / abs(rhs)))
    rest = [(k, v) for k, v in w.items() if k not in first and k not in (
        "lhs_enclosure", "rhs_enclosure") and not isinstance(v, (dict, list))]
    for k in ("lhs_enclosure", "rhs_enclosure"):
        if w.get(k):
            rows.append((k, "[" + ", ".join(fmt_number(v, 8) for v in w[k]) + "]"))
    return rows + rest


def monte_carlo_rows(content):
    """The cases of ``stoch.rms_equals_h2`` as rows (graph, protocol, rho, delta, output,
    estimate, standard error, H2^2, z, verdict)."""
    for c in content.claims():
        if c["id"] != "stoch.rms_equals_h2":
            continue
        rows = []
        for case in c.get("cases", []):
            rows.append({
                "graph": case.get("graph"), "protocol": case.get("protocol", "-"),
                "rho": case.get("rho"), "delta": case.get("delta"),
                "output": case.get("output", "-"), "estimate": case.get("lhs"),
                "se": _first_key(case, ("se", "standard_error", "stderr")),
                "h2_squared": case.get("rhs"),
                "z": _first_key(case, ("z", "z_score", "zscore")),
                "replicas": _first_key(case, ("replicas", "n_replicas")),
                "verdict": case.get("verdict")})
        return rows
    return []


def _first_key(d, keys):
    for k in keys:
        if k in d:
            return d[k]
    return None


MC_COLUMNS = (("graph", "graph"), ("protocol", "protocol"), ("rho", "rho"),
              ("delta", "delta"), ("output", "output"),
              ("estimate", "E[z'z] (Monte Carlo)"), ("se", "standard error"),
              ("h2_squared", "H2^2 (Gramian)"), ("z", "z = (est - H2^2)/SE"),
              ("replicas", "replicas"), ("verdict", "verdict"))

DESIGN_COLUMNS = (("graph", "graph"), ("protocol", "protocol"), ("output", "output"),
                  ("gamma", "target G"), ("rho_true", "smallest rho (true H2 < G)"),
                  ("delta", "delta"), ("rho_paper", "rho from the paper's bound"),
                  ("h2_at_rho_paper", "true H2 there"),
                  ("paper_meets_target", "meets G?"),
                  ("rho_corrected", "rho from the corrected bound"),
                  ("corrected_meets_target", "meets G?"), ("status", "status"))


def _cell(v):
    if isinstance(v, (list, tuple)):
        return "(" + ", ".join(_cell(x) for x in v) + ")"
    if isinstance(v, bool) or v is None:
        return {True: "yes", False: "**no**", None: "-"}[v]
    return fmt_number(v)


def provenance_rows(doc):
    p = doc.get("provenance", {})
    rows = [("verify", p.get("verify")), ("python", p.get("python")),
            ("platform", p.get("platform")), ("git commit", p.get("git") or "(not a git checkout)"),
            ("seed", p.get("seed")), ("started", p.get("started")),
            ("command", " ".join(p.get("command", [])))]
    for k in ("machine", "blas"):
        if p.get(k):
            rows.append((k, p[k]))
    rows += [(f"package {name}", version or "(not installed)")
             for name, version in sorted((p.get("packages") or {}).items())]
    return rows


def inputs_summary(doc):
    i = doc.get("inputs", {})
    model = i.get("model", {})
    graphs = ", ".join(f"{g.get('name')} (N = {g.get('N')})" for g in i.get("graphs", []))
    rho = i.get("rho", [])
    rho_text = (", ".join(fmt_number(r) for r in rho) if len(rho) <= 8 else
                f"{len(rho)} values from {fmt_number(min(rho))} to {fmt_number(max(rho))}")
    delta = i.get("delta")
    delta = ", ".join(map(str, delta)) if isinstance(delta, list) else str(delta)
    return [("model", model.get("name")), ("graphs", graphs), ("rho", rho_text),
            ("delta", delta), ("seed", str(i.get("seed", 0))),
            ("claims", ", ".join(i.get("claims") or []) or "all")]


# ----------------------------------------------------------------------------- Markdown

def _md_escape(text):
    # a pipe would end the cell; < and > would be read as HTML by a Markdown renderer
    return (str(text).replace("|", "\\|").replace("\n", " ").replace("<", "&lt;")
            .replace(">", "&gt;"))


def _md_table(header, rows):
    lines = ["| " + " | ".join(_md_escape(h) for h in header) + " |",
             "| " + " | ".join("---" for _ in header) + " |"]
    lines += ["| " + " | ".join(_md_escape(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def verdict_table_rows(content, cut=True):
    rows = []
    for c in content.claims():
        rows.append([c["id"], c.get("ref", ""), c["verdict"], rigor_text(c),
                     short(c.get("coverage", ""), 90) if cut else c.get("coverage", ""),
                     fmt_margin(c), short(c.get("reason", "")) if cut else c.get("reason", "")])
    return rows


VERDICT_HEADER = ("claim", "paper reference", "verdict", "rigor", "coverage", "margin", "reason")


def markdown(content, figure_prefix="figures"):
    """The report as Markdown (figures linked as ``figures/NAME.png``)."""
    doc = content.doc
    out = ["# Verification report", "",
           f"The paper: Liu, Saberi, Stoorvogel, Nojavanzadeh, *Scale-free H2 almost state "
           f"synchronization for homogeneous networks of non-introspective agents*. "
           f"{summary_line(content)}.", ""]
    if incomplete_warning(content):
        out += [f"> **{incomplete_warning(content)}**", ""]
    out += [_md_table(("input", "value"), inputs_summary(doc)), ""]
    out += _md_findings(content)
    out += ["## Verdicts", "",
            _md_table(VERDICT_HEADER, verdict_table_rows(content)), "",
            "Margin: (rhs - lhs) / |rhs| at the worst case (positive: holds by that "
            "relative margin); (abs) where the right side is 0. Full reasons are in "
            "results.json and below.", ""]
    for title, intro, claims, figs in content.sections():
        out += [f"## {title}", ""]
        if intro:
            out += [intro, ""]
        for c in claims:
            out += _md_claim(c)
        if title == SECTIONS[-1][1]:
            out += _md_monte_carlo(content)
        for f in figs:
            out += [f"![{f.title}]({figure_prefix}/{f.name}.png)", "",
                    f"*{f.title}.* {f.caption}", ""]
    if content.design:
        out += ["## Design: the rho a target H2 norm needs", "", content.design_note, "",
                _md_table([h for _, h in DESIGN_COLUMNS],
                          [[_cell(d.get(k)) for k, _ in DESIGN_COLUMNS]
                           for d in content.design]), ""]
    out += ["## Provenance", "", _md_table(("what", "value"), provenance_rows(doc)), ""]
    return "\n".join(out)


def findings(content):
    """The claims a reader should see first: violated, then inconclusive ones."""
    order = {"violated": 0, "inconclusive": 1}
    return sorted((c for c in content.claims() if c["verdict"] in order),
                  key=lambda c: order[c["verdict"]])


def _finding_verdict(c):
    if (c.get("details") or {}).get("internal_error"):
        return "inconclusive (toolkit failure)"
    return c["verdict"]


def _md_findings(content):
    found = findings(content)
    if not found:
        return ["Every claim holds or does not apply.", ""]
    return ["## Findings", ""] + [
        f"- **`{c['id']}` {_finding_verdict(c)}** ({c.get('ref', '')}): "
        f"{short(c.get('reason'), 300)}"
        for c in found] + [""]


def _md_claim(c):
    out = [f"### `{c['id']}`: {c['verdict']} ({rigor_text(c)})", "",
           f"*{c.get('ref', '')}.* {c.get('statement', '')}", "",
           f"- reason: {' '.join(str(c.get('reason', '')).split())}",
           f"- coverage: {c.get('coverage', '') or '-'}",
           f"- method: {c.get('method', '') or '-'}",
           f"- margin: {fmt_margin(c)}",
           f"- uses: {', '.join(c.get('uses', [])) or '-'}", ""]
    if c["verdict"] == "violated" and c.get("witness") is not None:
        out += ["**Witness** (the case where it fails):", "",
                _md_table(("field", "value"), [(k, _cell(v)) for k, v in _witness_pairs(c["witness"])]),
                ""]
        corrected = _corrected(c)
        if corrected:
            out += [f"**Corrected statement** ({corrected[1]}): {corrected[0]}", ""]
    return out


def _md_monte_carlo(content):
    rows = monte_carlo_rows(content)
    if not rows:
        return []
    return ["**Monte Carlo: E[z'z] under unit-intensity white noise against the squared "
            "H2 norm** (holds within 3 standard errors, violated beyond 5):", "",
            _md_table([h for _, h in MC_COLUMNS],
                      [[_cell(r.get(k)) for k, _ in MC_COLUMNS] for r in rows]), ""]


# ----------------------------------------------------------------------------- HTML

_CSS = """
:root { --fg:#1f2328; --muted:#57606a; --line:#d0d7de; --bg:#ffffff; }
* { box-sizing: border-box; }
body { font: 15px/1.5 -apple-system, "Segoe UI", Helvetica, Arial, sans-serif; color: var(--fg);
       background: var(--bg); margin: 0 auto; padding: 1rem; max-width: 72rem; }
h1 { font-size: 1.6rem; } h2 { font-size: 1.3rem; border-bottom: 1px solid var(--line);
     padding-bottom: .2rem; margin-top: 2rem; } h3 { font-size: 1.05rem; margin-bottom: .3rem; }
code { font-family: ui-monospace, SFMono-Regular, Menlo, monospace; font-size: .9em; }
.scroll { overflow-x: auto; -webkit-overflow-scrolling: touch; margin: .5rem 0 1rem; }
table { border-collapse: collapse; font-size: .85rem; min-width: 100%; }
th, td { border: 1px solid var(--line); padding: .25rem .45rem; text-align: left;
         vertical-align: top; }
th { background: #f6f8fa; }
td.num { text-align: right; white-space: nowrap; font-variant-numeric: tabular-nums; }
.verdict { font-weight: 600; white-space: nowrap; }
.holds { color: #1a7f37; } .violated { color: #cf222e; } .inconclusive { color: #9a6700; }
.not_applicable { color: #57606a; }
.claim { border-left: 4px solid var(--line); padding: .2rem .8rem; margin: 1rem 0; }
.claim-violated { border-color: #cf222e; } .claim-holds { border-color: #1a7f37; }
.claim-inconclusive { border-color: #9a6700; }
.pair { display: flex; flex-wrap: wrap; gap: 1rem; }
.pair > div { flex: 1 1 20rem; min-width: 0; }
.witness { background: #fff5f5; padding: .4rem .6rem; border-radius: 4px; }
.corrected { background: #f0fff4; padding: .4rem .6rem; border-radius: 4px; }
figure { margin: 1rem 0; page-break-inside: avoid; break-inside: avoid; }
figure img { max-width: 100%; height: auto; border: 1px solid var(--line); }
figcaption { color: var(--muted); font-size: .85rem; }
.muted { color: var(--muted); }
.warning { background: #fff8c5; border: 1px solid #d4a72c; padding: .5rem .7rem;
           border-radius: 4px; font-weight: 600; }
@media print { body { max-width: none; font-size: 10pt; } .scroll { overflow: visible; }
  h2 { page-break-after: avoid; } a { color: inherit; text-decoration: none; } }
@media (max-width: 40rem) { body { padding: .5rem; font-size: 14px; }
  /* on a phone the verdict table keeps claim, verdict, rigor, margin and reason; the
     reference and coverage are in each claim's section below */
  table.verdicts th:nth-child(2), table.verdicts td:nth-child(2),
  table.verdicts th:nth-child(5), table.verdicts td:nth-child(5) { display: none; }
  td code, th code { overflow-wrap: anywhere; } }
"""


def _e(text):
    return html.escape(str(text), quote=True)


def _html_table(header, rows, numeric=(), table_class=None):
    head = "".join(f"<th>{_e(h)}</th>" for h in header)
    body = []
    for row in rows:
        cells = []
        for i, cell in enumerate(row):
            if isinstance(cell, tuple) and len(cell) == 2 and cell[0] == "html":
                cells.append(f"<td>{cell[1]}</td>")
            else:
                cls = ' class="num"' if i in numeric else ""
                cells.append(f"<td{cls}>{_e(cell)}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    table = f'<table class="{table_class}">' if table_class else "<table>"
    return (f'<div class="scroll">{table}<thead><tr>{head}</tr></thead><tbody>'
            + "".join(body) + "</tbody></table></div>")


def _verdict_html(v):
    return ("html", f'<span class="verdict {_e(v)}">{_e(v)}</span>')


def _figure_html(f, inline=True):
    png = f.files.get("png")
    if inline and png and Path(png).is_file():
        data = base64.b64encode(Path(png).read_bytes()).decode("ascii")
        src = f"data:image/png;base64,{data}"
    else:
        src = f"figures/{f.name}.png"
    return (f'<figure id="fig-{_e(f.name)}"><img src="{src}" alt="{_e(f.title)}" '
            f'><figcaption><b>{_e(f.title)}.</b> {_e(f.caption)}'
            "</figcaption></figure>")


def verdict_table_html(content, link=True):
    rows = []
    for c in content.claims():
        cid = (("html", f'<a href="#claim-{_e(c["id"])}"><code>{_e(c["id"])}</code></a>')
               if link else ("html", f"<code>{_e(c['id'])}</code>"))
        rows.append([cid, c.get("ref", ""), _verdict_html(c["verdict"]), rigor_text(c),
                     short(c.get("coverage", ""), 90), fmt_margin(c), short(c.get("reason", ""))])
    return _html_table(VERDICT_HEADER, rows, numeric=(5,), table_class="verdicts")


def html_page(content, inline_figures=True):
    """The report as one HTML page: figures embedded (base64 PNG), no external resources, so
    it opens offline; the tables scroll sideways on a phone; print styles included."""
    doc = content.doc
    parts = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
             '<meta name="viewport" content="width=device-width, initial-scale=1">',
             "<title>verify: verification report</title>", f"<style>{_CSS}</style></head><body>",
             "<h1>Verification report</h1>",
             "<p>The paper: Liu, Saberi, Stoorvogel, Nojavanzadeh, <i>Scale-free H2 almost state "
             "synchronization for homogeneous networks of non-introspective agents</i>. "
             f"<b>{_e(summary_line(content))}</b>.</p>",
             (f'<p class="warning">{_e(incomplete_warning(content))}</p>'
              if incomplete_warning(content) else ""),
             _html_table(("input", "value"), inputs_summary(doc)), _findings_html(content),
             '<h2 id="verdicts">Verdicts</h2>', verdict_table_html(content),
             '<p class="muted">Margin: (rhs - lhs) / |rhs| at the worst case (positive: holds by '
             "that relative margin); (abs) where the right side is 0.</p>"]
    for title, intro, claims, figs in content.sections():
        parts.append(f"<h2>{_e(title)}</h2>")
        if intro:
            parts.append(f"<p>{_e(intro)}</p>")
        for c in claims:
            parts.append(_claim_html(c, [f for f in figs if f.section == c["id"]],
                                     inline_figures))
        if title == SECTIONS[-1][1]:
            parts.append(_monte_carlo_html(content))
        claim_ids = {c["id"] for c in claims}
        for f in figs:
            if f.section not in claim_ids:
                parts.append(_figure_html(f, inline_figures))
    if content.design:
        parts += ['<h2 id="design">Design: the rho a target H2 norm needs</h2>',
                  f"<p>{_e(content.design_note)}</p>",
                  design_table_html(content.design)]
    parts += ['<h2 id="provenance">Provenance</h2>',
              _html_table(("what", "value"), provenance_rows(doc)), "</body></html>"]
    return "\n".join(parts) + "\n"


def _findings_html(content):
    found = findings(content)
    if not found:
        return "<p>Every claim holds or does not apply.</p>"
    items = "".join(
        f'<li><a href="#claim-{_e(c["id"])}"><code>{_e(c["id"])}</code></a> '
        f'<span class="verdict {_e(c["verdict"])}">{_e(_finding_verdict(c))}</span> '
        f'<span class="muted">({_e(c.get("ref", ""))})</span>: {_e(short(c.get("reason"), 300))}'
        "</li>" for c in found)
    return f'<h2 id="findings">Findings</h2><ul>{items}</ul>'


def design_table_html(rows):
    """The design table (dicts of ``verify.design`` results) as HTML (the Markdown bold of a
    missed target dropped: the cell says "no")."""
    return _html_table([h for _, h in DESIGN_COLUMNS],
                       [[_cell(d.get(k)).replace("**", "") for k, _ in DESIGN_COLUMNS]
                        for d in rows])


def _claim_html(c, figs, inline):
    v = c["verdict"]
    parts = [f'<div class="claim claim-{_e(v)}" id="claim-{_e(c["id"])}">',
             f'<h3><code>{_e(c["id"])}</code>: <span class="verdict {_e(v)}">{_e(v)}</span> '
             f'<span class="muted">({_e(rigor_text(c))})</span></h3>',
             f'<p><i>{_e(c.get("ref", ""))}.</i> {_e(c.get("statement", ""))}</p>',
             f'<p><b>Reason.</b> {_e(c.get("reason", ""))}</p>',
             f'<p class="muted"><b>Coverage:</b> {_e(c.get("coverage", "") or "-")}. '
             f'<b>Method:</b> {_e(c.get("method", "") or "-")}. <b>Margin:</b> '
             f'{_e(fmt_margin(c))}. <b>Uses:</b> {_e(", ".join(c.get("uses", [])) or "-")}.</p>']
    if v == "violated" and c.get("witness") is not None:
        witness = _html_table(("field", "value"), [(k, _cell(val)) for k, val in
                                         _witness_pairs(c["witness"])])
        corrected = _corrected(c)
        right = (f'<div class="corrected"><b>Corrected statement</b> ({_e(corrected[1])}):'
                 f"<p>{_e(corrected[0])}</p></div>") if corrected else ""
        parts.append(f'<div class="pair"><div class="witness"><b>Witness</b> (the case where '
                     f"it fails){witness}</div><div>{right}</div></div>")
    parts += [_figure_html(f, inline) for f in figs]
    parts.append("</div>")
    return "\n".join(parts)


def _monte_carlo_html(content):
    rows = monte_carlo_rows(content)
    if not rows:
        return ""
    body = [[_verdict_html(r[k]) if k == "verdict" else _cell(r.get(k)) for k, _ in MC_COLUMNS]
            for r in rows]
    return ("<h3>Monte Carlo: E[z'z] under unit-intensity white noise against the squared H2 "
            "norm</h3><p class=\"muted\">Holds within 3 standard errors, violated beyond 5, "
            "inconclusive between.</p>"
            + _html_table([h for _, h in MC_COLUMNS], body, numeric=(2, 3, 5, 6, 7, 8, 9)))


# ----------------------------------------------------------------------------- LaTeX

_TEX_SPECIAL = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#",
                "_": r"\_", "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}",
                "^": r"\textasciicircum{}", "<": r"\textless{}", ">": r"\textgreater{}",
                "|": r"\textbar{}"}


def tex_escape(text):
    return "".join(_TEX_SPECIAL.get(ch, ch) for ch in str(text))


def latex_table(content, reason_width="6.5cm"):
    """The verdict table as a LaTeX ``tabular`` a paper can ``\\input`` (standard LaTeX only:
    no package needed; ``\\small`` and the column widths are easy to change)."""
    doc = content.doc
    p = doc.get("provenance", {})
    lines = [f"% verdict table written by verify {p.get('verify', '')} "
             f"(git {p.get('git') or 'n/a'}, started {p.get('started', '')})",
             f"% command: {' '.join(p.get('command', []))}",
             "% \\input{claims.tex} inside a table environment, e.g.",
             "% \\begin{table}\\centering\\input{claims.tex}\\caption{...}\\end{table}",
             "{\\small",
             f"\\begin{{tabular}}{{p{{3.2cm}}p{{3.2cm}}llrp{{{reason_width}}}}}",
             "\\hline",
             "claim & reference & verdict & rigor & margin & reason \\\\",
             "\\hline"]
    for c in content.claims():
        verdict = tex_escape(c["verdict"].replace("_", " "))
        if c["verdict"] == "violated":
            verdict = f"\\textbf{{{verdict}}}"
        lines.append(" & ".join([f"\\texttt{{{tex_escape(c['id'])}}}",
                                 tex_escape(short(c.get("ref", ""), 60)), verdict,
                                 tex_escape(rigor_text(c)), tex_escape(fmt_margin(c)),
                                 tex_escape(short(c.get("reason", ""), 160))]) + " \\\\")
    lines += ["\\hline", "\\end{tabular}}", ""]
    return "\n".join(lines)


# ----------------------------------------------------------------------------- the folder

def check_report_dir(path):
    """Refuse, before any work, a ``--out`` folder that cannot hold a report.

    The folder may not exist yet (it is created), may be empty, or may hold an older verify
    report (it is replaced as a whole). A folder with other files is refused: a new report is
    never mixed with files it did not write.

    Raises
    ------
    InputError
        ``--out: ...`` saying what is wrong.
    """
    text = os.fspath(path)
    if not str(text).strip():
        raise InputError("--out", "expected a folder path, got ''")
    p = Path(text)
    if p.exists() and not p.is_dir():
        raise InputError("--out", f"expected a folder, got the file {text!r}")
    if p.is_dir() and any(p.iterdir()):
        if not (p / MARKER).is_file():
            raise InputError("--out", f"{text!r} exists and is not a verify report folder (it "
                             "has other files; give a new or empty folder, or an older "
                             "report's)")
        extra = _files_not_written_by_verify(p)
        if extra:
            raise InputError("--out", f"{text!r} is an older report, but {extra[0]!r} was not "
                             f"written by verify ({len(extra)} such file(s)); move them "
                             "away, or give another folder (a report replaces its folder "
                             "as a whole)")
    parent = nearest_existing_folder(p)
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise InputError("--out", f"cannot create a folder in {str(parent)!r}")


def _files_not_written_by_verify(folder):
    listed = set()
    for line in (folder / MARKER).read_text(encoding="utf-8", errors="replace").splitlines():
        if line.startswith("file: "):
            listed.add(line[len("file: "):])
    found = sorted(str(f.relative_to(folder)) for f in folder.rglob("*") if f.is_file())
    return [f for f in found if f != MARKER and f not in listed]


def staging_dir(path):
    """A new empty folder beside ``path`` to write the report into before it is renamed."""
    p = Path(os.fspath(path)).absolute()
    p.parent.mkdir(parents=True, exist_ok=True)
    return Path(tempfile.mkdtemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent))


def swap_folder(stage, path, writer):
    """Mark ``stage`` as written by ``writer`` (listing its files) and put it in place of
    ``path``: an older folder there is renamed aside, the new one renamed to ``path``, the old
    one deleted; so ``path`` is at every moment either the old folder or the new one, never a
    mixture. Returns the absolute target path."""
    stage = Path(stage)
    written = sorted(str(f.relative_to(stage)) for f in stage.rglob("*") if f.is_file())
    (stage / MARKER).write_text(
        f"written by {writer}; the next one written here replaces the folder as a "
        "whole, and refuses to if it holds files not listed here\n"
        + "".join(f"file: {name}\n" for name in written), encoding="utf-8")
    # every file and figures/ already has a plain write's mode; only mkdtemp's folder is private
    os.chmod(stage, readable_mode() | 0o111)
    target = Path(os.fspath(path)).absolute()
    old = None
    if target.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".old", dir=target.parent))
        os.rmdir(old)
        os.replace(target, old)
    try:
        os.replace(stage, target)
    except BaseException:
        if old is not None:
            os.replace(old, target)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
    return target


def write_report_dir(path, content, stage):
    """Write the report files into ``stage`` (a folder from :func:`staging_dir` that already
    holds ``figures/``), then put it in place of ``path``.

    The swap: an older report at ``path`` is renamed aside, the new folder renamed to
    ``path``, the old one deleted; so ``path`` is at every moment either the old report or the
    new one, never a mixture. Returns the paths written.
    """
    stage = Path(stage)
    texts = {"results.json": to_json(content.doc), "report.md": markdown(content),
             "report.html": html_page(content), "claims.tex": latex_table(content)}
    for name, text in texts.items():
        (stage / name).write_text(text, encoding="utf-8")
    target = swap_folder(stage, path, "verify report")
    return {name: target / name for name in REPORT_FILES} | {"figures": target / "figures"}
