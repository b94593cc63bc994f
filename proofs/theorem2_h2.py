"""Theorem 2 (mainthm4): the bounds of the proof and the almost-synchronization claim.

(tweinf) ||T_{w e-bar}||_Hinf <= ||L-bar|| ||Pi|| / rho from the V0 dissipation inequality
(proofs.theorem2: thm2.V0), the final bound ||T_{w x-bar}||_H2 < W / rho through the
factorization T_{w x-bar} = T3^-1 (I kron B) T0, and "tends to 0". Each is checked on the
selection and the ladder 1..1e6 at delta = auto and decided beyond by the fitted rate
(verify.claims.tail); no structural limit is derived for Protocol 2, whose delta = auto falls like
rho^-3 for the paper's model.
"""

import numpy as np

from proofs.cases import (NETWORK_SIZE_MAX_N, SEARCH_RHO, all_corrected_hold, bound_case,
                          corrected_phrase,
                          decide_tails, drop_search_failures, final_bound_cases, fmt_exponent,
                          largest_growth, output_case_at, output_key, searched_beyond,
                          tail_coverage, tail_summary, tail_verdict_cases)
from proofs import bound_proofs
from proofs.cases import argument_from, ratio
from proofs.theorem2 import (FACTORIZATION_FACTOR, FACTORIZATION_S, HINF_AGREEMENT,
                             NORM_REL_ERROR, _failure_case, _hyp_not_applicable, _hypotheses,
                             _res, _specs, _worst_ratio, agent, hinf_scaled, loop_h2,
                             observer_hinf, original_h2, per_case, resolve)
from verify import claims
from verify.claims import Case, Rigor, Verdict
from verify.core.errors import VerifyError
from verify.core.tolerances import EPS


# ---------------------------------------------------------------------------------------------
# thm2.tweinf


def tweinf_case(ws, graph, rho, spec, scale=1.0, network=True):
    """||T_{w e-bar}||_Hinf against ||L-bar|| ||Pi|| / rho (``scale`` multiplies the right
    side: a negative control). ``network``: also compute the norm at network size, the
    second method (on the selection's cases; the search ladder relies on the exact
    factorization alone, which those cases confirm)."""
    try:
        delta, how, _ = resolve(ws, rho, spec)
        g = observer_hinf(ws, rho, delta)
    except VerifyError as exc:
        return _failure_case(graph.name, rho, spec, exc)
    Lbar = np.asarray(graph.reduced_laplacian(), float)
    Pi = np.asarray(graph.pi(), float)
    s = float(np.linalg.norm(Lbar @ Pi, 2))
    rhs = scale * float(np.linalg.norm(Lbar, 2) * np.linalg.norm(Pi, 2)) / rho
    lo, hi = s * g.lower * (1 - NORM_REL_ERROR), s * g.upper * (1 + NORM_REL_ERROR)
    case = bound_case(graph.name, rho, ((lo + hi) / 2, lo, hi), rhs, NORM_REL_ERROR * rhs,
                      extra={"delta_spec": spec, "delta_how": how, "norm_LbarPi": s,
                             "hinf_G_o": g.summary(), "rho_hinf_G_o": rho * g.upper,
                             "sharper_bound_LbarPi_over_rho": s / rho})
    case.delta = delta
    case.extra["reason"] = (f"||T_we||_Hinf in [{lo:.6g}, {hi:.6g}] vs ||L-bar|| ||Pi|| / rho "
                            f"= {rhs:.6g} (ratio {ratio(hi, rhs):.3g}); rho ||G_o||_Hinf = "
                            f"{rho * g.upper:.4g}")
    if network and graph.N - 1 <= NETWORK_SIZE_MAX_N:
        try:
            net = ws.memo(("thm2.hinf_Twe", graph.key, rho, delta), lambda: hinf_scaled(
                np.kron(np.eye(graph.N - 1), agent(ws, rho, delta)["Ao"]),
                np.kron(Lbar @ Pi, ws.model.E), np.eye((graph.N - 1) * ws.model.n), ws.tol))
        except VerifyError as exc:
            case.extra["network_size"] = {"error": str(exc)}
        else:
            w = HINF_AGREEMENT
            agree = net.lower * (1 - w) <= hi and lo <= net.upper * (1 + w)
            case.extra["network_size"] = {"lower": net.lower, "upper": net.upper,
                                          "agrees_with_factorization": bool(agree)}
            if not agree and case.verdict in (Verdict.HOLDS, Verdict.VIOLATED):
                # two methods that disagree decide nothing, either way
                case.verdict = Verdict.INCONCLUSIVE
                case.extra["reason"] = (f"network-size H-infinity [{net.lower:.6g}, "
                                        f"{net.upper:.6g}] disagrees with the factorization "
                                        f"[{lo:.6g}, {hi:.6g}]")
    return case


