"""The ``verify`` command.

Exit codes: run -- 0 every claim holds (not_applicable ignored), 1 at least one violated,
3 none violated but at least one inconclusive, 4 the toolkit itself failed (a claim
reported ``internal error: ...``, or an unexpected exception outside the claims, printed as
one line ``error: internal error: <Type>: <message>``); 2 bad input or usage, as one line
``error: ...`` on standard error and no traceback. report -- as run. reproduce -- 0 the
re-run matches the baseline, 1 it differs, 2 bad input. design -- 0 done (the table says
where a target is not met), 2 bad input. sweep -- 0 completed (the verdicts are in its
rows), 2 bad input, 4 a task failed inside the toolkit (named in the output; the other tasks
are recorded). simulate, export -- 0 written (simulate names the graphs it skips), 2 bad
input. Output paths are checked before any work. Ctrl-C: one line ``interrupted``,
exit 130, nothing half-written, in every command.

Every command is a thin layer over :mod:`verify.api`.
"""

import argparse
import sys
from pathlib import Path

import proofs  # noqa: F401 -- the paper's claims register with verify.claims

from verify.core.version import __version__
from verify import claims, report
from verify.core.errors import FLAG_OF_PARAMETER, InputError, VerifyError
from verify.report import one_line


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
    p.add_argument("--seed", default="0", help="seed of every random draw (Monte Carlo, "
                   "initial states; default 0)")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="no progress bar (there is none anyway off a terminal or in CI)")


def build_parser():
    parser = _Parser(prog="verify", description="Verify the claims of the scale-free H2 "
                     "almost synchronization paper by computation.")
    parser.add_argument("--version", action=_Version, help="print the version and exit")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    parser.commands = sub.choices  # name -> its parser (errors name its flags)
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
    nrm.add_argument("--what", metavar="PARTS", help="comma-separated parts: h2, pairwise, "
                     "hinf, proof (default: h2,pairwise,proof, and hinf for N <= 30 where "
                     "the dense Hamiltonian method gives both of its bounds)")
    rep = sub.add_parser("report", help="run the claims and write a report folder "
                         "(results.json, report.md, report.html, claims.tex, figures/)")
    _selection_flags(rep)
    rep.add_argument("--out", metavar="DIR", required=True, help="the report folder: new, "
                     "empty, or an older report (replaced as a whole)")
    rep.add_argument("--gamma", default=",".join(f"{g:g}" for g in _report_gamma()),
                     help="targets G of the report's design table (comma separated; "
                     "default %(default)s; 'none' leaves it out)")
    rep.add_argument("-v", "--verbose", action="store_true",
                     help="print the reasons in full in the table")
    rpr = sub.add_parser("reproduce", help="re-run what a results.json recorded and compare "
                         "verdicts and values within the recorded tolerances")
    rpr.add_argument("--baseline", metavar="FILE", required=True,
                     help="a results.json (verify run --json, or a report's), or a shipped "
                     "baseline's name: ci, paper-default")
    rpr.add_argument("-q", "--quiet", action="store_true",
                     help="print only the differences")
    rpr.add_argument("--json", metavar="PATH", help="also write the new run's results "
                     "document ('-': stdout)")
    des = sub.add_parser("design", help="the smallest rho (and delta) with true H2 < G, "
                         "beside what the paper's bound prescribes")
    _selection_flags(des)
    des.add_argument("--gamma", metavar="G", required=True,
                     help="target H2 norm(s) G > 0 (comma separated)")
    des.add_argument("--protocol", choices=["full", "partial"], action="append",
                     help="full or partial (repeatable; default: both)")
    des.add_argument("--json", metavar="PATH", help="write the design results ('-': stdout)")
    sim = sub.add_parser("simulate", help="Protocol 2 simulated on your model and graphs "
                         "(the panels of the paper's Figures 2-3), written to a folder")
    _selection_flags(sim)
    sim.add_argument("--out", metavar="DIR", required=True, help="the folder: new, empty, or "
                     "one verify wrote before (replaced as a whole)")
    exp = sub.add_parser("export", help="one closed loop's matrices (A, B, C, D, signal "
                         "names) as .mat, .npz or .json, for MATLAB and other tools")
    exp.add_argument("--model", default="paper", help="built-in name or file (default: paper)")
    exp.add_argument("--graph", action="append", help="built-in name, family or file "
                     "(one; default: paper-N3)")
    exp.add_argument("--protocol", choices=["full", "partial"], default="full",
                     help="full (Protocol 1) or partial (Protocol 2; default: %(default)s)")
    exp.add_argument("--rho", default="4", help="one rho > 0 (default: %(default)s)")
    exp.add_argument("--delta", default="auto", help="Protocol 2's delta: a number or 'auto' "
                     "(delta_max(rho)/2; default: %(default)s)")
    exp.add_argument("--output", default="xbar", help="xbar (the stacked x_i - x_N), "
                     "pair:i,j (x_i - x_j) or agents (the N-agent network, x_1..x_N); "
                     "default: %(default)s")
    exp.add_argument("--out", metavar="FILE", required=True,
                     help="the file: .mat, .npz or .json")
    swp = sub.add_parser("sweep", help="the claims on graph families over N, seeds and rho, "
                         "checkpointed in SQLite (resumes where it stopped)")
    swp.add_argument("--db", metavar="FILE", required=True,
                     help="the SQLite checkpoint: new, or an earlier sweep's to resume")
    swp.add_argument("--families", default=",".join(sweep_families()),
                     help="comma-separated families (default: %(default)s)")
    swp.add_argument("--N", default="10,100", help="comma-separated numbers of agents "
                     "(default: %(default)s)")
    swp.add_argument("--seeds", default="1", help="comma-separated seed values of the random "
                     "and nospan families, e.g. 1,2,3 (default: %(default)s)")
    swp.add_argument("--rho", default="4,10", help="comma-separated rho (default: %(default)s)")
    swp.add_argument("--delta", help="Protocol 2's delta: a number or 'auto' (default: "
                     "0.0004, the paper's, on the paper's model, which admits Q_rho only up to "
                     "rho ~ 11: give auto for larger rho; auto on another model)")
    swp.add_argument("--model", default="paper", help="built-in name or file (default: paper)")
    swp.add_argument("--claims", default=None, help="comma-separated globs on claim ids "
                     "(default: the hypotheses and both synchronization claims)")
    where = swp.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=1, metavar="N",
                       help="local worker processes (default 1: in this process)")
    where.add_argument("--scheduler", metavar="ADDRESS", help="run the tasks on a Dask "
                       "distributed cluster at this scheduler address (tcp://host:8786)")
    swp.add_argument("--out", metavar="DIR", help="also write sweep.md, sweep.json and the "
                     "H2 figures into this folder (new, empty, or an older sweep's)")
    swp.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    return parser


