"""The report as one self-contained HTML page (figures embedded, no external resources, tables
that scroll sideways on a phone, print styles) and the verdict table as plain LaTeX, from the
same :class:`~verify.report.report_doc.ReportContent` as the Markdown.
"""

import base64
import html
from pathlib import Path

from verify.report.report_doc import (_REASON_CUT, CORRECTED_INTRO, DESIGN_COLUMNS, MC_COLUMNS,
                                      SECTIONS, VERDICT_HEADER, _cell, _corrected, design_notes,
                                      _finding_verdict, _witness_pairs, constant_table,
                                      corrected_theorems, finding_text, findings, fmt_margin,
                                      fmt_outward, incomplete_warning, inputs_summary,
                                      monte_carlo_rows, no_findings_line, provenance_rows,
                                      rigor_text, short, summary_line)
from verify.report.report_inputs import inputs_html

__all__ = ["html_page", "latex_table", "verdict_table_html", "design_table_html"]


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
  /* a claim id breaks only after its dots (<wbr>), never letter by letter; the reason
     column keeps a readable width and the table scrolls sideways */
  td code, th code { overflow-wrap: normal; word-break: keep-all; }
  table.verdicts td:nth-child(7) { min-width: 15rem; }
  figure img { width: 100%; } .matrices figure { flex: 1 1 100%; } }
figure[id^="fig-graph-"] img { max-width: 22rem; }
details > summary { cursor: pointer; }
.matrices { display: flex; flex-wrap: wrap; gap: 0 1.5rem; }
.matrices figure { margin: .3rem 0; } .matrices pre { margin: .2rem 0; font-size: .8rem;
  overflow-x: auto; background: #f6f8fa; padding: .3rem .5rem; border-radius: 4px; }
p.edges { font-family: ui-monospace, SFMono-Regular, Menlo, monospace; font-size: .8rem; }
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
    # the image links to the full-size file beside the page (figures/ of the report folder):
    # on a phone the figure is drawn at the page's width, a tap opens it whole
    return (f'<figure id="fig-{_e(f.name)}"><a href="figures/{_e(f.name)}.png">'
            f'<img src="{src}" alt="{_e(f.title)}"></a>'
            f'<figcaption><b>{_e(f.title)}.</b> {_e(f.caption)} '
            f'<a class="muted" href="figures/{_e(f.name)}.png">full size</a>'
            "</figcaption></figure>")


def _claim_id_html(cid):
    """A claim id that may break after its dots (not inside a word) on a narrow screen."""
    return "<code>" + "<wbr>.".join(_e(part) for part in cid.split(".")) + "</code>"


def _whole(text, limit=_REASON_CUT):
    """``text`` whole: short ones as they are, longer ones than the tables' cut folded behind
    their first words (opened on a click)."""
    text = " ".join(str(text or "").split())
    if len(text) <= limit:
        return _e(text)
    return (f"<details><summary>{_e(short(text, limit))}</summary>"
            f"<p>{_e(text)}</p></details>")


def verdict_table_html(content, link=True):
    rows = []
    for c in content.claims():
        cid = (("html", f'<a href="#claim-{_e(c["id"])}">{_claim_id_html(c["id"])}</a>')
               if link else ("html", _claim_id_html(c["id"])))
        rows.append([cid, c.get("ref", ""), _verdict_html(c["verdict"]), rigor_text(c),
                     ("html", _whole(c.get("coverage", ""), 90)), fmt_margin(c),
                     ("html", _whole(c.get("reason", "")))])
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
             inputs_html(doc, content.figures, lambda f: _figure_html(f, inline_figures)),
             _corrected_theorems_html(content),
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
                  design_table_html(content.design), design_notes_html(content.design)]
    parts += ['<h2 id="provenance">Provenance</h2>',
              _html_table(("what", "value"), provenance_rows(doc)), "</body></html>"]
    return "\n".join(parts) + "\n"


def _findings_html(content):
    found = findings(content)
    if not found:
        return f"<p>{_e(no_findings_line(content))}</p>"
    items = "".join(
        f'<li><a href="#claim-{_e(c["id"])}">{_claim_id_html(c["id"])}</a> '
        f'<span class="verdict {_e(c["verdict"])}">{_e(_finding_verdict(c))}</span> '
        f'<span class="muted">({_e(c.get("ref", ""))})</span>: {_whole(finding_text(c), 300)}'
        "</li>" for c in found)
    return f'<h2 id="findings">Findings</h2><ul>{items}</ul>'


def _corrected_theorems_html(content):
    theorems = corrected_theorems(content)
    if not theorems:
        return ""
    parts = ['<h2 id="corrected-theorems">Corrected theorems</h2>',
             f"<p>{_e(CORRECTED_INTRO)}</p>"]
    for t in theorems:
        parts.append(f"<p><b>{_e(t['title'])} (corrected), {_e(t['protocol'])}</b>: "
                     f"{_e(t['statement'])} <i>{_e(t['scope'])}.</i></p>")
        if t["constants"]:
            parts.append(_html_table(*constant_table(t), numeric=(1, 2)))
    return "\n".join(parts)


def design_table_html(rows):
    """The design table (dicts of ``verify.design`` results) as HTML (the Markdown bold of a
    missed target dropped: the cell says "no")."""
    return _html_table([h for _, h in DESIGN_COLUMNS],
                       [[_cell(d.get(k)).replace("**", "") for k, _ in DESIGN_COLUMNS]
                        for d in rows])


