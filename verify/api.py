"""The Python interface: what the command line does, as functions returning result objects.

>>> import verify
>>> run = verify.run(graphs=["paper-N3"], rho=[4, 10], delta=0.0004)   # doctest: +SKIP
>>> run.verdicts["thm1.bound_M"]                                        # doctest: +SKIP
'holds'
>>> run                        # in Jupyter: the verdict table and the bound figures
>>> verify.make_report(run, out="report/")                              # doctest: +SKIP

Models may be given as a built-in name, a file, an :class:`~verify.systems.model.AgentModel` or a
python-control ``StateSpace``; graphs as a built-in name or family, a file, a
:class:`~verify.systems.graph.Graph` or a networkx graph (a DiGraph edge (j, i) means a_ij: agent i
hears agent j). Bad input raises :class:`verify.core.errors.InputError` (a ``ValueError``) whose
message names the field.
"""

import sys
from dataclasses import dataclass, field
from pathlib import Path

from verify.core import progress
from verify.core.threads import with_limited_blas
from verify.core.errors import InputError, api_names
from verify.claims.workspace import PAPER_DELTA, Selection, Workspace
from verify.systems.graph import Graph
from verify.systems.model import AgentModel
# the selection and the run, exposed here with the other commands' functions
from verify.runs import (DEFAULT_GRAPHS, RunResult, _as_selection, _claim_patterns,  # noqa: F401
                         _rho_list, distinct_graphs, load_graph, load_model, run, selection)

__all__ = ["load_model", "load_graph", "distinct_graphs", "selection", "parse_gammas", "run",
           "compute_norms", "design_for_target", "make_report", "reproduce_baseline", "RunResult",
           "NormsResult", "DesignReport", "ReportResult", "ReproduceResult", "run_sweep",
           "SweepResult", "AgentModel", "Graph", "Selection"]

# The names differ from the modules verify.numerics.norms, verify.design, verify.report and
# verify.report.reproduce on purpose: a package attribute and a submodule cannot share a name.


# ----------------------------------------------------------------------------- norms

@dataclass
class NormsResult:
    """``verify.norms/1`` records, one per (protocol, graph, rho, delta)."""

    records: list
    selection: Selection
    command: list = field(default_factory=list)

    def to_dict(self):
        from verify import report as _report
        from verify.claims.records import SCHEMA

        return {"schema": SCHEMA, "provenance": _report.provenance(self.command,
                                                                    self.selection.seed),
                "inputs": self.selection.inputs_dict(), "records": self.records}

    def table(self):
        """The records as ``verify norms`` prints them."""
        lines = [f"{'protocol':<8} {'graph':<12} {'rho':>8} {'delta':>10} {'h2_xbar':>12} "
                 f"{'h2_pair_max':>12} {'pair':>8} {'hinf_xbar':>21}  status"]
        for r in self.records:
            delta = f"{r['delta']:.4g}" if r.get("delta") else "-"
            h2 = f"{r['h2_xbar']:.6g}" if "h2_xbar" in r else "-"
            pm = f"{r['h2_pairwise_max']:.6g}" if "h2_pairwise_max" in r else "-"
            pair = ",".join(map(str, r.get("h2_pairwise_argmax_nodes")
                                or r.get("h2_pairwise_argmax", []))) or "-"
            status = r["status"] + (f": {r['reason']}" if "reason" in r else "")
            lines.append(f"{r['protocol']:<8} {r['graph']:<12} {r['rho']:>8g} {delta:>10} "
                         f"{h2:>12} {pm:>12} {pair:>8} {_hinf_cell(r.get('hinf_xbar')):>21}"
                         f"  {status}")
        return "\n".join(lines)

    def __str__(self):
        return self.table()

    def __len__(self):
        return len(self.records)

    def __iter__(self):
        return iter(self.records)

    def _repr_html_(self):
        from verify.report.report_html import _html_table
        from verify.report.report_doc import fmt_number

        keys = ("protocol", "graph", "rho", "delta", "h2_xbar", "h2_pairwise_max",
                "h2_pairwise_argmax", "status")
        rows = [[fmt_number(r.get(k)) if k not in ("h2_pairwise_argmax",) else
                 str(r.get(k, "-")) for k in keys] for r in self.records]
        return _html_table(keys, rows, numeric=(2, 3, 4, 5))


