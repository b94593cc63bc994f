"""Benchmark of the Kronecker-structured norms against the dense solve (issues 9 and 20).

Run by hand (not by the test command):

    python tests/benchmarks/bench_structured.py            # targets + growth to N = 2000
    python tests/benchmarks/bench_structured.py --quick    # N <= 500 only, ~2 minutes
    python tests/benchmarks/bench_structured.py --skip-targets --growth-max 4000 \
        --plot growth.png                                  # the cost growth, plotted
    python tests/benchmarks/bench_structured.py --record 5000   # one `verify norms` record

Each measurement runs in a fresh subprocess, so that its peak memory (ru_maxrss) is its own.
Printed: one line per case with the seconds, peak RSS, the H2 value and its relative error
bound, the verdict against the target and the ratio to one real Schur form of the N x N
L-bar (scipy, one BLAS thread, measured in the same run: the route's unavoidable first
step); the ill-conditioned families (a number with its bound, or the precision a solve
would need); then the dense baselines measured in the same run and the ratio; then the
cost growth with N for both protocols, the Schur form's time beside it (log-log slope
between successive N), plotted with ``--plot``.
"""

import argparse
import json
import os
import resource
import subprocess
import sys
import time

TARGETS = [
    # (name, graph, protocol, rho, delta, seconds, GB)
    ("P1 random:1000", "random:1000:1", "full", 4.0, None, 5.0, None),
    ("P1 random:2000", "random:2000:1", "full", 4.0, None, 30.0, 4.0),
    ("P1 path:1000", "path:1000", "full", 4.0, None, 60.0, None),
    ("P2 random:1000", "random:1000:1", "partial", 4.0, 0.0004, 15.0, None),
]
#: Ill-conditioned families (issue 20, item 3): a number with a bound after refinement in
#: extended precision, or a refusal naming the precision a solve would need.
ILL_CONDITIONED = [
    ("P1 path:1000", "path:1000", "full", 4.0, None),
    ("P1 ring:1000", "ring:1000", "full", 4.0, None),
    ("P2 path:1000 rho=10", "path:1000", "partial", 10.0, 0.0004),
    ("P2 complete:1000 rho=10", "complete:1000", "partial", 10.0, 0.0004),
]
GROWTH = [125, 250, 500, 1000, 2000, 4000]
#: Protocol 2's growth stops here by default (its N = 4000 point alone takes ~15 minutes).
GROWTH_P2_MAX = 2000


def _one(graph, protocol, rho, delta, route):
    """Runs in the subprocess: one H2 computation, timed from the graph's built state."""
    import dataclasses

    import numpy as np
    import scipy.linalg as sla

    from verify.structured import kron, kron_norms
    from verify.numerics import norms
    from verify.systems.graph_families import builtin_graph
    from verify.core.threads import limited_blas
    from verify.claims.workspace import Workspace, default_selection

    g = builtin_graph(graph)
    ws = Workspace(dataclasses.replace(default_selection(), graphs=(g,)))
    P = ws.P().X
    Q = ws.Q(rho, delta).X if protocol == "partial" else None
    model = ws.model.with_full_state() if protocol == "full" else ws.model
    out = {}
    with limited_blas():
        t0 = time.time()
        if route in ("structured", "structured-default"):
            # "structured": any bound is reported (the timing targets); "structured-default":
            # the toolkit's own tolerance (1e-3), so that refinement runs where float64 fails
            h = kron_norms.structured_h2(kron.kron_loop(protocol, model, g, rho, P, delta, Q),
                                         max_relative_error=1.0 if route == "structured"
                                         else None)
            out.update(value=h.value, relative_error=h.relative_error,
                       refined=h.details.get("refined"))
        elif route == "dense":       # the toolkit's dense reference (certificate + refinement)
            red = ws.loop(protocol, g, rho, delta).proof
            h = norms.h2_norm(red.A, red.B, red.C, max_relative_error=1.0)
            out.update(value=h.value, relative_error=h.relative_error)
        elif route == "schur":       # the route's floor: one real Schur form of an N x N matrix
            sla.schur(np.asarray(g.reduced_laplacian(), float), output="real")
            out.update(value=float("nan"), relative_error=None)
        else:                        # one plain scipy Lyapunov solve, as in the issue
            red = ws.loop(protocol, g, rho, delta).proof
            W = sla.solve_continuous_lyapunov(red.A, -red.B @ red.B.T)
            out.update(value=float(np.sqrt(np.trace(red.C @ W @ red.C.T))),
                       relative_error=None)
        out["seconds"] = time.time() - t0
    out["peak_gb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
    return out


def measure(graph, protocol, rho, delta, route, timeout=3600):
    code = ("import json, sys; sys.path.insert(0, %r); from bench_structured import _one; "
            "print(json.dumps(_one(%r, %r, %r, %r, %r)))"
            % (os.path.dirname(__file__), graph, protocol, rho, delta, route))
    t0 = time.time()
    try:
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"error": f"timeout after {timeout} s", "seconds": time.time() - t0}
    if out.returncode != 0:
        return {"error": out.stderr.strip().splitlines()[-1] if out.stderr else "failed",
                "seconds": time.time() - t0}
    return json.loads(out.stdout.strip().splitlines()[-1])


