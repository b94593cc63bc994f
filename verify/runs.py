"""The selection and the run: what ``verify run`` does, as functions returning result objects.

:func:`selection` turns what a user gives (a model name, file, AgentModel or python-control
StateSpace; graphs as names, families, files, Graph objects or networkx graphs; rho, delta,
claim patterns, seed) into a checked :class:`~verify.claims.workspace.Selection`, and
:func:`run` runs the claims on it (a :class:`RunResult`). :mod:`verify.api` exposes these with
the other commands' functions; the sweep (:mod:`verify.sweep`) builds on them too.
"""

import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import proofs  # noqa: F401 -- the paper's claims register with verify.claims
from verify import claims as _claims
from verify.core import progress
from verify.core.threads import with_limited_blas
from verify.core.errors import InputError, api_names
from verify.claims.workspace import Selection, Workspace, default_cases

__all__ = ["load_model", "load_graph", "distinct_graphs", "selection", "run", "RunResult",
           "DEFAULT_GRAPHS"]


# ----------------------------------------------------------------------------- inputs

#: The graphs of the default selection: the paper's two cases.
DEFAULT_GRAPHS = ("paper-N3", "paper-N20")

@api_names
def load_model(spec="paper", m=None):
    """An agent model from a name, a file, an AgentModel or a python-control StateSpace.

    Parameters
    ----------
    spec : str, path-like, AgentModel, control.StateSpace, dict or tuple
        For a StateSpace ``(A, [B E], C, 0)``: ``m`` says how many of its inputs are the
        control u (the rest are the disturbances w); without ``m`` every input is u and the
        disturbance enters where the control does (E = B, as in the paper's example). A dict
        has the keys of a model file (``A``, ``B``, ``C`` optional, ``E``, ``name``
        optional; numpy arrays or nested lists); a tuple is ``(A, B, C, E)`` (C may be
        None: C = I).
    m : int, optional
        Only for a StateSpace.

    Returns
    -------
    AgentModel

    Raises
    ------
    InputError
    """
    from verify.systems.model import AgentModel
    from verify.systems.model_io import load_model as _load

    if isinstance(spec, AgentModel):
        return spec
    if type(spec).__name__ == "StateSpace" and "control" in type(spec).__module__:
        return AgentModel.from_statespace(spec, m)
    if m is not None:
        raise InputError("m", "only for a control.StateSpace model")
    if isinstance(spec, dict):
        return AgentModel.from_dict(spec)
    if isinstance(spec, tuple):
        if len(spec) != 4:
            raise InputError("model", f"expected a tuple (A, B, C, E), got {len(spec)} "
                             "item(s)")
        return AgentModel.from_matrices(*spec, name="custom")
    return _load(spec)


@api_names
def load_graph(spec):
    """A graph from a name or family (``paper-N3``, ``ring:5``), a file, a Graph or a
    networkx graph (a DiGraph edge (j, i) means a_ij).

    Raises
    ------
    InputError
    """
    from verify.systems.graph import Graph
    from verify.systems.graph_io import load_graph as _load

    if isinstance(spec, Graph):
        return spec
    if type(spec).__module__.startswith("networkx"):
        return Graph.from_networkx(spec)
    return _load(spec)


def _rho_list(rho):
    from verify.claims.workspace import parse_rho_list

    if rho is None:
        return None
    if isinstance(rho, str):
        return parse_rho_list(rho)
    values = [rho] if isinstance(rho, (int, float)) else list(rho)
    return parse_rho_list(",".join(repr(float(v)) if _is_number(v) else str(v) for v in values))


def _is_number(v):
    try:
        float(v)
    except (TypeError, ValueError):
        return False
    return not isinstance(v, bool)


def _delta(delta):
    from verify.claims.workspace import parse_delta

    if delta is None or isinstance(delta, str):
        return parse_delta(delta)
    if isinstance(delta, bool) or not _is_number(delta):
        raise InputError("delta", f"expected a number > 0 or 'auto', got {delta!r}")
    return parse_delta(repr(float(delta)))


def _claim_patterns(claims):
    if claims is None:
        return []
    patterns = [p.strip() for p in (claims.split(",") if isinstance(claims, str) else claims)
                if str(p).strip()]
    if not patterns:
        raise InputError("claims", "expected at least one pattern (or None for every claim)")
    unknown = _claims.unknown_patterns(patterns)
    if unknown:
        raise InputError("claims", f"no claim id matches {unknown[0]!r} (see 'verify list')")
    return patterns


def _seed(seed):
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError("seed", f"expected an integer >= 0, got {seed!r}")
    return int(seed)