def _hinf_cell(h):
    """[lower, upper] of an H-infinity record, '>= lower' when only a lower bound is known."""
    if not isinstance(h, dict) or h.get("lower") is None:
        return "-"
    if h.get("upper") is None:
        return f">= {h['lower']:.6g}"
    return f"[{h['lower']:.6g}, {h['upper']:.6g}]"


@api_names
@with_limited_blas
def compute_norms(sel=None, *, protocols=("full", "partial"), what=None, quiet=True,
                  command=None, **kwargs):
    """The norms themselves (``verify norms``): one record per (protocol, graph, rho, delta).

    ``what``: a subset of ``verify.claims.records.WHAT`` (or a comma-separated string); default
    ``verify.claims.records.default_what`` per graph (fast at every N).

    Returns
    -------
    NormsResult
    """
    from verify.claims.records import norms_record, parse_what

    sel = _as_selection(sel, kwargs)
    if isinstance(what, str):
        what = parse_what(what)
    for p in protocols:
        if p not in ("full", "partial"):
            raise InputError("protocols", f"expected 'full' or 'partial', got {p!r}")
    ws = Workspace(sel)
    jobs = [(p, g, spec) for p in protocols for g in sel.graphs
            for spec in (sel.cases if p == "partial" else sel.rho_cases())]
    records = []
    with progress.bar(len(jobs), "norms", show=None if not quiet else False,
                      unit="record") as b:
        for p, g, spec in jobs:
            b.advance(f"{p} {g.name} rho={spec.rho:g}", 0)
            records.append(norms_record(ws, p, g, spec, what=what))
            b.advance()
    return NormsResult(records, sel, list(command) if command else ["verify.norms"])


# ----------------------------------------------------------------------------- design

@dataclass
class DesignReport:
    """The rho (and delta) meeting a target H2 norm, per graph, protocol and output."""

    results: list
    gamma: list
    selection: Selection

    def to_dict(self):
        return {"schema": "verify.design/1", "gamma": self.gamma,
                "inputs": self.selection.inputs_dict(),
                "results": [r.to_dict() for r in self.results]}

    def table(self):
        from verify import design as _design

        return _design.format_table(self.results)

    def __repr__(self):
        return self.table()

    def _repr_html_(self):
        from verify.report.report_html import design_table_html

        return design_table_html([r.to_dict() for r in self.results])


@api_names
def parse_gammas(gamma):
    """Targets G from a number, a comma-separated string or a sequence, each parsed by
    :func:`verify.design_search.parse_gamma`.

    Raises
    ------
    InputError
        ``--gamma``: an entry that is not a finite number > 0, or no entry at all.
    """
    from verify.design_search import parse_gamma

    values = gamma if isinstance(gamma, (list, tuple)) else (
        str(gamma).split(",") if isinstance(gamma, str) else [gamma])
    if not values:
        raise InputError("--gamma", "expected at least one number")
    out = [parse_gamma(g) for g in values]
    twice = sorted({g for g in out if out.count(g) > 1})
    if twice:
        # refused as --rho's duplicates are: a typo more often than a wish
        raise InputError("--gamma", f"expected distinct targets, got {twice[0]:g} twice")
    return out


@api_names
@with_limited_blas
def design_for_target(gamma, sel=None, *, protocols=("full", "partial"), workspace=None, **kwargs):
    """The smallest rho (and, for Protocol 2, the delta) with true ||T_{w x-bar}||_H2 < gamma,
    beside the rho the paper's bound (and the corrected bound) would prescribe.

    Parameters
    ----------
    gamma : float or list of float
        Target(s) G > 0.

    Returns
    -------
    DesignReport
    """
    from verify import design as _design

    gammas = parse_gammas(gamma)
    sel = _as_selection(sel, kwargs) if workspace is None else workspace.selection
    ws = workspace or Workspace(sel)
    # an explicit delta (one number for every case) is the designer's and never replaced
    deltas = {c.delta for c in sel.cases}
    delta = deltas.pop() if len(deltas) == 1 else "auto"
    results = []
    for g in gammas:
        results += _design.design(ws, g, protocols=tuple(protocols), delta=delta)
    return DesignReport(results, gammas, sel)