def sweep_families():
    from verify.sweep import FAMILIES

    return FAMILIES


def _report_gamma():
    from verify.api import DEFAULT_REPORT_GAMMA

    return DEFAULT_REPORT_GAMMA



def selection_from(args):
    """A Selection from the shared flags (raises InputError on bad input)."""
    from verify import api

    try:
        seed = int(args.seed)
    except ValueError:
        raise InputError("--seed", f"expected an integer >= 0, got {args.seed!r}") from None
    # an error names the parameter (rho, graphs); main names the flag (_as_flag)
    return api.selection(model=args.model, graphs=args.graph, rho=args.rho, delta=args.delta,
                         claims=args.claims, seed=seed)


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
        out.write(f"{c.id}\n    ref:       {report.shown(c.ref)}\n    statement: "
                  f"{report.shown(c.statement)}\n    uses:      {uses}\n")
    return 0


def _print_table(run_selected, table, verbose, quiet):
    """Run the claims, printing a row as each is decided (above the progress bar)."""
    from verify.core import progress

    table.write(report.table_header() + "\n")
    run = run_selected(on_result=lambda r: progress.write(
        report.format_row(r, verbose=verbose) + "\n", table), quiet=quiet)
    # the rows are printed as decided; then RunResult.table's tail (str(run) is the whole)
    table.write(run.table_tail(verbose) + "\n")
    return run


def _command():
    return ["verify"] + sys.argv[1:]


def cmd_run(args, out):
    from verify import api

    if args.json is not None:
        report.check_output_path(args.json, "--json")
    explain = explain_patterns(args)
    selection = selection_from(args)
    _check_explain(explain, claims.select(selection.claim_patterns))
    table = sys.stderr if args.json == "-" else out
    run = _print_table(lambda **kw: api.run(selection, command=_command(), **kw), table,
                       args.verbose, args.quiet)
    for r in run.results:
        if any(claims.matches(r.claim.id, p) for p in explain):
            table.write("\n" + report.explain(r) + "\n")
    if args.json:
        report.write_atomic(args.json, run.to_json())
    return run.exit_code


def cmd_report(args, out):
    from verify import api
    from verify.report import report_folder

    report_folder.check_report_dir(args.out)
    gammas = [] if args.gamma.strip().lower() == "none" else api.parse_gammas(args.gamma)
    selection = selection_from(args)
    run = _print_table(lambda **kw: api.run(selection, command=_command(), **kw), out,
                       args.verbose, args.quiet)
    rep = api.make_report(run, out=args.out, gamma=gammas, quiet=args.quiet)
    out.write(f"\n{rep}\n")
    return rep.exit_code