def distinct_graphs(graphs, specs):
    """Refuse the same graph (same content, :attr:`Graph.key`) given twice; give graphs
    that differ in content but share a name distinct names (the later ones ``NAME#2``,
    ``NAME#3``, ...)."""
    first, names, out = {}, set(), []
    for graph, spec in zip(graphs, specs):
        if graph.key in first:
            raise InputError("--graph", f"the same graph was given twice: {first[graph.key]!r} "
                             f"and {spec!r} have the same N and weighted edges (give each "
                             "graph once)")
        first[graph.key] = spec
        name, k = graph.name, 1
        while name in names:
            k += 1
            name = f"{graph.name}#{k}"
        names.add(name)
        out.append(graph if name == graph.name else graph.renamed(name))
    return out



@api_names
def selection(model="paper", graphs=None, rho=None, delta=None, claims=None, seed=0):
    """The selection a command runs on (the shared flags of the command line).

    Parameters
    ----------
    model : see :func:`load_model`
    graphs : list, optional
        Each as :func:`load_graph` takes it (default: the paper's ``paper-N3`` and
        ``paper-N20``). The same graph twice is refused; different graphs with one name are
        renamed ``g#2``, ...
    rho : sequence of float or str, optional
        Default: the paper's 4, 6, 10 and the sweep 1..1e4.
    delta : float or "auto", optional
        Default: 0.0004 at the paper's rho on the paper's model, auto elsewhere (another
        model's paper rho included); ``auto`` = delta_max(rho) / 2.
    claims : str or list of str, optional
        Globs on claim ids (``"thm1.*"``); default every claim.
    seed : int
        Seed of every random draw.

    Returns
    -------
    Selection
    """
    if graphs is None:  # the paper's graphs by name, never a same-named file
        from verify.systems.graph_families import builtin_graph

        specs = list(DEFAULT_GRAPHS)
        graphs = [builtin_graph(g) for g in specs]
    else:
        from verify.systems.graph import Graph

        single = isinstance(graphs, (str, Path, Graph)) or type(graphs).__module__.startswith(
            "networkx")
        graphs = [graphs] if single else list(graphs)
        specs = [str(g) if isinstance(g, (str, Path)) else getattr(g, "name", "graph")
                 for g in graphs]
    if not graphs:
        raise InputError("graphs", "expected at least one graph")
    from verify.systems.model import is_builtin

    loaded = distinct_graphs([_graph_of_list(g) for g in graphs], specs)
    agents = load_model(model)
    cases = default_cases(_rho_list(rho), _delta(delta), paper_model=is_builtin(agents, "paper"))
    return Selection(agents, loaded, cases, _claim_patterns(claims), _seed(seed))


def _graph_of_list(spec):
    """:func:`load_graph` on one item of ``graphs``: an error names that parameter."""
    try:
        return load_graph(spec)
    except InputError as exc:
        if exc.field == "graph":
            raise InputError("graphs", exc.expected) from None
        if str(exc.field).startswith("networkx"):  # "networkx edge (1, 2)": where, in graphs
            raise InputError("graphs", f"{exc.field}: {exc.expected}") from None
        raise


#: The keywords of :func:`selection`, which run, compute_norms and design_for_target take.
SELECTION_KEYWORDS = ("model", "graphs", "rho", "delta", "claims", "seed")


def _as_selection(sel, kwargs):
    unknown = [k for k in kwargs if k not in SELECTION_KEYWORDS]
    if unknown:
        import difflib

        near = difflib.get_close_matches(unknown[0], SELECTION_KEYWORDS, n=1)
        raise TypeError(f"unexpected keyword argument {unknown[0]!r}"
                        + (f" (did you mean {near[0]!r}?)" if near else "")
                        + f"; the selection's keywords are {', '.join(SELECTION_KEYWORDS)}")
    if sel is None:
        return selection(**kwargs)
    if not isinstance(sel, Selection):
        raise InputError("selection", f"expected a Selection, got {type(sel).__name__}")
    if kwargs:
        raise InputError("selection", "give either a Selection or the selection keywords")
    return sel


# ----------------------------------------------------------------------------- run

