"""The report a person reads: Markdown, self-contained HTML and a LaTeX verdict table, written
from a results document (``verify.results/1``) and the figures made for it.

Every writer reads the same :class:`ReportContent`: the results document, the figure records
(:class:`verify.report.figure_files.FigureRecord`) and the extra tables (the design table, the
Monte Carlo table). The report opens with the verdict table (claim, paper reference, verdict,
rigor, coverage, margin, reason), then one section per lemma and theorem with its figures and,
for every violated claim, the witness beside the corrected statement the toolkit checked, then
the provenance. This module holds the content, its formatting and the Markdown; the HTML page
and the LaTeX table are in :mod:`verify.report.report_html`, and
:func:`verify.report.report_folder.write_report_dir` writes all of it into a folder so that
nothing is half-written and nothing of an older run is mixed in.
"""

import math
from dataclasses import dataclass, field

from verify.report.report_inputs import SECTION as INPUTS_SECTION, inputs_markdown

from verify.core.outward import fmt_outward


__all__ = ["ReportContent", "SECTIONS", "markdown", "REPORT_FILES", "MARKER",
           "HYPOTHESIS_FAILS", "hypothesis_failed"]

#: Claim-id prefixes of each section of the report, in order, with its title.
SECTIONS = (
    (("cond.", "nec."), "Hypotheses and their necessity",
     "The conditions of Theorems 1 and 2 on the model and the graph, and the claim that "
     "they are necessary (part 1, 'only if')."),
    (("lemma1",), "Lemma 1: the spectrum of L-bar", ""),
    (("are.",), "The Riccati equations of P and Q_rho", ""),
    (("thm1",), "Theorem 1: Protocol 1 (full-state coupling)", ""),
    (("thm2",), "Theorem 2: Protocol 2 (partial-state coupling)", ""),
    (("stoch.", "example."), "The numerical example and the stochastic interpretation",
     "The paper's Figures 2 and 3 (whose images are missing from its source) regenerated, "
     "and the RMS of the synchronization error under white noise against the H2 norm."),
)
#: The example section's introduction when its figures are not the paper's own (another
#: model, graph, rho or delta than the paper's example).
EXAMPLE_INTRO_OTHER = ("The panels of the paper's Figures 2 and 3 drawn for the selection's "
                       "model, graphs and cases (not the paper's example), and the RMS of the "
                       "synchronization error under white noise against the H2 norm.")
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
        """The claims as a reader sees them: the paper's labels and citation keys in their
        text fields named (``verify.claims.paper_names``); ``doc`` keeps them as recorded."""
        if getattr(self, "_readable", None) is None:
            self._readable = [_named(c) for c in self.doc.get("claims", [])]
        return self._readable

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
            figs = [f for f in self.figures if f.section != INPUTS_SECTION and (
                self.section_of(f.section) == title
                or (f.section == "example" and title == SECTIONS[-1][1]))]
            if title == SECTIONS[-1][1] and not any(
                    f.section == "example" and f.title.startswith(("Figure 2", "Figure 3"))
                    for f in figs):
                intro = EXAMPLE_INTRO_OTHER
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

#: The one word every report (run, report, sweep) uses for a hypothesis (cond.*) that fails
#: on the input: its claim is not_applicable in results.json, and so is every theorem claim
#: built on it; a report lists it among the findings.
HYPOTHESIS_FAILS = "hypothesis fails"


def hypothesis_failed(claim_id, verdict):
    return claim_id.startswith("cond.") and verdict == "not_applicable"


def consequence(c):
    """What a failed hypothesis (a claim of results.json) means for the agents, where the
    paper's necessity says it; None for the others."""
    if c.get("id") == "cond.spanning_tree":
        from proofs.conditions import no_spanning_tree_consequence

        return no_spanning_tree_consequence((c.get("details") or {}).get("a_hurwitz"))
    return None

#: The claim fields a reader reads as prose (labels and citation keys named there).
_PROSE = ("ref", "statement", "reason", "coverage", "method")


def _named(claim):
    from verify.claims.paper_names import readable

    out = dict(claim)
    for key in _PROSE:
        if isinstance(out.get(key), str):
            out[key] = readable(out[key])
    return out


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


#: The corrected theorems a run can prove: (claim, title, constant, protocol).
CORRECTED_THEOREMS = (
    ("thm1.corrected", "Theorem 1", "M_c", "Protocol 1 (full-state coupling)"),
    ("thm2.corrected", "Theorem 2", "W_c", "Protocol 2 (partial-state coupling)"))


