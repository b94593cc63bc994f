"""Theorem 1 (mainthm2): the H2 bounds of the proof and the almost-synchronization claim.

The proof bounds ||T3^-1 (Pi kron BX)||_H2 and ||T3^-1 (I kron B)||_H2 by Lyapunov
inequalities (proofs.theorem1: theta0, theta), rho ||T2^-1||_Hinf by W2, and concludes
||T_{w x-bar}||_H2 < M / rho. Each bound is a claim "for every rho >= 1": checked on the
selection's rho and the ladder 1..1e6, and decided beyond by the structure of the loop
(verify.claims.asymptotics: every norm here is (c + o(1)) rho^-1/2 with c computed exactly from
the limit system), so that a bound decaying like rho^-1 must fail; the crossing is
predicted and a witness evaluated past it (verify.claims.tail).
"""

import numpy as np

from proofs.cases import (FINAL_BOUND_REL_ERROR, SEARCH_RHO, all_corrected_hold, bound_case,
                          ratio,
                          corrected_phrase,
                          decide_tails, drop_search_failures, final_bound_cases, fmt_exponent,
                          grid, hypotheses, largest_growth, not_applicable_case,
                          output_case_at, output_key, result, search_failure_case,
                          searched_beyond, tail_coverage, tail_summary, tail_verdict_cases,
                          worst_ratio)
from proofs import bound_proofs
from proofs.cases import certify_result, mark_proof
from proofs.theorem1 import graph_free_argument
from verify.claims import asymptotics, tail, workspace
from verify import claims
from verify.core.outward import fmt_enclosure
from verify.numerics import norms
from verify.claims import Case, Rigor, Verdict
from verify.core.errors import VerifyError

# The agent-size and loop norms are computed directly up to this rho, and by the exact time
# scaling (verify.claims.asymptotics) beyond, where the direct realization spans rho against 1 (the
# workspace's threshold, which the loop norms use through Workspace.h2_protocol1; it is the
# top of the search ladder SEARCH_RHO).
DIRECT_RHO_MAX = workspace.DIRECT_RHO_MAX
EPSILON_GRID_LABEL = "25 log-spaced points from 1e-6 to 1 and the limit eps -> 0"
STRUCTURAL_ARGUMENT = ("exact time scaling s = rho sigma: H2(rho) = H2(G_eps) / sqrt(rho), "
                       "G_eps -> G_0 Hurwitz on im B (verify.claims.asymptotics)")


# ---------------------------------------------------------------------------------------------
# the two H2 bounds on T3


def _agent_data(ws, rho):
    model = ws.model.with_full_state()
    P = ws.P().X
    X = np.linalg.pinv(model.B) @ model.E
    return model, P, X, model.A - rho * model.B @ model.B.T @ P


def _agent_h2(ws, Bin, rho):
    """||(sI - A + rho BB'P)^-1 Bin||_H2 as an H2Result-like (value, lower, upper): directly,
    or by the exact time scaling beyond DIRECT_RHO_MAX."""
    model, P, _, Acl = _agent_data(ws, rho)
    if rho <= DIRECT_RHO_MAX:
        return norms.h2_norm(Acl, Bin, np.eye(model.n), ws.tol)
    A_eps = model.A / rho - model.B @ model.B.T @ P
    from verify.systems.protocols import Realization

    return asymptotics.scaled_h2(Realization(A_eps, Bin, np.eye(model.n), ("x",)), rho, ws.tol)


def _t3_parts(ws, graph, which):
    """(Bin, Kronecker factor, paper constant C with bound C / rho, corrected constant K
    with the squared bound K / rho)."""
    model, P, X, _ = _agent_data(ws, 1.0)
    Pi = np.asarray(graph.pi(), float)
    n_pinv = np.linalg.norm(np.linalg.inv(P), 2)
    tr_pinv = np.trace(np.linalg.inv(P))
    if which == "PiBX":
        c = np.linalg.norm(Pi, 2) ** 2 * np.linalg.norm(X, 2) ** 2
        return model.B @ X, np.sqrt(np.trace(Pi @ Pi.T)), c * n_pinv, (graph.N - 1) * c * tr_pinv
    return model.B, np.sqrt(graph.N - 1), n_pinv, (graph.N - 1) * tr_pinv


