"""``verify reproduce --baseline FILE``: re-run what a results document recorded and compare.

A baseline is a ``verify.results/1`` document (``verify run --json FILE``). Its ``inputs``
(model matrices, graphs with their edges, the cases rho/delta/origin, the claim patterns
``inputs.claims`` and ``inputs.seed``; a baseline without the last two means every claim
and seed 0) are rebuilt into a :class:`~verify.claims.workspace.Selection` and run again, and the
new document is compared with the baseline by :func:`verify.report.reproduce_compare.compare`
(its docstring says what is compared and within which tolerance).

Exit codes of :func:`main`: 0 the run reproduces the baseline, 1 it differs (one line per
difference), 2 bad input (one line ``error: ...``).
"""

import json
import math
import os
import sys
from collections.abc import Mapping
from pathlib import Path

import proofs  # noqa: F401 -- the paper's claims register with verify.claims
from verify.core.errors import InputError, VerifyError
from verify.report import one_line, shown_path
from verify.report.reproduce_compare import (ABSOLUTE_FLOOR, DEFAULT_TOLERANCE, RELATIVE_FLOOR,
                                             REPRODUCE_KEY, SCHEMA, SIDES, Difference, Tolerance,
                                             _number, claim_tolerance, compare, margin_tolerance,
                                             provenance_notes, tolerance_slack,
                                             with_reproduce_tolerance)

__all__ = ["RELATIVE_FLOOR", "ABSOLUTE_FLOOR", "REPRODUCE_KEY", "DEFAULT_TOLERANCE", "SCHEMA",
           "SIDES", "Difference", "Tolerance", "with_reproduce_tolerance", "claim_tolerance",
           "margin_tolerance", "tolerance_slack", "load_baseline", "check_document",
           "shipped_baseline", "SHIPPED",
           "selection_from_inputs", "rerun", "compare", "provenance_notes", "reproduce", "main"]

_CASE_ORIGINS = ("paper", "sweep", "user")




# ----------------------------------------------------------------------------- inputs

#: The baselines shipped with the toolkit, by name (tests/baselines/NAME.json in the source,
#: installed as the package data ``verify.baselines``).
SHIPPED = ("ci", "paper-default")


def shipped_baseline(name):
    """The path of a shipped baseline: the installed package data, or, in a source checkout
    installed in editable mode (where ``verify.baselines`` is not importable), the file in
    tests/baselines/ beside the package."""
    from importlib import resources

    try:
        found = resources.files("verify.baselines") / f"{name}.json"
        if found.is_file():
            return Path(str(found))
    except (ModuleNotFoundError, TypeError):
        pass
    return Path(__file__).resolve().parents[2] / "tests" / "baselines" / f"{name}.json"


def load_baseline(path):
    """Read and check a baseline results document.

    Parameters
    ----------
    path : str or os.PathLike
        A ``verify.results/1`` JSON file.

    Returns
    -------
    dict

    Raises
    ------
    InputError
        ``--baseline`` (cannot be read, not JSON, not an object), ``schema`` (not
        ``verify.results/1``), ``inputs`` / ``claims`` (missing or malformed).
    """
    text = os.fspath(path) if isinstance(path, os.PathLike) else str(path)
    p = Path(text)
    try:
        if not p.exists() and text in SHIPPED:
            p = shipped_baseline(text)
        regular, folder = p.is_file(), p.is_dir()
    except OSError as exc:  # a name too long for the file system, a loop of links
        raise InputError("--baseline", f"cannot read {shown_path(text)!r}: "
                         f"{exc.strerror or exc}") from None
    if not regular:
        what = "a directory" if folder else "no such file"
        raise InputError("--baseline", f"expected a results.json file or a shipped baseline's "
                         f"name ({', '.join(SHIPPED)}), got {text!r} ({what})")
    try:
        raw = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError("--baseline", f"cannot read {text!r}: "
                         f"{getattr(exc, 'strerror', None) or exc}") from None
    try:
        doc = json.loads(raw)
    except json.JSONDecodeError as exc:
        raise InputError("--baseline", f"{text!r} is not JSON: {exc.msg} at line "
                         f"{exc.lineno} column {exc.colno}") from None
    check_document(doc)
    return doc