def _line(name, r, target_s=None, target_gb=None):
    if "error" in r:
        return f"{name:<22} {r['error']}"
    verdict = ""
    if target_s is not None:
        ok = r["seconds"] < target_s and (target_gb is None or r["peak_gb"] < target_gb)
        verdict = (f"target < {target_s:g} s" + (f" and {target_gb:g} GB" if target_gb else "")
                   + (": met" if ok else f": MISSED by {r['seconds'] / target_s:.2f}x"))
    err = f"{r['relative_error']:.1e}" if r.get("relative_error") is not None else "-"
    return (f"{name:<22} {r['seconds']:8.2f} s {r['peak_gb']:6.2f} GB  H2 {r['value']:.10g}"
            f"  rel.err {err}  {verdict}")


def _ratio(r, floor):
    if "error" in r or "error" in floor:
        return ""
    return (f"  ({r['seconds'] / floor['seconds']:.1f}x one Schur form of L-bar, "
            f"{floor['seconds']:.2f} s, same run)")


def targets(results):
    floors = {}
    for name, graph, protocol, rho, delta, secs, gb in TARGETS:
        r = measure(graph, protocol, rho, delta, "structured")
        results[name] = r
        if graph not in floors:   # issue 20: each target as a ratio to the Schur form
            floors[graph] = measure(graph, protocol, rho, delta, "schur")
        print(_line(name, r, secs, gb) + _ratio(r, floors[graph]), flush=True)
    t0 = time.time()
    out = subprocess.run([sys.executable, "-m", "verify", "norms", "--graph",
                          "random:1000:1", "--rho", "4", "--protocol", "full", "-q"],
                         capture_output=True, text=True)
    secs = time.time() - t0
    results["verify norms N=1000"] = {"seconds": secs, "exit": out.returncode}
    print(f"{'verify norms N=1000':<22} {secs:8.2f} s (the default record, whole command)"
          f"  target < 10 s: {'met' if secs < 10 and out.returncode == 0 else 'MISSED'}",
          flush=True)
    ill_conditioned(results)


def ill_conditioned(results):
    print("ill-conditioned families at the toolkit's tolerance (relative error <= 1e-3; "
          "refined in extended precision where float64 cannot meet it):")
    for name, graph, protocol, rho, delta in ILL_CONDITIONED:
        r = measure(graph, protocol, rho, delta, "structured-default")
        results[name] = r
        if "error" in r:
            print(f"{name:<22} {r['seconds']:8.2f} s  no number: {r['error']}", flush=True)
        else:
            print(_line(name, r) + (f"  [{r['refined']}]" if r.get("refined") else ""),
                  flush=True)


def dense_baselines(results):
    # The dense solve of the issue: one plain scipy Lyapunov solve of the 2n(N-1)-state loop
    # (no certificate, no error bound). The toolkit's own dense path (certificate, shifted
    # certificate and extended-precision refinement in numpy longdouble, which has no BLAS)
    # is far slower still, so it is timed at N = 100.
    for N, dense_route in ((300, "plain"), (100, "dense")):
        print(f"dense baseline (same run), N = {N}, Protocol 1, rho = 4:")
        s_ = measure(f"random:{N}:1", "full", 4.0, None, "structured")
        d_ = measure(f"random:{N}:1", "full", 4.0, None, dense_route)
        results.update({f"structured N={N}": s_, f"{dense_route} N={N}": d_})
        print(_line("structured", s_))
        print(_line("plain scipy" if dense_route == "plain" else "dense (toolkit)", d_))
        if "error" not in s_ and "error" not in d_:
            print(f"ratio {dense_route}/structured at N = {N}: "
                  f"{d_['seconds'] / s_['seconds']:.0f}x"
                  + (" (target >= 50x)" if N == 300 else "")
                  + f"; values agree to {abs(s_['value'] - d_['value']) / d_['value']:.1e}",
                  flush=True)


def growth(results, sizes, p2_max):
    import math

    print("cost growth on random:N:1, rho = 4 (structured; Schur form of L-bar beside):")
    rows = []
    for N in sizes:
        floor = measure(f"random:{N}:1", "full", 4.0, None, "schur")
        row = {"N": N, "schur": floor}
        results[f"growth schur N={N}"] = floor
        for protocol, delta in (("full", None), ("partial", 0.0004)):
            if protocol == "partial" and N > p2_max:
                continue
            r = measure(f"random:{N}:1", protocol, 4.0, delta, "structured")
            row[protocol] = r
            results[f"growth {protocol} N={N}"] = r
            slope = ""
            prev = rows[-1].get(protocol) if rows else None
            if prev and "error" not in r and "error" not in prev:
                rate = math.log(r["seconds"] / prev["seconds"]) / math.log(N / rows[-1]["N"])
                slope = f"  slope {rate:.2f}"
            name = f"{'P1' if protocol == 'full' else 'P2'} N = {N}"
            print(_line(name, r) + slope + _ratio(r, floor), flush=True)
        rows.append(row)
    return rows