def t3_case(ws, graph, which, rho):
    """True ||T3^-1 (Pi kron BX)||_H2 or ||T3^-1 (I kron B)||_H2 (network size) against the
    paper's bound at one rho. The Gramian of I kron Acl driven by Pi kron BX is
    (Pi Pi') kron W1, so the network norm is sqrt(tr(Pi Pi')) times the agent's (sqrt(N - 1)
    for I kron B): exact."""
    Bin, factor, C, K = _t3_parts(ws, graph, which)
    h2 = _agent_h2(ws, Bin, rho)
    rhs, corrected = C / rho, K / rho
    case = bound_case(graph.name, rho, (h2.value * factor, h2.lower * factor,
                                        h2.upper * factor), rhs, 1e-12 * rhs,
                      extra={"agent_norm": h2.value})
    case.extra["corrected_bound_squared"] = corrected
    case.extra["corrected_holds"] = bool((h2.upper * factor) ** 2 < corrected)
    case.extra["reason"] = (f"true {h2.value * factor:.4g} vs bound {rhs:.4g} (ratio "
                            f"{ratio(h2.value * factor, rhs):.3g}); agent-size norm "
                            f"{h2.value:.4g}")
    return case


def _t3_case_or_failure(ws, graph, which, rho):
    """t3_case, or the case of its failure (a rung outside the selection is then dropped as
    a search failure, not taken as evidence either way)."""
    try:
        return t3_case(ws, graph, which, rho)
    except VerifyError as exc:
        return search_failure_case(ws, graph, rho, exc)


def _rate_argument():
    """The argument for rho beyond the ladder: the rate of the limit system, computed in
    floating point (verify.claims.asymptotics), not proved."""
    return {"proved": False, "reason": "beyond the ladder: the decay rate of the limit system "
                                       "(verify.claims.asymptotics), in floating point"}


def _t3_structural(ws, graph, which):
    Bin, factor, C, K = _t3_parts(ws, graph, which)
    c = factor * asymptotics.agent_limit_coefficient(ws.model.B, ws.P().X, Bin)
    ratio = c * c / K if K > 0 else (0.0 if c == 0 else np.inf)
    return {"exponent": 0.5, "coefficient": c, "corrected_limit_ratio": ratio,
            "argument": "the fast mode of A - rho BB'P on im B: h^2 = c^2 / rho + o(1/rho), "
                        "c^2 = tr(Z), K Z + Z K' = U'Bin Bin'U, K = RR'U'PU "
                        "(verify.claims.asymptotics)"}


def _t3_result(ws, cid, which):
    cases, groups, structural = [], {}, {}
    for graph in ws.graphs:
        # ||T3^-1 (I kron B)|| has no E in it: im E in im B is a hypothesis of PiBX only
        failing = hypotheses(ws, graph, disturbance=(which == "PiBX"))
        if failing:
            cases.append(not_applicable_case(graph, None, failing))
            continue
        structural[graph.name] = _t3_structural(ws, graph, which)
        mine = [_t3_case_or_failure(ws, graph, which, rho) for rho in grid(ws, SEARCH_RHO)]
        cases.extend(mine)
        groups[(graph.name, "network")] = [c for c in mine if c.lhs is not None]
    by_name = {g.name: g for g in ws.graphs}
    decisions = decide_tails(cases, groups, 1.0,
                             lambda key, rho: t3_case(ws, by_name[key[0]], which, rho),
                             lambda key: structural[key[0]])
    cases.extend(tail_verdict_cases(decisions))
    cases, failures = drop_search_failures(cases)
    for case in cases:
        if case.graph in by_name and case.lhs is not None:
            bound_proofs.t3_proof(ws, by_name[case.graph], which, case)
    corrected_tail = {g: {"limit_ratio": s["corrected_limit_ratio"],
                          "holds": s["corrected_limit_ratio"] < 1 - tail.RATIO_MARGIN}
                      for g, s in structural.items()}
    corrected_ok = all_corrected_hold(cases) and all(v["holds"] for v in corrected_tail.values())
    agent_fit = tail.fit_power_law([(c.rho, c.extra["agent_norm"]) for c in cases
                                    if "agent_norm" in c.extra])
    statement = ("||T3^-1 (Pi kron BX)||_H2^2 < (N-1) ||Pi||^2 ||X||^2 tr(P^-1) / rho"
                 if which == "PiBX" else "||T3^-1 (I kron B)||_H2^2 < (N-1) tr(P^-1) / rho")
    details = {"worst_ratio": worst_ratio(cases),
               "decay_exponent": agent_fit.exponent if agent_fit else None,
               "tail": tail_summary(decisions), "structural": structural,
               "search_failures": failures,
               "searched_beyond": searched_beyond(ws, decisions),
               "corrected_statement": statement, "corrected_tail": corrected_tail,
               "corrected_holds_on_every_case": corrected_ok}
    res = result(
        ws, cid, cases, Rigor.NUMERICAL,
        method="H2 norm from the Gramian (with its error bound) of the agent system, times "
               "the exact Kronecker factor sqrt(tr(Pi Pi')) or sqrt(N-1); beyond rho = "
               f"{DIRECT_RHO_MAX:g} by the exact time scaling",
        coverage=tail_coverage(ws, decisions, f"{len(groups)} graph(s) x the selection's "
                               "rho >= 1 and the ladder 1..1e6"),
        holds_reason="the true norm is below the paper's bound on every case, and the rate "
                     "argument covers the rest", details=details)
    bound_proofs.certify_bound_result(res, cases, _rate_argument())
    if res.verdict is Verdict.VIOLATED:
        k = details["decay_exponent"]
        res.reason = (f"{res.reason}. The norm decays like rho^-{k:.3g}, the bound like "
                      "rho^-1: the proof bounds the squared norm by a trace; corrected: "
                      f"{statement} ({corrected_phrase(cases)}; in the limit "
                      f"{_limit_phrase(corrected_tail)})")
    return res