def check_document(doc):
    """Refuse a document that is not a ``verify.results/1`` with inputs and claims.

    Raises
    ------
    InputError
        Naming the first malformed field.
    """
    if not isinstance(doc, Mapping):
        raise InputError("--baseline", f"expected a JSON object, got {type(doc).__name__}")
    if doc.get("schema") != SCHEMA:
        raise InputError("schema", f"expected {SCHEMA!r}, got {doc.get('schema')!r}")
    if not isinstance(doc.get("inputs"), Mapping):
        raise InputError("inputs", f"expected an object, got {_brief(doc.get('inputs'))}")
    claims_ = doc.get("claims")
    if not isinstance(claims_, list):
        raise InputError("claims", f"expected a list, got {_brief(claims_)}")
    seen = set()
    for i, c in enumerate(claims_):
        where = f"claims[{i}]"
        if not isinstance(c, Mapping):
            raise InputError(where, f"expected an object, got {_brief(c)}")
        if not isinstance(c.get("id"), str) or not c["id"]:
            raise InputError(f"{where}.id", f"expected a claim id, got {_brief(c.get('id'))}")
        if c["id"] in seen:
            raise InputError(f"{where}.id", f"claim {c['id']!r} appears twice")
        seen.add(c["id"])
        if not isinstance(c.get("verdict"), str):
            raise InputError(f"{where}.verdict", f"expected a verdict, got "
                             f"{_brief(c.get('verdict'))}")
        cases = c.get("cases", [])
        if not isinstance(cases, list) or not all(isinstance(x, Mapping) for x in cases):
            raise InputError(f"{where}.cases", "expected a list of objects")
        witness = c.get("witness")
        if witness is not None and not isinstance(witness, Mapping):
            raise InputError(f"{where}.witness", f"expected an object or null, got "
                             f"{_brief(witness)}")
        claim_tolerance(c, where)


def _brief(v):
    text = json.dumps(v) if not isinstance(v, str) else repr(v)
    return text if len(text) <= 40 else text[:37] + "..."


def selection_from_inputs(inputs):
    """The :class:`~verify.claims.workspace.Selection` a results document's ``inputs`` describe.

    Parameters
    ----------
    inputs : Mapping
        ``model`` (``{name, A, B, C, E}``), ``graphs`` (``[{name, N, edges}]``), ``cases``
        (``[{rho, delta, origin}]``; without it every ``rho`` at the single ``delta``),
        optionally ``claims`` (glob patterns; absent: every claim) and ``seed`` (absent: 0).

    Returns
    -------
    Selection

    Raises
    ------
    InputError
        ``inputs.<field>``: missing, or not what ``verify run`` would accept.
    """
    from verify.claims.workspace import Selection

    if not isinstance(inputs, Mapping):
        raise InputError("inputs", f"expected an object, got {_brief(inputs)}")
    model = _model_from(inputs)
    graphs = _graphs_from(inputs)
    cases = _cases_from(inputs)
    patterns = _patterns_from(inputs)
    seed = inputs.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError("inputs.seed", f"expected an integer >= 0, got {_brief(seed)}")
    return Selection(model, graphs, cases, patterns, seed)


def _model_from(inputs):
    from verify.systems.model import AgentModel

    if "model" not in inputs:
        raise InputError("inputs.model", "missing (expected {name, A, B, C, E})")
    data = inputs["model"]
    if not isinstance(data, Mapping):
        raise InputError("inputs.model", f"expected an object {{name, A, B, C, E}}, got "
                         f"{_brief(data)}")
    try:
        return AgentModel.from_dict(data)
    except InputError as exc:
        field = exc.field if str(exc.field).startswith("model") else f"model.{exc.field}"
        raise InputError(f"inputs.{field}", exc.expected) from None


def _graphs_from(inputs):
    from verify.systems.graph import Graph

    data = inputs.get("graphs")
    if not isinstance(data, list) or not data:
        raise InputError("inputs.graphs", f"expected a non-empty list of {{name, N, edges}}, "
                         f"got {_brief(data)}")
    graphs, names, keys = [], set(), set()
    for i, g in enumerate(data):
        try:
            graph = Graph.from_dict(g)
        except InputError as exc:
            raise InputError(f"inputs.graphs[{i}].{exc.field}", exc.expected) from None
        if graph.name in names or graph.key in keys:
            raise InputError(f"inputs.graphs[{i}]", f"graph {graph.name!r} given twice")
        names.add(graph.name)
        keys.add(graph.key)
        graphs.append(graph)
    return graphs


def _positive(v, field):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
            or v <= 0:
        raise InputError(field, f"expected a finite number > 0, got {_brief(v)}")
    return float(v)


def _delta(v, field):
    return "auto" if v == "auto" else _positive(v, field)