def _tweinf_ladder(ws, cases):
    """The delta = auto cases of each graph on the selection and the ladder SEARCH_RHO (the
    ladder's rungs not in the selection are evaluated and added to ``cases``)."""
    groups = {}
    have = {(c.graph, c.rho) for c in cases if c.extra.get("delta_spec") == "auto"}
    for graph in ws.graphs:
        if _hypotheses(ws, graph, disturbance=True):
            continue
        for rho in SEARCH_RHO:
            if (graph.name, rho) not in have:
                case = tweinf_case(ws, graph, rho, "auto", network=False)
                case.extra["origin"] = "search"
                cases.append(case)
        groups[(graph.name, "e-bar")] = [c for c in cases if c.graph == graph.name
                                         and c.extra.get("delta_spec") == "auto"
                                         and c.lhs is not None]
    return groups


@claims.claim(
    "thm2.tweinf",
    ref="proof of Theorem 2, (tweinf)",
    statement="||T_{w e-bar}||_Hinf <= ||L-bar|| ||Pi|| / rho for rho >= 1.",
    uses=("thm2.V0",))
def thm2_tweinf(ws):
    cases = per_case(ws, tweinf_case)
    groups = _tweinf_ladder(ws, cases)
    by_name = {g.name: g for g in ws.graphs}
    decisions = decide_tails(cases, groups, 1.0,
                             lambda key, rho: tweinf_case(ws, by_name[key[0]], rho, "auto",
                                                          network=False))
    v0 = (getattr(ws, "results", None) or {}).get("thm2.V0")
    covered = v0 is not None and v0.verdict is Verdict.HOLDS
    cases.extend(tail_verdict_cases(decisions, covered=covered))
    cases, failures = drop_search_failures(cases)
    for case in cases:
        if case.graph in by_name and case.verdict is not Verdict.NOT_APPLICABLE:
            bound_proofs.tweinf_proof(ws, by_name[case.graph], case)
    both = [c for c in cases if "agrees_with_factorization" in c.extra.get("network_size", {})]
    rho_go = [c.extra["rho_hinf_G_o"] for c in cases if "rho_hinf_G_o" in c.extra]
    details = {"worst_ratio": _worst_ratio(cases),
               "network_size_cases": len(both),
               "network_size_agrees_everywhere": all(
                   c.extra["network_size"]["agrees_with_factorization"] for c in both),
               "rho_hinf_G_o_range": [min(rho_go), max(rho_go)] if rho_go else None,
               "tail": tail_summary(decisions), "searched_beyond": searched_beyond(ws, decisions),
               "search_failures": failures,
               "every_rho": "the V0 dissipation argument (thm2.V0) gives (tweinf) at every rho "
                            "for which (arespecial3) has a solution Q_rho > 0; its steps are "
                            "checked per case there"}
    w = details["worst_ratio"]
    every_rho = ("every rho >= 1 and delta with a solution Q_rho > 0 of (arespecial3) by "
                 "thm2.V0's dissipation inequality, integrated from V0(0) = 0 with V0 >= 0: "
                 "rho^2 ||e-bar||^2 <= ||L-bar||^2 ||Pi||^2 ||w||^2")
    res = _res(
        ws, "thm2.tweinf", cases, Rigor.NUMERICAL,
        method="H-infinity intervals (Hamiltonian iteration after exact power-of-two "
               "scalings) of G_o = (sI - A_o)^-1 E times ||L-bar Pi|| (the exact Kronecker "
               "factorization T_we = (L-bar Pi) kron G_o), and directly at network size for "
               f"N - 1 <= {NETWORK_SIZE_MAX_N}",
        coverage=(f"{len(ws.graphs)} graph(s) x {len(_specs(ws))} (rho, delta) case(s) with "
                  "rho >= 1 and the ladder 1..1e6 at delta = auto; " + (every_rho + " (the "
                  "ladder's fitted rate a cross-check: details.tail)" if covered else
                  tail_coverage(ws, decisions, "beyond the ladder").split("; ", 1)[-1])),
        holds_reason=(f"below ||L-bar|| ||Pi|| / rho on every case (largest ratio "
                      f"{w['ratio']:.3g} at {w['graph']}, rho = {w['rho']:g}); rho ||G_o|| in "
                      f"[{min(rho_go):.4g}, {max(rho_go):.4g}]; network size and factorization "
                      f"agree on {len(both)} case(s)") if w else "",
        details=details)
    return bound_proofs.certify_bound_result(res, cases, argument_from(
        ws, ("thm2.V0",), every_rho))