@claims.claim(
    "thm1.h2_T3_PiBX",
    ref="proof of Theorem 1, via [stoorvogel-saberi-zhang-liu-ejc, Lemma 3]",
    statement="||T3^-1 (Pi kron BX)||_H2 < ||Pi||^2 ||X||^2 ||P^-1|| / rho for rho >= 1.",
    uses=("thm1.theta0",))
def thm1_h2_T3_PiBX(ws):
    return _t3_result(ws, "thm1.h2_T3_PiBX", "PiBX")


@claims.claim(
    "thm1.h2_T3_B",
    ref="proof of Theorem 1 (and of Theorem 2)",
    statement="||T3^-1 (I kron B)||_H2 < ||P^-1|| / rho for rho >= 1.",
    uses=("thm1.theta",))
def thm1_h2_T3_B(ws):
    return _t3_result(ws, "thm1.h2_T3_B", "B")


# ---------------------------------------------------------------------------------------------
# W2


def w2_case(ws, graph):
    """W2 = sup over rho >= 1 of rho ||T2^-1||_Hinf is finite: A_eps = eps I kron A - L-bar
    kron I is Hurwitz for every eps in [0, 1] (the graph-free argument: eigenvalues
    eps mu - lambda, Re mu <= 0 < Re lambda), so eps -> ||(sI - A_eps)^-1||_Hinf is
    continuous on the compact [0, 1], hence bounded; the value is the largest H-infinity
    interval found on the eps grid (with eps = 0, the limit rho -> infinity) and a
    golden-section refinement: where the ladder stops does not matter, eps = 0 is in it."""
    failing = hypotheses(ws, graph)
    if failing:
        return not_applicable_case(graph, None, failing), None
    w = ws.W2(graph)
    free = graph_free_argument(ws.model.A)
    finite = all(np.isfinite(s["upper"]) for s in w.samples) and np.isfinite(w.upper)
    proved = bool(free["holds"] is True and graph.has_spanning_tree() and finite)
    verdict = Verdict.HOLDS if proved else Verdict.INCONCLUSIVE
    why = (f"W2 in [{w.lower:.6g}, {w.upper:.6g}], the sup at epsilon = 1/rho = "
           f"{w.epsilon:.3g}; finite by continuity on eps in [0, 1] (graph-free Hurwitz "
           "argument)" if proved else
           f"finiteness not established: graph-free argument {free['holds']}, every sample "
           f"finite: {finite}")
    case = Case(graph.name, w.rho if np.isfinite(w.rho) else None, None, w.upper, np.inf,
                verdict, lhs_enclosure=[w.lower, w.upper],
                extra={"epsilon_at_sup": w.epsilon, "reason": why})
    cw = ws.W2_certified(graph)
    case.extra["certified_W2"] = cw.summary()
    if cw.proved and verdict is Verdict.HOLDS:
        mark_proof(case, True, f"W2 in {fmt_enclosure(cw.lower, cw.upper, 8)} proved for every "
                               f"rho >= 1 (gap {cw.gap:.2%}, {len(cw.pieces)} eps pieces): "
                               + cw.reason, [cw.lower, cw.upper], [np.inf, np.inf])
        case.extra["reason"] = (f"W2 in {fmt_enclosure(cw.lower, cw.upper)} (proved for every "
                                f"rho >= 1; the sampled sup {w.upper:.6g} at epsilon = "
                                f"{w.epsilon:.3g})")
    else:
        mark_proof(case, False, "W2 not proved: " + cw.reason)
    return case, w