# ----------------------------------------------------------------------------- report

@dataclass
class ReportResult:
    """Where :func:`make_report` wrote its files, and what it showed."""

    out: Path
    files: dict
    run: RunResult
    content: object

    @property
    def exit_code(self):
        return self.run.exit_code

    def to_dict(self):
        return {"out": str(self.out), "files": {k: str(v) for k, v in self.files.items()},
                "exit_code": self.exit_code,
                "figures": [f.to_dict() for f in self.content.figures]}

    def __str__(self):
        """What ``verify report`` prints after the table."""
        from verify.report import report_doc

        return (f"report written to {self.out}/: {', '.join(report_doc.REPORT_FILES)} and "
                f"{len(self.content.figures)} figures in figures/ (PNG and SVG)")

    def __repr__(self):
        return f"<ReportResult {self.out}: {len(self.content.figures)} figures; " \
               f"{self.run.counts()}>"

    def _repr_html_(self):
        from verify.report import report_html

        page = report_html.html_page(self.content)
        body = page[page.index("<body>") + len("<body>"):page.rindex("</body>")]
        return f"<div>{body}</div>"


#: The targets the report's design table uses when none is given.
DEFAULT_REPORT_GAMMA = (0.1, 0.01)


@api_names
@with_limited_blas
def make_report(result=None, out="report", *, gamma=DEFAULT_REPORT_GAMMA, quiet=True,
           command=None, **kwargs):
    """Run the claims (or take a :class:`RunResult`) and write a report folder: results.json,
    report.md, a self-contained report.html, claims.tex and ``figures/`` (PNG and SVG).

    Parameters
    ----------
    result : RunResult or Selection, optional
        A finished run (its workspace is reused), a selection, or None with the selection's
        keywords in ``kwargs``.
    out : path-like
        The folder: new, empty, or an older report (replaced as a whole, never mixed).
    gamma : float or sequence
        Targets of the design table (empty to leave it out).

    Returns
    -------
    ReportResult
    """
    from verify.report import report_folder

    report_folder.check_report_dir(out)
    gammas = parse_gammas(gamma) if gamma not in (None, (), []) else []
    if not isinstance(result, RunResult):
        result = run(result, quiet=quiet, command=command, **kwargs)
    elif kwargs:
        raise InputError("report", "give either a RunResult or the selection keywords")
    with report_folder.staged(out) as stage:
        content = build_content(result, stage / "figures", gammas, quiet)
        files = report_folder.write_report_dir(out, content, stage)
    return ReportResult(Path(out).absolute(), files, result, content)


def build_content(result, figdir, gammas, quiet=True):
    """The report's content for a run: its document, every figure, the design table."""
    from verify.report import report_doc

    doc = result.to_dict()
    steps = ["bound figures", "the paper's Figures 2 and 3", "H2 against delta", "design"]
    figs, design_rows, note = [], [], ""
    with progress.bar(len(steps), "report", show=None if not quiet else False,
                      unit="part") as b:
        b.advance(steps[0], 0)
        figs += _figure_step(lambda: __import__("verify.report.report_inputs",
                                                fromlist=["x"]).graph_figures(doc, figdir))
        figs += _figure_step(lambda: __import__("verify.report.figures", fromlist=["x"])
                             .bound_figures(doc, figdir))
        b.advance(steps[1])
        figs += _figure_step(lambda: _paper_figures(result, figdir))
        b.advance(steps[2])
        figs += _figure_step(lambda: _delta_figures(result, figdir))
        b.advance(steps[3])
        if gammas:
            d = design_for_target(gammas, workspace=result.workspace)
            design_rows = [r.to_dict() for r in d.results]
            note = _design_note(gammas)
        b.advance()
    return report_doc.ReportContent(doc, figs, design_rows, note, result.exit_code)


