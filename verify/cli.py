"""The ``verify`` command.

Exit codes: run -- 0 every claim holds (not_applicable ignored), 1 at least one violated,
3 none violated but at least one inconclusive, 4 the toolkit itself failed (a claim
reported ``internal error: ...``, or an unexpected exception outside the claims, printed as
one line ``error: internal error: <Type>: <message>``); 2 bad input or usage, as one line
``error: ...`` on standard error and no traceback. Output paths are checked before any
work.
"""

import argparse
import sys
import time

import verify
from verify import claims, report
from verify.errors import InputError, VerifyError
from verify.workspace import (Selection, Workspace, default_cases, parse_delta,
                              parse_rho_list)


class _Parser(argparse.ArgumentParser):
    """argparse that reports usage errors as one line and exit code 2."""

    def error(self, message):
        raise InputError("usage", message)


class _VersionRequested(Exception):
    """``--version`` was given: print the version and exit 0."""


class _Version(argparse.Action):
    def __init__(self, option_strings, dest, **kwargs):
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        raise _VersionRequested()


EXIT_INTERNAL = 4


def _selection_flags(p):
    p.add_argument("--model", default="paper", help="built-in name or file (default: paper)")
    p.add_argument("--graph", action="append", help="built-in name, family or file "
                   "(repeatable; default: paper-N3 and paper-N20)")
    p.add_argument("--rho", help="comma-separated rho values (default: the paper's 4,6,10 "
                   "and a sweep 1..1e4); claims 'for every rho >= 1' also search beyond "
                   "(marked * in the table)")
    p.add_argument("--delta", help="a number or 'auto' (default: 0.0004 for the paper's rho, "
                   "auto otherwise)")
    p.add_argument("--claims", help="comma-separated globs on claim ids, e.g. 'thm1.*,cond.*'")


def build_parser():
    parser = _Parser(prog="verify", description="Verify the claims of the scale-free H2 "
                     "almost synchronization paper by computation.")
    parser.add_argument("--version", action=_Version, help="print the version and exit")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    run = sub.add_parser("run", help="run the claims and print a verdict table")
    _selection_flags(run)
    run.add_argument("--json", metavar="PATH", help="write verify.results/1 ('-': stdout)")
    run.add_argument("--explain", metavar="ID", action="append",
                     help="after the table, everything about claim ID: full reason, "
                     "coverage, method, margin, witness, statement, uses (repeatable or "
                     "comma-separated; globs allowed)")
    run.add_argument("-v", "--verbose", action="store_true",
                     help="print the reasons in full (wrapped) instead of cutting them")
    sub.add_parser("list", help="every claim id with its reference, statement and uses")
    nrm = sub.add_parser("norms", help="the norms themselves, as verify.norms/1 records")
    _selection_flags(nrm)
    nrm.add_argument("--protocol", choices=["full", "partial"], action="append",
                     help="full or partial (repeatable; default: both)")
    nrm.add_argument("--json", metavar="PATH", help="write the records ('-': stdout)")
    return parser


def selection_from(args):
    """A Selection from the shared flags (raises InputError on bad input)."""
    from verify.graph import builtin_graph, load_graph
    from verify.model import load_model

    model = load_model(args.model)
    specs = list(args.graph) if args.graph else ["paper-N3", "paper-N20"]
    graphs = distinct_graphs([load_graph(g) if args.graph else builtin_graph(g)
                              for g in specs], specs)
    rhos = parse_rho_list(args.rho) if args.rho is not None else None
    delta = parse_delta(args.delta)
    patterns = []
    if args.claims is not None:
        patterns = [p.strip() for p in args.claims.split(",") if p.strip()]
        if not patterns:
            raise InputError("--claims", "expected at least one pattern, got "
                             f"{args.claims!r} (omit --claims to run every claim)")
        unknown = claims.unknown_patterns(patterns)
        if unknown:
            raise InputError("--claims", f"no claim id matches {unknown[0]!r} "
                             "(see 'verify list')")
    return Selection(model, graphs, default_cases(rhos, delta), patterns)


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


def explain_patterns(args):
    """The claim ids (or globs) of --explain, split on commas; [] when not given."""
    if not args.explain:
        return []
    patterns = [p.strip() for item in args.explain for p in item.split(",") if p.strip()]
    if not patterns:
        raise InputError("--explain", "expected at least one claim id")
    return patterns


def _check_explain(patterns, selected):
    ids = [c.id for c in selected]
    for p in patterns:
        if not any(claims.matches(cid, p) for cid in ids):
            unknown = claims.unknown_patterns([p])
            raise InputError("--explain", f"no claim id matches {p!r} (see 'verify list')"
                             if unknown else f"{p!r} is not in the selection (add it to "
                             "--claims)")