@claims.claim(
    "thm1.W2",
    ref="proof of Theorem 1: 'since L-bar is invertible, there exists W2 > 0 such that "
        "||T2^-1||_Hinf <= W2 / rho'",
    statement="W2 = sup over rho >= 1 of rho ||T2^-1||_Hinf is finite.",
    uses=("thm1.hurwitz_T2",))
def thm1_W2(ws):
    cases, values = [], {}
    for graph in ws.graphs:
        case, w = w2_case(ws, graph)
        cases.append(case)
        if w is not None:
            values[graph.name] = w.summary()
    res = result(
        ws, "thm1.W2", cases, Rigor.NUMERICAL,
        method="H-infinity intervals of (sI - eps I kron A + L-bar kron I)^-1 on a grid of "
               "eps = 1/rho in [0, 1], refined by golden-section search (the sampled sup); "
               "then the enclosure for every eps in [0, 1]: bounded-real certificates shared "
               "by both ends of each piece of a partition of [0, 1] (affine in eps), proved "
               "in ball arithmetic (verify.certify.certify_w2)",
        coverage=f"{len(values)} graph(s), eps in [0, 1] ({EPSILON_GRID_LABEL}): every "
                 "rho >= 1, rho -> infinity included as eps = 0",
        holds_reason="finite on every graph: " + "; ".join(
            f"{c.graph}: W2 in {fmt_enclosure(*c.lhs_enclosure)}"
            for c in cases if c.lhs_enclosure),
        details={"W2": values})
    res.margin, res.margin_kind = None, "relative"
    return certify_result(res, cases, {
        "proved": True, "reason": "the partition of eps = 1/rho in [0, 1] (each case's "
                                  "certified_W2) covers every rho >= 1 and rho -> infinity"})


# ---------------------------------------------------------------------------------------------
# the final bound M


def loop_h2(ws, graph, rho):
    """||T_{w x-bar}||_H2 of Protocol 1: ws.h2 (the proof's coordinates) up to
    DIRECT_RHO_MAX, the exact time scaling beyond (``Workspace.h2_protocol1``)."""
    return ws.h2_protocol1(graph, rho)


def limit_coefficients(ws, graph):
    """verify.claims.asymptotics.limit_h2 of the graph (memoized)."""
    return ws.memo(("thm1.limit", graph.key), lambda: asymptotics.limit_h2(
        ws.model.with_full_state(), graph, ws.P().X, ws.tol))


def bound_M_pair(ws, graph, rho):
    """The x-bar and the largest-pair cases at one rho."""
    const = ws.constants(graph)
    h2 = loop_h2(ws, graph, rho)
    return final_bound_cases(graph, rho, h2, ws.model.n, const["M"] / rho,
                             const["M_corrected"] / np.sqrt(rho), "M", const["M"],
                             rhs_low=const["M_lower"] / rho if "M_lower" in const else None)


def _bound_M_cases(ws):
    cases, groups = [], {}
    for graph in ws.graphs:
        failing = hypotheses(ws, graph, disturbance=True)
        if failing:
            cases.append(not_applicable_case(graph, None, failing))
            continue
        const = ws.constants(graph)
        for rho in grid(ws, SEARCH_RHO):
            try:
                pair = bound_M_pair(ws, graph, rho)
            except VerifyError as exc:
                cases.append(search_failure_case(ws, graph, rho, exc, rhs=const["M"] / rho))
                continue
            bound_proofs.final_bound_proof(ws, graph, list(pair), "M")
            cases.extend(pair)
            for c in pair:
                groups.setdefault((graph.name, output_key(c)), []).append(c)
    return cases, groups


def _bound_M_structural(ws, key):
    lim = limit_coefficients(ws, next(g for g in ws.graphs if g.name == key[0]))
    c = lim["xbar"] if key[1] == "x-bar" else lim["pairwise_max"]
    return {"exponent": 0.5, "coefficient": c, "argument": STRUCTURAL_ARGUMENT}


def _fmt_rho_at(rho):
    """rho of W2's supremum: a number to 4 digits, or what the search recorded (``inf`` when
    the supremum is the limit rho -> infinity)."""
    try:
        return f"{float(rho):.4g}"
    except (TypeError, ValueError):
        return str(rho)


def _limit_phrase(corrected_tail):
    if not corrected_tail:
        return "not decided"
    bad = [g for g, v in corrected_tail.items() if not v["holds"]]
    return ("it holds (limit ratio " + ", ".join(
        f"{g}: {v['limit_ratio']:.3g}" for g, v in corrected_tail.items()) + ")"
            if not bad else f"it FAILS on {', '.join(bad)}")