# ---------------------------------------------------------------------------------------------
# thm2.bound_W


def factorization_check(ws, graph, rho, delta, s_values=FACTORIZATION_S):
    """T_{w x-bar}(s) = T3^-1 (I kron B) T0(s) at a few s, T0 = Pi kron X + rho^2 (I kron B'P)
    T2^-1 T_we + rho (I kron B'P) T2^-1 (Pi kron BX), T_we = T1^-1 (L-bar Pi kron E): the
    left side from the sync-error realization, the right from the proof's blocks."""
    m, a = ws.model, agent(ws, rho, delta)
    n, k = m.n, graph.N - 1
    Lbar = np.asarray(graph.reduced_laplacian(), float)
    Pi = np.asarray(graph.pi(), float)
    red = ws.loop("partial", graph, rho, delta).sync_error
    Ik, I = np.eye(k), np.eye(k * n)
    BtP = m.B.T @ a["P"]
    A2 = np.kron(Ik, m.A) - rho * np.kron(Lbar, np.eye(n))
    points, ok = [], True
    for s in s_values:
        lhs = red.C @ np.linalg.solve(s * np.eye(red.order) - red.A, red.B)
        T3 = s * I - np.kron(Ik, a["A3"])
        T2 = s * I - A2
        T1 = s * I - np.kron(Ik, a["Ao"])
        Twe = np.linalg.solve(T1, np.kron(Lbar @ Pi, m.E))
        T0 = (np.kron(Pi, a["X"]) + rho**2 * np.kron(Ik, BtP) @ np.linalg.solve(T2, Twe)
              + rho * np.kron(Ik, BtP) @ np.linalg.solve(T2, np.kron(Pi, m.B @ a["X"])))
        rhs = np.linalg.solve(T3, np.kron(Ik, m.B) @ T0)
        rel = float(np.linalg.norm(lhs - rhs) / np.linalg.norm(lhs))
        band = FACTORIZATION_FACTOR * EPS * float(np.linalg.cond(s * np.eye(red.order) - red.A))
        points.append({"s": str(s), "relative_difference": rel, "band": band,
                       "holds": rel <= band})
        ok &= rel <= band
    return {"graph": graph.name, "rho": rho, "delta": delta, "holds": bool(ok),
            "points": points,
            "statement": "T_{w x-bar} = T3^-1 (I kron B) T0 (E = BX with X = B^+ E)"}


def bound_W_pair(ws, graph, rho, spec, origin, scale=1.0):
    """The x-bar and largest-pair cases of thm2.bound_W at one (rho, delta spec); raises the
    workspace's VerifyError where delta, Q_rho or the H2 norm cannot be had."""
    const = ws.constants(graph)
    rhs = scale * const["W"] / rho
    corrected = const["W_corrected"] / np.sqrt(rho)
    delta, how, _ = resolve(ws, rho, spec)
    h2 = loop_h2(ws, graph, rho, delta)
    case, pair = final_bound_cases(
        graph, rho, h2, ws.model.n, rhs, corrected, "W", const["W"],
        extra={"delta_spec": spec, "delta_how": how, "origin": origin},
        rhs_low=scale * const["W_lower"] / rho if "W_lower" in const else None)
    case.delta = pair.delta = delta
    if origin not in ("search", "tail"):
        case.extra["original_coordinates"] = original_h2(ws, graph, rho, delta)
    return case, pair