def corrected_theorems(content):
    """The corrected theorems as this run proved them, for an erratum: a list of dicts with
    ``id``, ``title``, ``protocol``, ``statement``, ``constant``, ``proved`` (True only for a
    holding verdict, symbolic or certified, for the statement: every rho >= 1), ``scope``
    (the interval of rho proved, or what is missing) and ``constants``: (graph, lower, upper)
    of the proved enclosure of the constant on each graph (the upper end is the constant the
    theorem may print)."""
    by_id = {c["id"]: c for c in content.claims()}
    out = []
    for cid, title, constant, protocol in CORRECTED_THEOREMS:
        c = by_id.get(cid)
        if c is None:
            continue
        args = (c.get("details") or {}).get("arguments") or {}
        constants = [(g, a["K_enclosure"][0], a["K_enclosure"][1]) for g, a in args.items()
                     if a.get("proved") and a.get("K_enclosure")]
        proved = (c["verdict"] == "holds" and c.get("rigor") in ("symbolic", "certified")
                  and c.get("proof_scope") == "statement" and len(constants) == len(args) > 0)
        if proved:
            scope = "proved for every rho >= 1 (" + rigor_text(c) + ")"
        elif c["verdict"] == "holds":
            scope = ("not proved for every rho >= 1: it holds on the evaluated cases only ("
                     f"{rigor_text(c)}; {c.get('coverage') or 'no coverage recorded'})")
        else:
            scope = f"not proved: {c['verdict']} ({short(c.get('reason'), 200)})"
        out.append({"id": cid, "title": title, "protocol": protocol, "constant": constant,
                    "statement": c.get("statement", ""), "proved": proved, "scope": scope,
                    "constants": constants})
    return out


CORRECTED_INTRO = ("The paper's bounds M / rho and W / rho fail (Findings); these corrected "
                   "statements are what this run proves, with the constant's proved enclosure "
                   "on each graph (rounded outward).")


def constant_table(theorem):
    """(header, rows) of a corrected theorem's constants, rounded outward (lower end down,
    upper end up)."""
    k = theorem["constant"]
    return (("graph", f"{k} >=", f"{k} <="),
            [(g, fmt_outward(lo, False), fmt_outward(hi, True))
             for g, lo, hi in theorem["constants"]])


def _md_corrected_theorems(content):
    theorems = corrected_theorems(content)
    if not theorems:
        return []
    out = ["## Corrected theorems", "", CORRECTED_INTRO, ""]
    for t in theorems:
        out += [f"**{t['title']} (corrected), {t['protocol']}**: {t['statement']} "
                f"*{t['scope']}.*", ""]
        if t["constants"]:
            out += [_md_table(*constant_table(t)), ""]
    return out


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

def design_notes(rows):
    """[(row label, reason, notes)] of the design table: what each row's '-' and status mean
    (the notes ``verify design`` prints under its table)."""
    return [(f"{d.get('graph')} {d.get('protocol')} {d.get('output')}, G = {d.get('gamma')}",
             str(d.get("reason") or ""), [str(n) for n in d.get("notes") or []]) for d in rows]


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
            ("platform", p.get("platform")),
            ("git commit", p.get("git") or "(not a git checkout)"),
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
    out += inputs_markdown(doc, content.figures, figure_prefix)
    out += _md_corrected_theorems(content)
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
        for label, reason, notes in design_notes(content.design):
            out += [f"- **{label}**: {reason}"] + [f"  - {n}" for n in notes]
        out += [""]
    out += ["## Provenance", "", _md_table(("what", "value"), provenance_rows(doc)), ""]
    return "\n".join(out)


def _finding_kind(c):
    if hypothesis_failed(c["id"], c["verdict"]):
        return HYPOTHESIS_FAILS
    return c["verdict"]


def findings(content):
    """The claims a reader should see first: violated, failed hypotheses, inconclusive."""
    order = {"violated": 0, HYPOTHESIS_FAILS: 1, "inconclusive": 2}
    return sorted((c for c in content.claims() if _finding_kind(c) in order),
                  key=lambda c: order[_finding_kind(c)])


def _finding_verdict(c):
    if (c.get("details") or {}).get("internal_error"):
        return "inconclusive (toolkit failure)"
    return _finding_kind(c)


def finding_text(c):
    """A finding's whole text: the reason, and what a failed hypothesis means."""
    text = " ".join(str(c.get("reason", "")).split())
    if _finding_kind(c) == HYPOTHESIS_FAILS:
        text += "; " + (consequence(c) or "the theorems' claims do not apply to this input")
    return text


def no_findings_line(content):
    return ("Every claim holds or does not apply." if content.claims() else
            "No claim was run.")


def _md_findings(content):
    found = findings(content)
    if not found:
        return [no_findings_line(content), ""]
    return ["## Findings", ""] + [
        f"- **`{c['id']}` {_finding_verdict(c)}** ({c.get('ref', '')}): {finding_text(c)}"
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
                _md_table(("field", "value"),
                          [(k, _cell(v)) for k, v in _witness_pairs(c["witness"])]),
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