def _figure_step(make):
    # A figure that cannot be drawn must not sink the report: the claims are the evidence,
    # the figures only show them. The failure is said on standard error.
    try:
        return list(make())
    except InputError:
        raise
    except Exception as exc:  # noqa: BLE001 - reported, not hidden
        sys.stderr.write(f"warning: a figure could not be drawn: {type(exc).__name__}: "
                         f"{' '.join(str(exc).split())}\n")
        return []


def _paper_figures(result, figdir):
    from verify.report import figures_paper

    return figures_paper.paper_figures(result.workspace, figdir, seed=result.selection.seed)


#: rho at which the report draws H2 against delta on the paper's model (two of its three).
DELTA_FIGURE_RHO = (4.0, 10.0)


def delta_figure_rhos(ws):
    """The rho of the H2-vs-delta figures: the paper's 4 and 10 for the paper's example, else
    the smallest and the largest rho of the example's cases (the selection's own)."""
    from verify.report.figures_paper import example_cases, paper_example

    if paper_example(ws):
        return DELTA_FIGURE_RHO
    rhos = sorted({r for r, _ in example_cases(ws)})
    return tuple(rhos[:1] + rhos[-1:]) if len(rhos) > 1 else tuple(rhos)


def _delta_figures(result, figdir):
    from verify import design as _design
    from verify.report import figures
    from verify.report.figures_paper import is_paper_model

    out = []
    paper = is_paper_model(result.workspace.model)
    for k, graph in enumerate(result.selection.graphs):
        for rho in delta_figure_rhos(result.workspace):
            records = _design.h2_against_delta(result.workspace, graph, rho)
            # the graph's index in the name: two names that differ only in characters unsafe
            # for a file name must not write the same file
            fig = figures.h2_against_delta_figure(records, figdir, graph.name, rho,
                                                  name=f"h2-vs-delta-{k + 1}-rho{rho:g}",
                                                  paper_mark=paper)
            if fig is not None:
                out.append(fig)
    return out


def _design_note(gammas):
    from verify import design as _design

    return getattr(_design, "DESIGN_NOTE", "") or (
        f"Targets G = {', '.join(f'{g:g}' for g in gammas)}.")


# ----------------------------------------------------------------------------- reproduce

@dataclass
class ReproduceResult:
    """What :func:`reproduce_baseline` found: the differences (empty: it reproduces), the
    notes (version changes), and the new run's results document."""

    differences: list
    notes: list
    new: dict

    @property
    def reproduces(self):
        return not self.differences

    @property
    def exit_code(self):
        return 0 if self.reproduces else 1

    def to_dict(self):
        return {"reproduces": self.reproduces, "notes": list(self.notes),
                "differences": [d.to_dict() for d in self.differences]}

    def __repr__(self):
        head = ("reproduces the baseline" if self.reproduces else
                f"{len(self.differences)} difference(s) from the baseline")
        return "\n".join([f"<ReproduceResult: {head}>", *map(str, self.differences)])

    def _repr_html_(self):
        from verify.report.report_html import _e

        items = "".join(f"<li><code>{_e(d)}</code></li>" for d in self.differences)
        notes = "".join(f"<li>{_e(n)}</li>" for n in self.notes)
        head = ("reproduces the baseline" if self.reproduces else
                f"{len(self.differences)} difference(s) from the baseline")
        return f"<div><b>{_e(head)}</b><ul>{items}</ul><ul class='muted'>{notes}</ul></div>"


@api_names
@with_limited_blas
def reproduce_baseline(baseline, *, on_result=None):
    """Re-run what a results document recorded and compare (``verify reproduce``).

    Parameters
    ----------
    baseline : path-like or dict
        A ``results.json`` or its parsed document.
    on_result : callable, optional
        Called with each re-run claim's Result.

    Returns
    -------
    ReproduceResult

    Raises
    ------
    InputError
        The baseline cannot be read or is not a valid ``verify.results/1`` document.
    """
    from verify.report import reproduce as _reproduce

    new, differences, notes = _reproduce.reproduce(baseline, on_result=on_result)
    return ReproduceResult(differences, notes, new)


# ----------------------------------------------------------------------------- sweep