def _cases_from(inputs):
    from verify.claims.workspace import CaseSpec

    if "cases" not in inputs:
        rhos, delta = inputs.get("rho"), inputs.get("delta")
        if not isinstance(rhos, list) or not rhos:
            raise InputError("inputs.rho", f"expected a non-empty list, got {_brief(rhos)}")
        if isinstance(delta, list):
            raise InputError("inputs.cases", "missing (needed when inputs.delta lists "
                             "several values)")
        d = _delta(delta, "inputs.delta")
        return [CaseSpec(_positive(r, f"inputs.rho[{i}]"), d, "user")
                for i, r in enumerate(rhos)]
    data = inputs["cases"]
    if not isinstance(data, list) or not data:
        raise InputError("inputs.cases", f"expected a non-empty list of {{rho, delta, origin}}, "
                         f"got {_brief(data)}")
    cases = []
    for i, c in enumerate(data):
        field = f"inputs.cases[{i}]"
        if not isinstance(c, Mapping) or "rho" not in c or "delta" not in c:
            raise InputError(field, f"expected {{rho, delta, origin}}, got {_brief(c)}")
        origin = c.get("origin", "user")
        if origin not in _CASE_ORIGINS:
            raise InputError(f"{field}.origin", f"expected one of {', '.join(_CASE_ORIGINS)}, "
                             f"got {_brief(origin)}")
        cases.append(CaseSpec(_positive(c["rho"], f"{field}.rho"),
                              _delta(c["delta"], f"{field}.delta"), origin))
    rhos = inputs.get("rho")
    if rhos is not None and (not isinstance(rhos, list) or sorted(
            {_number(r) for r in rhos if _number(r) is not None}) != sorted(
            {c.rho for c in cases})):
        raise InputError("inputs.rho", "does not match the rho of inputs.cases")
    return cases


def _patterns_from(inputs):
    from verify import claims

    patterns = inputs.get("claims", [])
    if not isinstance(patterns, list) or not all(isinstance(p, str) and p for p in patterns):
        raise InputError("inputs.claims", f"expected a list of claim-id patterns, got "
                         f"{_brief(patterns)}")
    unknown = claims.unknown_patterns(patterns)
    if unknown:
        raise InputError("inputs.claims", f"no claim id matches {unknown[0]!r} (see "
                         "'verify list')")
    return list(patterns)


# ----------------------------------------------------------------------------- re-run

def rerun(selection, command=("verify", "reproduce"), on_result=None):
    """Run the selection's claims and return the new results document (JSON-ready).

    Parameters
    ----------
    selection : Selection
    command : sequence of str
        Recorded in the new document's provenance.
    on_result : callable, optional
        Called with each Result as it completes (progress).

    Returns
    -------
    dict
        ``verify.results/1``, as :func:`verify.report.to_json` would write it.
    """
    from verify import claims, report
    from verify.claims.workspace import Workspace

    selected = claims.select(selection.claim_patterns)
    results = claims.run_claims(selected, Workspace(selection), on_result=on_result)
    doc = report.results_document(results, selection, list(command))
    return json.loads(report.to_json(doc))


def reproduce(baseline, on_result=None):
    """Re-run a baseline and compare.

    Parameters
    ----------
    baseline : str, os.PathLike or Mapping
        A results file, or a document already parsed (checked the same way).
    on_result : callable, optional
        Progress callback, see :func:`rerun`.

    Returns
    -------
    (new_document, differences, notes)
        The new document, the list of :class:`Difference` and the provenance notes.

    Raises
    ------
    InputError
        The baseline is unreadable or malformed (field named).
    """
    if isinstance(baseline, Mapping):
        check_document(baseline)
        doc, name = baseline, "<document>"
    else:
        doc, name = load_baseline(baseline), os.fspath(baseline)
    selection = selection_from_inputs(doc["inputs"])
    new = rerun(selection, ("verify", "reproduce", "--baseline", str(name)), on_result)
    return new, compare(doc, new), provenance_notes(doc, new)


def main(baseline_path, out=None, err=None, quiet=False, new_json=None):
    """``verify reproduce --baseline FILE``.

    Parameters
    ----------
    baseline_path : str or os.PathLike
        The baseline results document.
    out, err : text streams, optional
        Differences, notes and the summary go to ``out``; ``error: ...`` and progress to
        ``err`` (default: standard output / error).
    quiet : bool
        Print only the differences (no progress, notes or summary).
    new_json : str or os.PathLike, optional
        Also write the new run's results document there (``-``: standard output).

    Returns
    -------
    int
        0 the run reproduces the baseline, 1 it differs, 2 bad input (one line
        ``error: <field>: ...`` on ``err``).
    """
    from verify import report

    out = out or sys.stdout
    err = err or sys.stderr

    def progress(result):
        if not quiet:
            err.write(f"re-ran {result.claim.id}: {result.verdict.value}\n")
            err.flush()

    try:
        if new_json is not None:
            report.check_output_path(new_json, "--json")
        new, diffs, notes = reproduce(baseline_path, on_result=progress)
    except VerifyError as exc:
        err.write(f"error: {one_line(exc)}\n")
        return 2
    if new_json is not None:
        report.write_atomic(new_json, report.to_json(new))
    if not quiet:
        for note in notes:
            out.write(note + "\n")
    for d in diffs:
        out.write(str(d) + "\n")
    if not quiet:
        n = len(new.get("claims", []))
        verdict = "reproduces the baseline" if not diffs else f"{len(diffs)} difference(s)"
        out.write(f"reproduce: {n} claims re-run: {verdict}\n")
    return 1 if diffs else 0