def design_notes_html(rows):
    """Each design row's reason, with its notes folded: what its '-' and status mean."""
    items = "".join(
        f"<li><b>{_e(label)}</b>: {_e(reason)}<details><summary>notes</summary><ul>"
        + "".join(f"<li>{_e(n)}</li>" for n in notes) + "</ul></details></li>"
        for label, reason, notes in design_notes(rows))
    return f"<ul>{items}</ul>"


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


def latex_table(content, reason_width="0.26\\linewidth"):
    """The verdict table as a LaTeX ``longtable`` a paper can ``\\input`` (it needs
    ``\\usepackage{longtable}``, part of every LaTeX distribution): it breaks across pages
    with its header repeated, and its columns are fractions of ``\\linewidth``, so it fits
    the text width of any class."""
    doc = content.doc
    p = doc.get("provenance", {})
    lines = [f"% verdict table written by verify {p.get('verify', '')} "
             f"(git {p.get('git') or 'n/a'}, started {p.get('started', '')})",
             f"% command: {' '.join(p.get('command', []))}",
             "% needs \\usepackage{longtable}; the verdict table, then the corrected theorems",
             "% (after the line '% the corrected theorems')",
             "{\\footnotesize\\setlength{\\tabcolsep}{3pt}",
             f"\\begin{{longtable}}{{p{{0.2\\linewidth}}p{{0.21\\linewidth}}"
             f"p{{0.14\\linewidth}}p{{0.09\\linewidth}}p{{{reason_width}}}}}",
             "\\hline",
             "claim & reference & verdict (rigor) & margin & reason \\\\",
             "\\hline\\endhead",
             "\\hline\\endfoot"]
    for c in content.claims():
        verdict = tex_escape(c["verdict"].replace("_", " "))
        if c["verdict"] == "violated":
            verdict = f"\\textbf{{{verdict}}}"
        # a claim id may break after a dot or an underscore, not inside a word
        cid = ".\\allowbreak{}".join(tex_escape(part) for part in c["id"].split("."))
        cid = cid.replace("\\_", "\\_\\allowbreak{}")
        lines.append(" & ".join([f"\\texttt{{{cid}}}",
                                 _breakable(tex_escape(short(c.get("ref", ""), 60))),
                                 f"{verdict} ({tex_escape(rigor_text(c))})",
                                 tex_escape(fmt_margin(c)),
                                 _breakable(tex_escape(short(c.get("reason", ""), 160)))])
                     + " \\\\")
    lines += ["\\end{longtable}}", ""] + latex_corrected_theorems(content)
    return "\n".join(lines)


def _breakable(tex):
    """Escaped text that may also break after an underscore (ids inside prose)."""
    return tex.replace("\\_", "\\_\\allowbreak{}")


_TEX_NORM_BOUND = (r"$\|T_{w\bar x}\|_{H_2} < K/\sqrt{\rho}$ and "
                   r"$\|T_{w(x_i - x_j)}\|_{H_2} < K/\sqrt{\rho}$ for every $\rho \ge 1$")
#: The corrected statements in LaTeX (the plain-text ones are the claims' statements).
_TEX_STATEMENTS = {
    # the constants displayed: inline, W_c's formula is wider than a column of text
    "thm1.corrected": (_TEX_NORM_BOUND.replace("K", "M_c") + r", where \[M_c = \|\Pi\|\sqrt{(N-1)"
                       r"\,\mathrm{tr}(P^{-1})}\,(\|X\| + W_2\|B'P\|\,\|BX\|)\]"),
    "thm2.corrected": (_TEX_NORM_BOUND.replace("K", "W_c") + r" and every admissible $\delta$, "
                       r"where \[W_c = \|\Pi\|\sqrt{(N-1)\,\mathrm{tr}(P^{-1})}\,(\|X\| + "
                       r"W_2\|B'P\|(\|\bar L\| + \|BX\|))\]"),
}


def _tex_rho(text):
    """The escaped 'rho >= 1' of a scope as math."""
    return text.replace("rho \\textgreater{}= 1", "$\\rho \\ge 1$")


def latex_corrected_theorems(content):
    """The corrected theorems this run proved, as LaTeX paragraphs after the table (standard
    LaTeX; in a table float or in the text), each with the interval of rho proved and its
    constant on each graph, rounded outward."""
    theorems = corrected_theorems(content)
    if not theorems:
        return []
    lines = ["% the corrected theorems as this run proved them (for an erratum)"]
    for t in theorems:
        k = t["constant"]
        consts = "; ".join(f"on \\texttt{{{tex_escape(g)}}}: ${k} \\le {fmt_outward(hi, True)}$"
                           for g, _, hi in t["constants"])
        label = "(corrected)" if t["proved"] else "(corrected; not proved here)"
        lines += [f"\\par\\medskip\\noindent\\textbf{{{t['title']} {label}.}} "
                  f"{tex_escape(t['protocol'])}: {_TEX_STATEMENTS[t['id']]}. "
                  f"\\emph{{{_tex_rho(tex_escape(t['scope']))}.}}"
                  + (f" Constants: {consts}." if consts else ""), ""]
    return lines