@dataclass
class SweepResult:
    """The outcome of :func:`run_sweep`: every row and task in its SQLite file (this run's
    and earlier ones'), and what this run did."""

    rows: list
    tasks: list
    counts: dict
    db: str
    claims: str = None

    def to_dict(self):
        from verify.report.sweep_report import summary_rows

        return {"schema": "verify.sweep/1", "db": self.db, "counts": self.counts,
                "tasks": self.tasks, "rows": self.rows,
                "summary": summary_rows(self.rows, self.claims)}

    def table(self):
        from verify.report.sweep_report import summary_table

        return "\n".join(summary_table(self.rows, self.claims))

    def __repr__(self):
        return self.table()

    def _repr_html_(self):
        from verify.report.report_html import _html_table
        from verify.report.sweep_report import summary_rows

        rows = [[s["family"], s["N"], s["tasks"], s["synchronizes"], s["h2_full"],
                 s["h2_partial"], "; ".join(f"{c}: {v}" for c, v in s["verdicts"].items())]
                for s in summary_rows(self.rows, self.claims)]
        return _html_table(["family", "N", "tasks", "synchronizes", "H2 full", "H2 partial",
                            "verdicts"], rows)


@api_names
def run_sweep(*, db, families=None, N="10,100", seeds="1", rho="4,10", delta=None,
              model="paper", claims=None, workers=1, scheduler=None, out=None, quiet=True):
    """``verify sweep``: the claims on graph families, checkpointed in the SQLite file ``db``.

    Parameters
    ----------
    db : path
        New, or an earlier sweep's: its finished tasks are not run again.
    families : str or sequence, optional
        Of ``verify.sweep.FAMILIES`` (default: all six).
    N, seeds, rho : str or sequence
        Comma-separated or lists; seeds apply to ``random`` and ``nospan``.
    delta : str, optional
        Protocol 2's delta, a number or ``auto``; default 0.0004 (the paper's) on the paper's
        model, ``auto`` on another.
    model : str
        A built-in model or a model file (each task loads it).
    claims : str, optional
        Globs on claim ids (default ``verify.sweep.DEFAULT_CLAIMS``).
    workers : int
        Local worker processes (1: this process).
    scheduler : str, optional
        A Dask distributed scheduler address; the tasks run on that cluster.
    out : path, optional
        Also write sweep.md, sweep.json and the figures there.

    Returns
    -------
    SweepResult
    """
    from verify import sweep as _sweep
    from verify.claims.workspace import parse_delta

    families = _sweep.FAMILIES if families is None else families
    rhos = _rho_list(rho)
    if not rhos:
        raise InputError("rho", "expected at least one rho")
    agents = load_model(model)  # refused here, once, rather than in every task
    if delta is None:
        from verify.systems.model import is_builtin

        delta = str(PAPER_DELTA) if is_builtin(agents, "paper") else "auto"
    delta_text = str(delta).strip()
    parse_delta(delta_text)
    patterns = ",".join(_claim_patterns(claims if claims is not None else
                                        _sweep.DEFAULT_CLAIMS))
    if not isinstance(workers, int) or workers < 1:
        raise InputError("--workers", f"expected an integer >= 1, got {workers!r}")
    from verify.report import check_output_path

    if str(db).strip() == "-":
        raise InputError("--db", "expected a file path ('-' cannot hold the checkpoint)")
    check_output_path(db, "--db")
    _sweep.check_db(db)
    if out is not None:
        from verify.report.report_folder import check_report_dir

        check_report_dir(out)
    tasks = _sweep.plan(families, N, seeds, rhos, delta_text, model, patterns)
    counts = _sweep.run_sweep(tasks, db, workers=workers, scheduler=scheduler, quiet=quiet)
    store = _sweep.SweepStore(db)
    try:
        keys = [t.key for t in tasks]
        rows, done = store.rows(keys), store.tasks(keys)
    finally:
        store.close()
    if out is not None:
        from verify.report.sweep_report import write_sweep_dir

        write_sweep_dir(out, rows, done, patterns)
    return SweepResult(rows, done, counts, str(db), patterns)