@claims.claim(
    "thm1.bound_M",
    ref="Theorem 1 (mainthm2), end of the proof: ||T_{w(x_i - x_j)}||_H2 < M / rho",
    statement="||T_{w x-bar}||_H2 < M / rho (and for the pairwise x_i - x_j) for rho >= 1, "
              "M = ||P^-1|| ||Pi|| (||Pi|| ||X||^2 + W2 ||B'P|| ||BX||).",
    uses=("thm1.h2_T3_PiBX", "thm1.h2_T3_B", "thm1.W2", "thm1.hurwitz_A_rhoBBP",
          "thm1.hurwitz_T2"))
def thm1_bound_M(ws):
    cases, groups = _bound_M_cases(ws)
    decisions = decide_tails(cases, groups, 1.0,
                             output_case_at(ws, lambda g, rho: bound_M_pair(ws, g, rho)),
                             lambda key: _bound_M_structural(ws, key))
    by_name = {g.name: g for g in ws.graphs}
    for case in cases:
        # the witnesses the tail search evaluated past a predicted crossing
        if case.extra.get("origin") == "tail" and "proof" not in case.extra \
                and case.lhs is not None and case.graph in by_name:
            bound_proofs.final_bound_proof(ws, by_name[case.graph], [case], "M")
    cases.extend(tail_verdict_cases(decisions))
    cases, failures = drop_search_failures(cases)
    corrected_ok = all_corrected_hold(cases)
    details = {
        "constants": {g.name: ws.constants(g) for g in ws.graphs
                      if not hypotheses(ws, g, disturbance=True)},
        "worst_ratio": worst_ratio(cases), "ratio_growth_exponent": largest_growth(decisions),
        "tail": tail_summary(decisions), "searched_beyond": searched_beyond(ws, decisions),
        "search_failures": failures, "limit": {g.name: limit_coefficients(ws, g) for g in ws.graphs
                  if not hypotheses(ws, g, disturbance=True)},
        "corrected_statement": "||T_{w x-bar}||_H2 < M_c / sqrt(rho), M_c = ||Pi|| "
                               "sqrt((N-1) tr(P^-1)) (||X|| + W2 ||B'P|| ||BX||)",
        "corrected_holds_on_every_case": corrected_ok}
    res = result(
        ws, "thm1.bound_M", cases, Rigor.NUMERICAL,
        method="true H2 norms (Gramian of the sync-error realization, with error bounds) of "
               "x-bar and of the largest pairwise difference against M / rho, M from W2's "
               "upper value; beyond rho = 1e6 by the exact time scaling",
        coverage=tail_coverage(ws, decisions, f"{len(ws.graphs)} graph(s) x the selection's "
                               "rho >= 1 and the ladder 1..1e6, 2 outputs"),
        holds_reason="below M / rho on every case and in the limit; the largest ratio is "
                     f"{details['worst_ratio']['ratio']:.3g}" if details["worst_ratio"] else "",
        details=details)
    details["certified_constants"] = {
        g.name: ws.constants_certified(g).summary()
        for g in ws.graphs if not hypotheses(ws, g, disturbance=True)}
    bound_proofs.certify_bound_result(res, cases, _rate_argument())
    if res.verdict is Verdict.VIOLATED:
        w = details["worst_ratio"]
        crossings = ", ".join(f"{k}: {d['crossing_rho']:.3g}" for k, d in details["tail"].items()
                              if d.get("crossing_rho"))
        growth = fmt_exponent(details["ratio_growth_exponent"])
        res.reason = (f"{res.reason}. The ratio H2 / (M/rho) grows like rho^{growth} (largest "
                      f"{w['ratio']:.3g} at {w['graph']}, rho = {w['rho']:g}); predicted "
                      f"crossings {crossings}; "
                      f"corrected: {details['corrected_statement']} "
                      f"({corrected_phrase(cases)})")
    return res


# ---------------------------------------------------------------------------------------------
# the qualitative claim


def h2_series(ws, graph, protocol="full"):
    """(rho, ||T_{w x-bar}||_H2) over the ladder SEARCH_RHO, where computable (the geometric
    ladder is what the limit decision extrapolates on)."""
    series = []
    for rho in SEARCH_RHO:
        try:
            series.append((rho, (loop_h2(ws, graph, rho) if protocol == "full"
                                 else ws.h2(protocol, graph, rho)).value))
        except VerifyError:
            continue
    return series


__all__ = ["t3_case", "w2_case", "loop_h2", "bound_M_pair", "h2_series",
           "limit_coefficients", "FINAL_BOUND_REL_ERROR"]