def _rows_from(saved):
    """The growth rows of a --json file (its keys ``growth full N=...``, ``growth schur
    N=...``)."""
    rows = {}
    for key, r in saved.items():
        parts = key.split()
        if parts[0] == "growth" and len(parts) == 3:
            N = int(parts[2].split("=")[1])
            rows.setdefault(N, {"N": N})[parts[1]] = r
    return [rows[N] for N in sorted(rows)]


def plot(rows, path):
    """Seconds and peak memory against N, log-log, the Schur form's seconds beside."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_t, ax_m) = plt.subplots(1, 2, figsize=(11, 4.2))
    for key, label, style in (("full", "Protocol 1", "o-"), ("partial", "Protocol 2", "s-"),
                              ("schur", "one Schur form of L-bar", "k^--")):
        pts = [(r["N"], r[key]) for r in rows if key in r and "error" not in r[key]]
        if not pts:
            continue
        ax_t.loglog([n for n, _ in pts], [m["seconds"] for _, m in pts], style, label=label)
        if key != "schur":
            ax_m.loglog([n for n, _ in pts], [m["peak_gb"] for _, m in pts], style,
                        label=label)
    ns = [r["N"] for r in rows]
    if ns:
        ref = rows[0]["schur"]["seconds"] if "error" not in rows[0]["schur"] else None
        if ref:
            ax_t.loglog(ns, [ref * (n / ns[0]) ** 3 for n in ns], ":", color="grey",
                        label="N^3 from the first Schur form")
    ax_t.set(xlabel="N (agents)", ylabel="seconds", title="structured H2, rho = 4")
    ax_m.set(xlabel="N (agents)", ylabel="peak memory (GB)", title="peak resident memory")
    from matplotlib.ticker import NullFormatter

    for ax in (ax_t, ax_m):
        ax.set_xticks(ns, [str(n) for n in ns])
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    fig.tight_layout()
    tmp = path + ".tmp.png"
    fig.savefig(tmp, dpi=120)
    os.replace(tmp, path)
    print(f"plot written to {path}")


def record(N, limit_s=600, limit_gb=16):
    """One `verify norms` record (Protocol 1, rho = 4) at N agents, timed whole, with the
    child's peak memory."""
    t0 = time.time()
    out = subprocess.run([sys.executable, "-m", "verify", "norms", "--graph",
                          f"random:{N}:1", "--rho", "4", "--protocol", "full", "-q"],
                         capture_output=True, text=True)
    secs = time.time() - t0
    gb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 2**20
    ok = out.returncode == 0 and secs < limit_s and gb < limit_gb
    print(f"verify norms random:{N}:1 (Protocol 1, rho = 4): {secs:.1f} s, peak {gb:.2f} GB, "
          f"exit {out.returncode}; target < {limit_s} s and {limit_gb} GB: "
          f"{'met' if ok else 'MISSED'}")
    if out.returncode == 0:
        print(out.stdout.strip()[:600])
    else:
        print(out.stderr.strip()[-600:])


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="N <= 500 only")
    ap.add_argument("--skip-targets", action="store_true",
                    help="only the dense baselines and the growth with N")
    ap.add_argument("--growth-max", type=int, default=2000,
                    help="the largest N of the growth (default 2000; up to 4000)")
    ap.add_argument("--p2-max", type=int, default=GROWTH_P2_MAX,
                    help="the largest N of Protocol 2's growth")
    ap.add_argument("--plot", help="write the growth plot (PNG) here")
    ap.add_argument("--ill-conditioned", action="store_true",
                    help="only the ill-conditioned families")
    ap.add_argument("--record", type=int, metavar="N",
                    help="only one `verify norms` record at N agents (issue 20: N = 5000)")
    ap.add_argument("--json", help="also write the measurements here")
    ap.add_argument("--replot", metavar="JSON", help="only redraw --plot from the growth "
                    "measurements an earlier --json recorded")
    args = ap.parse_args(argv)
    if args.replot:
        with open(args.replot) as fh:
            saved = json.load(fh)
        plot(_rows_from(saved), args.plot or "growth.png")
        return
    print(f"machine: {os.cpu_count()} cores; python {sys.version.split()[0]}")
    if args.record:
        record(args.record)
        return
    if args.ill_conditioned:
        ill_conditioned({})
        return
    results = {}
    if not (args.quick or args.skip_targets):
        targets(results)
    dense_baselines(results)
    top = 500 if args.quick else args.growth_max
    rows = growth(results, [n for n in GROWTH if n <= top], args.p2_max)
    if args.plot:
        plot(rows, args.plot)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(results, fh, indent=1)


if __name__ == "__main__":
    main()