def cmd_list(args, out):
    for c in claims.select(None):
        uses = ", ".join(c.uses) if c.uses else "-"
        out.write(f"{c.id}\n    ref:       {c.ref}\n    statement: {c.statement}\n"
                  f"    uses:      {uses}\n")
    return 0


def cmd_run(args, out):
    if args.json is not None:
        report.check_output_path(args.json, "--json")
    explain = explain_patterns(args)
    selection = selection_from(args)
    selected = claims.select(selection.claim_patterns)
    _check_explain(explain, selected)
    ws = Workspace(selection)
    started = report._now()
    table = sys.stderr if args.json == "-" else out
    table.write(report.table_header() + "\n")
    t0 = time.time()
    results = claims.run_claims(
        selected, ws, on_result=lambda r: (
            table.write(report.format_row(r, verbose=args.verbose) + "\n"), table.flush()))
    for note in report.table_notes(results, verbose=args.verbose):
        table.write(note + "\n")
    table.write(f"\n{len(results)} claims: {report.verdict_counts(results)} "
                f"({time.time() - t0:.1f} s)\n")
    for r in results:
        if any(claims.matches(r.claim.id, p) for p in explain):
            table.write("\n" + report.explain(r) + "\n")
    if args.json:
        doc = report.results_document(results, selection, ["verify"] + sys.argv[1:],
                                      started=started)
        report.write_atomic(args.json, report.to_json(doc))
    return claims.exit_code(results)


def cmd_norms(args, out):
    from verify.records import SCHEMA, norms_record

    if args.claims and args.claims.strip(" ,"):
        # accepted by the shared selection flags, but norms select no claims: say so
        raise InputError("--claims", "not used by 'verify norms' (it computes the norms of "
                         "the selection; pick claims with 'verify run --claims')")
    if args.json is not None:
        report.check_output_path(args.json, "--json")
    selection = selection_from(args)
    ws = Workspace(selection)
    protocols = args.protocol or ["full", "partial"]
    records = []
    for protocol in protocols:
        specs = selection.cases if protocol == "partial" else selection.rho_cases()
        for graph in selection.graphs:
            for spec in specs:
                records.append(norms_record(ws, protocol, graph, spec))
    if args.json:
        doc = {"schema": SCHEMA, "provenance": report.provenance(["verify"] + sys.argv[1:]),
               "inputs": selection.inputs_dict(), "records": records}
        report.write_atomic(args.json, report.to_json(doc))
        if args.json == "-":
            return 0
    out.write(f"{'protocol':<8} {'graph':<12} {'rho':>8} {'delta':>10} {'h2_xbar':>12} "
              f"{'h2_pair_max':>12} {'pair':>8}  status\n")
    for r in records:
        delta = f"{r['delta']:.4g}" if r.get("delta") else "-"
        h2 = f"{r['h2_xbar']:.6g}" if "h2_xbar" in r else "-"
        pm = f"{r['h2_pairwise_max']:.6g}" if "h2_pairwise_max" in r else "-"
        pair = ",".join(map(str, r.get("h2_pairwise_argmax", []))) or "-"
        status = r["status"] + (f": {r['reason']}" if "reason" in r else "")
        out.write(f"{r['protocol']:<8} {r['graph']:<12} {r['rho']:>8g} {delta:>10} {h2:>12} "
                  f"{pm:>12} {pair:>8}  {status}\n")
    return 0


COMMANDS = {"run": cmd_run, "list": cmd_list, "norms": cmd_norms}


def _one_line(text):
    return " ".join(str(text).split())


def main(argv=None, out=None):
    """Run the command line; returns the exit code (never raises, but for
    KeyboardInterrupt and SystemExit)."""
    out = out or sys.stdout
    try:
        try:
            args = build_parser().parse_args(argv)
        except _VersionRequested:
            out.write(f"verify {verify.__version__}\n")
            return 0
        return COMMANDS[args.command](args, out)
    except InputError as exc:
        sys.stderr.write(f"error: {_one_line(exc)}\n")
        return 2
    except VerifyError as exc:
        sys.stderr.write(f"error: {_one_line(exc)}\n")
        return 2
    except BrokenPipeError:
        return 0
    except Exception as exc:  # a bug of the toolkit outside the claims: say so, exit 4
        sys.stderr.write(f"error: internal error: {type(exc).__name__}: {_one_line(exc)}\n")
        return EXIT_INTERNAL


if __name__ == "__main__":
    raise SystemExit(main())