@dataclass
class RunResult:
    """The outcome of :func:`run`: one :class:`~verify.claims.Result` per claim.

    ``run["thm1.bound_M"]`` is a claim's result; ``run.verdicts`` maps ids to verdicts;
    ``run.exit_code`` is what ``verify run`` would return; ``to_dict()`` is the
    ``verify.results/1`` document; in Jupyter the object shows the verdict table and the
    bound-versus-rho figures.
    """

    results: list
    selection: Selection
    workspace: object
    started: str
    seconds: float
    command: list = field(default_factory=list)
    _figures: list | None = field(default=None, repr=False)

    def explain(self, claim_id):
        """The whole account of one claim, as ``verify run --explain ID`` prints it."""
        from verify.report import explain

        return explain(self[claim_id])

    def __getitem__(self, claim_id):
        for r in self.results:
            if r.claim.id == claim_id:
                return r
        raise KeyError(claim_id)

    def __iter__(self):
        return iter(self.results)

    def __len__(self):
        return len(self.results)

    @property
    def verdicts(self):
        return {r.claim.id: r.verdict.value for r in self.results}

    @property
    def exit_code(self):
        return _claims.exit_code(self.results)

    def counts(self):
        from verify.report import verdict_counts

        return verdict_counts(self.results)

    def to_dict(self):
        """The ``verify.results/1`` document in plain Python types (``json.dumps`` takes it;
        non-finite numbers as the strings "inf", "-inf", "nan")."""
        from verify import report as _report

        return _report.jsonable(_report.results_document(self.results, self.selection,
                                                          self.command, started=self.started))

    def to_json(self):
        from verify.report import to_json

        return to_json(self.to_dict())

    def figures(self, outdir=None):
        """The bound-versus-rho figures of this run (made once, in ``outdir`` or a temporary
        folder)."""
        if self._figures is None:
            from verify.report import figures

            outdir = Path(outdir or tempfile.mkdtemp(prefix="verify-figures-"))
            self._figures = figures.bound_figures(self.to_dict(), outdir)
        return self._figures

    def table(self, verbose=False):
        """The verdict table as ``verify run`` prints it (rows, notes, counts, rigor)."""
        from verify import report as _report

        lines = [_report.table_header()]
        lines += [_report.format_row(r, verbose=verbose) for r in self.results]
        return "\n".join(lines + [self.table_tail(verbose)])

    def table_tail(self, verbose=False):
        """What follows the rows: the notes, the counts and the rigor line."""
        from verify import report as _report

        lines = list(_report.table_notes(self.results, verbose=verbose))
        lines += ["", f"{len(self.results)} claims: {_report.verdict_counts(self.results)} "
                      f"({self.seconds:.1f} s)", _report.rigor_counts(self.results)]
        from verify.report.report_doc import hypothesis_failed

        failed = [r.claim.id for r in self.results
                  if hypothesis_failed(r.claim.id, r.verdict.value)]
        if failed:
            lines.append(f"hypotheses that fail for this input: {', '.join(failed)}; the "
                         "theorems' claims built on them are not applicable (--explain ID: "
                         "which part of the data fails)")
        return "\n".join(lines)

    def __str__(self):
        return self.table()

    def __repr__(self):
        return (f"<RunResult {len(self.results)} claims: {self.counts()}; exit code "
                f"{self.exit_code}>")

    def _repr_html_(self):
        from verify.report import report_doc
        from verify.report import report_html

        content = report_doc.ReportContent(self.to_dict(), self.figures())
        figs = "".join(report_html._figure_html(f) for f in content.figures)
        return (f"<div><p><b>{report_doc.summary_line(content)}</b> (exit code "
                f"{self.exit_code})</p>{report_html.verdict_table_html(content, link=False)}"
                f"{figs}</div>")


@api_names
@with_limited_blas
def run(sel=None, *, on_result=None, quiet=True, command=None, **kwargs):
    """Run the claims of a selection.

    Parameters
    ----------
    sel : Selection, optional
        From :func:`selection`; or give its keywords here (``model=``, ``graphs=``, ``rho=``,
        ``delta=``, ``claims=``, ``seed=``).
    on_result : callable, optional
        Called with each Result as it is decided.
    quiet : bool
        No progress bar (the default in the Python interface; the command line shows one on
        a terminal).

    Returns
    -------
    RunResult
    """
    from verify.report import _now

    sel = _as_selection(sel, kwargs)
    selected = _claims.select(sel.claim_patterns)
    ws = Workspace(sel)
    started, t0 = _now(), time.time()
    with progress.bar(len(selected), "claims", show=None if not quiet else False,
                      unit="claim") as b:
        if selected:
            b.advance(selected[0].id, 0)

        decided = []

        def done(result):
            decided.append(result)
            nxt = selected[len(decided)].id if len(decided) < len(selected) else "done"
            b.advance(nxt)
            if on_result:
                on_result(result)

        results = _claims.run_claims(selected, ws, on_result=done)
    return RunResult(results, sel, ws, started, time.time() - t0,
                     list(command) if command else ["verify.run"])