def cmd_reproduce(args, out):
    from verify.report import reproduce

    return reproduce.main(args.baseline, out, sys.stderr, quiet=args.quiet,
                          new_json=args.json)


def cmd_design(args, out):
    from verify import api

    if args.json is not None:
        report.check_output_path(args.json, "--json")
    gammas = api.parse_gammas(args.gamma)
    _refuse_claims(args, "design", "it designs rho for the selection")
    selection = selection_from(args)
    result = api.design_for_target(gammas, selection,
                                   protocols=tuple(args.protocol or ("full", "partial")))
    if args.json:
        doc = result.to_dict()
        doc["provenance"] = report.provenance(_command(), selection.seed)
        report.write_atomic(args.json, report.to_json(doc))
        if args.json == "-":
            return 0
    out.write(result.table() + "\n")
    return 0


def _refuse_claims(args, command, what):
    """--claims is a shared selection flag, but some commands select no claims: say so rather
    than ignore it."""
    if args.claims and args.claims.strip(" ,"):
        raise InputError("--claims", f"not used by 'verify {command}' ({what}; pick claims "
                         "with 'verify run --claims')")


def cmd_norms(args, out):
    from verify import api

    _refuse_claims(args, "norms", "it computes the norms of the selection")
    if args.json is not None:
        report.check_output_path(args.json, "--json")
    selection = selection_from(args)
    from verify.claims.records import parse_what

    try:
        what = parse_what(args.what)
    except InputError as exc:
        raise InputError("--what", exc.expected) from None
    result = api.compute_norms(selection, protocols=args.protocol or ["full", "partial"],
                               what=what, quiet=args.quiet, command=_command())
    if args.json:
        report.write_atomic(args.json, report.to_json(result.to_dict()))
        if args.json == "-":
            return 0
    out.write(result.table() + "\n")
    return 0


def cmd_simulate(args, out):
    from verify.report.report_folder import check_report_dir
    from verify.simulation import simulate

    _refuse_claims(args, "simulate", "it simulates the selection's loops")
    check_report_dir(args.out)
    result = simulate(selection_from(args), args.out)
    out.write(str(result) + "\n")
    return 0


def cmd_export(args, out):
    from verify import loops
    from verify.claims.workspace import parse_delta, parse_rho_list

    loops.export_format(args.out)        # before any work, as the path itself
    report.check_output_path(args.out, "--out")
    rhos = parse_rho_list(args.rho)
    if len(rhos) != 1:
        raise InputError("--rho", f"expected one number, got {args.rho!r}")
    graphs = args.graph or ["paper-N3"]
    if len(graphs) != 1:
        raise InputError("--graph", f"export writes one loop: expected one graph, got "
                         f"{len(graphs)}")
    lm = loops.loop_matrices(args.model, graphs[0], args.protocol, rhos[0],
                             parse_delta(args.delta), args.output)
    loops.export_loop(lm, args.out)
    info = lm.info
    out.write(f"wrote {args.out}: {lm.A.shape[0]} states, {lm.B.shape[1]} inputs, "
              f"{lm.C.shape[0]} outputs ({info['protocol']}, {info['graph']}, rho = "
              f"{info['rho']:g}" + (f", delta = {info['delta']:.6g}" if "delta" in info else "")
              + f", output {info['output']})\n")
    if info.get("note"):
        out.write(f"note: {info['note']}\n")
    return 0


def cmd_sweep(args, out):
    from verify import api
    from verify.report import sweep_report

    try:
        result = _sweep(api, args)
    except KeyboardInterrupt:
        sys.stderr.write(f"interrupted: the tasks finished so far are in {args.db}; "
                         "the same command resumes\n")
        return EXIT_INTERRUPTED
    out.write(f"{result.counts['planned']} task(s): {result.counts['ran']} run now, "
              f"{result.counts['skipped']} done before (from {args.db})"
              + (f", {result.counts['failed']} failed" if result.counts["failed"] else "")
              + "\n")
    for line in sweep_report.summary_table(result.rows, result.claims):
        out.write(line + "\n")
    for line in sweep_report.failed_rows(result.rows):
        out.write(f"failed row: {one_line(line)}\n")
    for t in result.tasks:
        if t["status"] != "done":
            out.write(f"failed: {t['task']}: {t['reason']}\n")
    if args.out:
        out.write(f"wrote {args.out}\n")
    return EXIT_INTERNAL if result.counts["failed"] else 0