def bound_W_cases(ws, scale=1.0):
    """H2 of x-bar and of the largest pairwise difference against W / rho (``scale``
    multiplies the bound: a negative control), on the selection and the search ladder.

    Returns
    -------
    cases, groups
        ``groups`` maps (graph, output) to the cases at delta = auto (the ladder the tail
        decision fits on)."""
    cases, groups = [], {}
    for graph in ws.graphs:
        failing = _hypotheses(ws, graph, disturbance=True)
        if failing:
            cases.append(_hyp_not_applicable(graph, None, None, failing))
            continue
        for rho, spec, origin in _specs(ws, search=True):
            try:
                pair = bound_W_pair(ws, graph, rho, spec, origin, scale)
            except VerifyError as exc:
                case = _failure_case(graph.name, rho, spec, exc,
                                     rhs=scale * ws.constants(graph)["W"] / rho)
                case.extra.update({"origin": origin, "output": "x-bar", "h2_failed": True})
                cases.append(case)
                continue
            bound_proofs.final_bound_proof(ws, graph, list(pair), "W", "partial", pair[0].delta,
                                           scale)
            cases.extend(pair)
            if spec == "auto":
                for c in pair:
                    groups.setdefault((graph.name, output_key(c)), []).append(c)
    return cases, groups


def _trust_ranges(ws, cases):
    """Per graph: the rho at which the H2 was computed (block-triangular coordinates), where
    float64 failed, and where the original coordinates (x-bar, x-tilde, chi-bar) were also
    trustworthy, with the largest relative difference between the two."""
    out = {}
    for g in ws.graphs:
        mine = [c for c in cases if c.graph == g.name and c.rho is not None
                and c.extra.get("output", "").startswith("x-bar")]
        ok = sorted({c.rho for c in mine if not c.extra.get("h2_failed")})
        failed = [{"rho": c.rho, "reason": c.extra.get("reason")} for c in mine
                  if c.extra.get("h2_failed")]
        orig = [c for c in mine if c.extra.get("original_coordinates", {}).get("trustworthy")]
        diffs = [abs(c.extra["original_coordinates"]["value"] - c.lhs) / c.lhs for c in orig]
        untrusted = sorted({c.rho for c in mine if "original_coordinates" in c.extra and not
                            c.extra["original_coordinates"]["trustworthy"]})
        out[g.name] = {
            "block_triangular_rho": ok, "untrustworthy": failed,
            "trustworthy_up_to": max(ok) if ok else None,
            "original_coordinates_trustworthy_rho": sorted({c.rho for c in orig}),
            "original_coordinates_untrustworthy_rho": untrusted,
            "original_vs_block_triangular_max_relative_difference": max(diffs, default=None)}
    return out


def _factorization(ws):
    """The factorization check on the first graph (N <= cap) and case that resolve."""
    for g in ws.graphs:
        if g.N > NETWORK_SIZE_MAX_N or _hypotheses(ws, g, disturbance=True):
            continue
        for rho, spec, _ in _specs(ws):
            try:
                delta, _, _ = resolve(ws, rho, spec)
            except VerifyError:
                continue
            return ws.memo(("thm2.factorization", g.key, rho, delta),
                            lambda: factorization_check(ws, g, rho, delta))
    return None


@claims.claim(
    "thm2.bound_W",
    ref="Theorem 2 (mainthm4), end of the proof: ||T_{w(x_i - x_j)}||_H2 < W / rho",
    statement="||T_{w x-bar}||_H2 < W / rho (and for the pairwise x_i - x_j) for rho >= 1, "
              "W = ||P^-1|| ||Pi|| (||Pi|| ||X||^2 + W2 ||B'P|| ||L-bar|| + W2 ||B'P|| ||BX||).",
    uses=("thm2.tweinf", "thm1.h2_T3_PiBX", "thm1.h2_T3_B", "thm1.W2", "thm2.sync"))
