"""Benchmark of the Kronecker-structured norms against the dense solve (issue 9's targets).

Run by hand (not by the test command):

    python tests/benchmarks/bench_structured.py            # every target, ~15 minutes
    python tests/benchmarks/bench_structured.py --quick    # N <= 500 only, ~2 minutes

Each measurement runs in a fresh subprocess, so that its peak memory (ru_maxrss) is its own.
Printed: one line per case with the seconds, peak RSS, the H2 value and its relative error
bound, the verdict against the target and the ratio to one real Schur form of the N x N
L-bar (scipy, one BLAS thread, measured in the same run: the route's unavoidable first
step); then the dense baselines measured in the same run and the ratio; then the cost growth
with N (log-log slope between successive N).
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
GROWTH = [125, 250, 500, 1000, 2000]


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
        if route == "structured":
            h = kron_norms.structured_h2(kron.kron_loop(protocol, model, g, rho, P, delta, Q),
                                         max_relative_error=1.0)
            out.update(value=h.value, relative_error=h.relative_error)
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
        return {"error": out.stderr.strip().splitlines()[-1] if out.stderr else "failed"}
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


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="N <= 500 only")
    ap.add_argument("--skip-targets", action="store_true",
                    help="only the dense baselines and the growth with N")
    ap.add_argument("--json", help="also write the measurements here")
    args = ap.parse_args(argv)
    results = {}
    print(f"machine: {os.cpu_count()} cores; python {sys.version.split()[0]}")
    if not (args.quick or args.skip_targets):
        floors = {}
        for name, graph, protocol, rho, delta, secs, gb in TARGETS:
            r = measure(graph, protocol, rho, delta, "structured")
            results[name] = r
            if graph not in floors:   # issue 20: each target as a ratio to the Schur form
                floors[graph] = measure(graph, protocol, rho, delta, "schur")
            floor = floors[graph]
            ratio = ("" if "error" in r or "error" in floor else
                     f"  ({r['seconds'] / floor['seconds']:.1f}x one Schur form of L-bar, "
                     f"{floor['seconds']:.2f} s, same run)")
            print(_line(name, r, secs, gb) + ratio, flush=True)
        t0 = time.time()
        out = subprocess.run([sys.executable, "-m", "verify", "norms", "--graph",
                              "random:1000:1", "--rho", "4", "--protocol", "full", "-q"],
                             capture_output=True, text=True)
        secs = time.time() - t0
        results["verify norms N=1000"] = {"seconds": secs, "exit": out.returncode}
        print(f"{'verify norms N=1000':<22} {secs:8.2f} s (the default record, whole command)"
              f"  target < 10 s: {'met' if secs < 10 and out.returncode == 0 else 'MISSED'}",
              flush=True)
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
    print("cost growth, Protocol 1 on random:N:1 (structured):")
    prev = None
    for N in (GROWTH if not args.quick else [n for n in GROWTH if n <= 500]):
        r = measure(f"random:{N}:1", "full", 4.0, None, "structured")
        results[f"growth N={N}"] = r
        slope = ""
        if prev and "error" not in r and "error" not in prev[1]:
            import math

            rate = math.log(r['seconds'] / prev[1]['seconds']) / math.log(N / prev[0])
            slope = f"  slope {rate:.2f}"
        print(_line(f"N = {N}", r) + slope, flush=True)
        prev = (N, r)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(results, fh, indent=1)


if __name__ == "__main__":
    main()