def _sweep(api, args):
    return api.run_sweep(families=args.families, N=args.N, seeds=args.seeds, rho=args.rho,
                         delta=args.delta, model=args.model, claims=args.claims, db=args.db,
                         workers=args.workers, scheduler=args.scheduler, out=args.out,
                         quiet=args.quiet)


COMMANDS = {"run": cmd_run, "list": cmd_list, "norms": cmd_norms, "report": cmd_report,
            "reproduce": cmd_reproduce, "design": cmd_design, "sweep": cmd_sweep,
            "simulate": cmd_simulate, "export": cmd_export}


def _as_flag(exc, command):
    """The error with its field named as the command's flag: the Python interface names its
    parameters (``rho``, ``graphs``, ``out``), the command line its flags (``--rho``)."""
    field = exc.field
    if command is None or not isinstance(field, str) or field.startswith("-"):
        return exc
    flags = {o for a in command._actions for o in a.option_strings}
    # A file's content names the file and its key ("model file m.toml: A"); on the command
    # line that is the flag and the path the user typed ("--model m.toml: A").
    name, file_word, rest = field.partition(" file ")
    if file_word and name in ("model", "graph") and f"--{name}" in flags:
        return InputError(f"--{name} {rest}", exc.expected)
    flag = FLAG_OF_PARAMETER.get(field, "--" + field)
    return InputError(flag, exc.expected) if flag in flags else exc


def _refuse_overwriting_inputs(args):
    """No output may replace an input: a --json or --out file that is the model, a graph
    or the baseline file, or an --out folder (replaced whole) that holds one of them."""
    def existing_file(text):
        try:
            return Path(text).resolve() if Path(text).is_file() else None
        except (OSError, ValueError):   # a name too long, a NUL: not a file; refused later
            return None

    inputs = [getattr(args, "model", None), getattr(args, "baseline", None),
              *(getattr(args, "graph", None) or [])]
    files = [f for f in (existing_file(p) for p in inputs if isinstance(p, str)) if f]
    if not files:
        return
    folder_out = args.command in ("report", "simulate", "sweep")
    for flag, value in (("--json", getattr(args, "json", None)),
                        ("--out", getattr(args, "out", None)),
                        ("--db", getattr(args, "db", None))):
        if not isinstance(value, str) or value in ("", "-"):
            continue
        try:
            target = Path(value).resolve()
        except (OSError, ValueError):
            continue                    # check_output_path refuses it, naming the flag
        for f in files:
            inside = flag == "--out" and folder_out and target in f.parents
            if f == target or inside:
                raise InputError(flag, f"expected a path that is not an input, got {value!r} "
                                 f"({'it holds' if inside else 'it is'} the input {str(f)!r}, "
                                 "which the output would replace)")


#: The exit code of an interrupted command (128 + SIGINT, as a shell reports Ctrl-C).
EXIT_INTERRUPTED = 130


def entry():
    """The ``verify`` console script: :func:`main`'s exit code. Once the command has finished
    (its output complete and renamed into place) a Ctrl-C is ignored, so that it cannot turn a
    finished run into exit 130 while the interpreter shuts down."""
    import signal

    code = main()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    sys.exit(code)


def main(argv=None, out=None):
    """Run the command line; returns the exit code (never raises, but for SystemExit).

    Ctrl-C (KeyboardInterrupt) prints one line ``interrupted`` and returns 130; every file
    is written through a temporary file or folder and a rename, so nothing half-written is
    left (a sweep's checkpoint keeps the tasks that finished, to resume from)."""
    out = out or sys.stdout
    command = None
    try:
        parser = build_parser()
        try:
            args = parser.parse_args(argv)
        except _VersionRequested:
            out.write(f"verify {__version__}\n")
            return 0
        command = parser.commands[args.command]
        from verify.core.threads import limited_blas
        from verify.claims.workspace import certify_enabled

        certify_enabled()        # a bad VERIFY_CERTIFY is bad input, before any work
        _refuse_overwriting_inputs(args)
        with limited_blas():
            return COMMANDS[args.command](args, out)
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        return EXIT_INTERRUPTED
    except InputError as exc:
        sys.stderr.write(f"error: {report.shown(_as_flag(exc, command))}\n")
        return 2
    except VerifyError as exc:
        sys.stderr.write(f"error: {report.shown(exc)}\n")
        return 2
    except BrokenPipeError:
        return 0
    except Exception as exc:  # a bug of the toolkit outside the claims: say so, exit 4
        sys.stderr.write(f"error: internal error: {type(exc).__name__}: {one_line(exc)}\n")
        return EXIT_INTERNAL


if __name__ == "__main__":
    raise SystemExit(main())