def thm2_bound_W(ws):
    cases, groups = bound_W_cases(ws)
    decisions = decide_tails(cases, groups, 1.0, output_case_at(
        ws, lambda g, rho: bound_W_pair(ws, g, rho, "auto", "tail")))
    by_name = {g.name: g for g in ws.graphs}
    for case in cases:
        if case.extra.get("origin") == "tail" and "proof" not in case.extra \
                and case.lhs is not None and case.graph in by_name:
            bound_proofs.final_bound_proof(ws, by_name[case.graph], [case], "W", "partial",
                                           case.delta)
    cases.extend(tail_verdict_cases(decisions))
    cases, failures = drop_search_failures(cases)
    corrected_ok = all_corrected_hold(cases)
    fact = _factorization(ws)
    if fact is not None and not fact["holds"]:
        cases.append(Case(fact["graph"], fact["rho"], fact["delta"], None, None,
                          Verdict.INCONCLUSIVE, extra={
                              "reason": "the proof's factorization T_{w x-bar} = T3^-1 (I kron"
                                        " B) T0 is not reproduced beyond its rounding band"}))
    details = {
        "constants": {g.name: ws.constants(g) for g in ws.graphs
                      if not _hypotheses(ws, g, disturbance=True)},
        "worst_ratio": _worst_ratio(cases), "ratio_growth_exponent": largest_growth(decisions),
        "tail": tail_summary(decisions), "searched_beyond": searched_beyond(ws, decisions),
        "search_failures": failures,
        "corrected_statement": "||T_{w x-bar}||_H2 < W_c / sqrt(rho), W_c = ||Pi|| "
                               "sqrt((N-1) tr(P^-1)) (||X|| + W2 ||B'P|| (||L-bar|| + ||BX||))",
        "corrected_holds_on_every_case": corrected_ok,
        "factorization": fact, "trustworthy_rho": _trust_ranges(ws, cases)}
    w = details["worst_ratio"]
    growth = details["ratio_growth_exponent"]
    res = _res(
        ws, "thm2.bound_W", cases, Rigor.NUMERICAL,
        method="true H2 norms (Gramian with its error bound for the float loop, in the "
               "proof's block-triangular coordinates) of x-bar and of the largest pairwise "
               "difference against W / rho, W from W2's upper value; the original coordinates "
               "(x-bar, x-tilde, chi-bar) as a second computation on the selection's cases "
               "where float64 decides there; the tail by the fitted decay rate at delta = "
               "auto; then both sides enclosed in ball arithmetic on the loop of the enclosed "
               "P and Q_rho (the float bound leaves out Q_rho's own error, which the "
               "enclosure covers)",
        coverage=tail_coverage(ws, decisions, f"{len(ws.graphs)} graph(s) x the selection's "
                               "rho >= 1 and the ladder 1..1e6 at delta = auto, 2 outputs"),
        holds_reason=f"below W / rho on every case and in the tail; the largest ratio is "
                     f"{w['ratio']:.3g}" if w else "", details=details)
    details["certified_constants"] = {g.name: ws.constants_certified(g).summary()
                                      for g in ws.graphs
                                      if not _hypotheses(ws, g, disturbance=True)}
    bound_proofs.certify_bound_result(res, cases, {
        "proved": False, "reason": "rho beyond the ladder: the fitted rate of the tail "
                                   "(verify.claims.tail), in floating point"})
    if res.verdict is Verdict.VIOLATED:
        crossings = ", ".join(f"{k}: {d['crossing_rho']:.3g}" for k, d in details["tail"].items()
                              if d.get("crossing_rho"))
        res.reason = (f"{res.reason}. The ratio H2 / (W/rho) grows like rho^"
                      f"{fmt_exponent(growth)} (largest {w['ratio']:.3g} at {w['graph']}, rho = "
                      f"{w['rho']:g}): the H2 norm decays like rho^-1/2, not rho^-1; predicted "
                      f"crossings {crossings}; corrected: {details['corrected_statement']} "
                      f"({corrected_phrase(cases)})")
    return res


# ---------------------------------------------------------------------------------------------
# thm2.almost


def auto_series(ws, graph):
    """(rho, ||T_{w x-bar}||_H2) at delta = auto over the geometric ladder SEARCH_RHO, and the
    rho where it could not be computed (with why)."""
    series, skipped = [], []
    for rho in SEARCH_RHO:
        try:
            delta, _, _ = resolve(ws, rho, "auto")
            series.append((rho, loop_h2(ws, graph, rho, delta).value))
        except VerifyError as exc:
            skipped.append({"rho": rho, "reason": str(exc)})
    return series, skipped
