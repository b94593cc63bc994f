"""The stochastic reading of the H2 norm, and the Numerical example's "rho decreases it".

``stoch.rms_equals_h2``. The Introduction and the Problem formulation rest the paper on one
identity: under linear protocols, with every agent's disturbance w_i white noise of unit power
spectral density, the stochastic RMS norm of the synchronization error is the H2 norm of the
transfer function from w to it: lim E[z'z] = ||T_wz||_H2^2. It holds for any linear system
whose state matrix is Hurwitz (the stationary covariance is the controllability Gramian X, and
E[z'z] = tr(C X C')). The check is independent of the Gramian's algebra: the sync-error loop
(the proof's block-triangular coordinates, the realization the norms use, output x-bar) is
simulated as an SDE by exact discretization (verify.numerics.simulate: Van Loan's integral, no step
error on the stiff high-gain loop) and E[z'z] is estimated by Monte Carlo with its standard
error, for z = x-bar (stacked, node N as reference) and z = x_i - x_j (the pair with the
largest pairwise H2 norm). Replicas start from N(0, X): where X is the stationary covariance
the estimate is unbiased at every time; where it is not (a wrong Gramian, a wrong intensity),
the paths relax to the true covariance within a few decay times and the time average over
``HORIZON_STEPS`` steps of ``STEP_DECAY_TIMES`` decay times each is biased. The identity
X = Phi X Phi' + Q_h (the discrete stationary equation) is checked on every case as well.

Which hypotheses. The identity needs a protocol (P of (arespecial), hence (A, B)
stabilizable: ``cond.stabilizable``, the one hypothesis it is gated on) and a stationary sync
error, i.e. a Hurwitz sync-error loop, which every case certifies itself (the Lyapunov
certificate behind ws.h2). It does not rest on the theorems' other conditions (im E in im B,
minimum phase, eig(A) in the closed left half plane: a loop that is Hurwitz anyway has its
RMS equal to its H2 norm), nor on thm1.sync or thm2.sync being decided for every rho, so it
uses neither. A graph without a directed spanning tree, a rho where the loop is certified
unstable, or an explicit delta without admissible Q_rho has no stationary sync error (or no
Protocol 2): not_applicable for that case, with the reason. The example claim uses Protocol 2
only, so it rests on ``cond.stabilizable`` and ``cond.detectable`` (Q_rho).

``example.h2_decreases_in_rho``. The Numerical example: "by increasing rho, one can decrease
the impact of disturbances on synchronization error": at the paper's cases (Protocol 2,
delta = 0.0004, rho = 4 < 6 < 10) ||T_{w x-bar}||_H2, and the largest pairwise norm, decrease
strictly, decided on the enclosures of the Gramian's error bound.

References
----------
.. [1] K. J. Astrom, "Introduction to Stochastic Control Theory", Academic Press 1970, ch. 3
   and 5 (stationary covariance of linear SDEs; the H2 norm as output variance).
"""

import zlib

import numpy as np

from proofs import bound_proofs
from proofs.cases import NETWORK_SIZE_MAX_N, certify_result, mark_proof
from verify import claims
from verify.numerics import conditions, simulate
from verify.claims import Case, Rigor, Verdict, workspace
from verify.core.errors import NotApplicableError, UntrustworthyError, VerifyError
from verify.systems.model import is_builtin
from verify.systems.protocols import pairwise_selector
from verify.claims.records import pairwise_max

# A case holds when |estimate - H2^2| plus the H2 error bound is within HOLD_SE standard
# errors, is violated when it exceeds VIOLATION_SE standard errors after subtracting the error
# bound, and is inconclusive in between (3 SE: two-sided p ~ 0.003 per case; 5 SE: ~ 6e-7).
HOLD_SE = 3.0
VIOLATION_SE = 5.0
# Monte Carlo size: independent replicas (columns), steps per replica, and the step in units
# of the slowest decay time 1 / a (a = -max Re eig): samples one decay time apart are nearly
# uncorrelated for z'z (autocorrelation ~ e^-2), so the horizon of HORIZON_STEPS decay times
# gives ~ REPLICAS * HORIZON_STEPS effective samples (relative standard error ~ 2 %), and a
# start covariance that is not stationary weighs ~ 1 / HORIZON_STEPS in the time average.
REPLICAS = 128
HORIZON_STEPS = 32
STEP_DECAY_TIMES = 1.0
# On a selection without the paper's cases: at most this many (rho, delta) cases, the first
# of the selection (the claim stays cheap on a user's sweep).
MAX_RHO_CASES = 3
# example.h2_decreases_in_rho compares consecutive rho: it needs at least this many
MIN_RHO_COMPARED = 2
# unit intensity: E[dW dW'] = I dt, the paper's "white noise with unit power spectral density"
UNIT_INTENSITY = 1.0
PROTOCOLS = ("partial", "full")
PROTOCOL_NAMES = {"partial": "Protocol 2", "full": "Protocol 1"}

TOLERANCES = {"hold_se": HOLD_SE, "violation_se": VIOLATION_SE, "replicas": REPLICAS,
              "horizon_steps": HORIZON_STEPS, "step_decay_times": STEP_DECAY_TIMES,
              "max_rho_cases": MAX_RHO_CASES, "network_size_max_n": NETWORK_SIZE_MAX_N,
              "van_loan_norm": simulate.VAN_LOAN_NORM,
              "stationarity_factor": simulate.STATIONARITY_FACTOR}


# ---------------------------------------------------------------------------------------------
# which cases


def rms_specs(ws):
    """(rho, delta spec, origin) the claims run on: the selection's paper cases when present,
    else its first MAX_RHO_CASES distinct (rho, delta) cases."""
    seen, paper, first = set(), [], []
    for c in ws.selection.cases:
        if (c.rho, c.delta) in seen:
            continue
        seen.add((c.rho, c.delta))
        (paper if c.origin == "paper" else first).append((c.rho, c.delta, c.origin))
    return paper if paper else first[:MAX_RHO_CASES]


def case_seed(seed, graph, protocol, index):
    """The seed of one case's draws: the selection's seed, the graph's content, the protocol
    and the case's index, mixed by numpy's SeedSequence (independent streams per case)."""
    words = [int(seed), zlib.crc32(str(graph.key).encode()), PROTOCOLS.index(protocol),
             int(index)]
    return int(np.random.SeedSequence(words).generate_state(1)[0])


# ---------------------------------------------------------------------------------------------
# one case


def _base(protocol, spec, origin):
    return {"protocol": protocol, "protocol_name": PROTOCOL_NAMES[protocol],
            "delta_spec": spec, "origin": origin}


def _failed(graph, rho, delta, verdict, reason, extra):
    return [Case(graph.name, rho, delta, None, None, verdict, extra={**extra, "reason": reason})]


def _admissible_delta(ws, protocol, rho, spec):
    """delta of a case (None for Protocol 1); raises NotApplicableError when no Q_rho > 0
    exists at an explicit delta."""
    if protocol != "partial":
        return None
    delta, _ = ws.delta_for(rho, spec)
    ws.Q(rho, delta)
    return delta


def _stationary(ws, protocol, graph, rho, spec):
    """delta of a case; raises NotApplicableError when it has no stationary sync error (no
    admissible Q_rho at an explicit delta, or a certified unstable loop). Structured beyond
    the dense cap: no dense matrix is built."""
    delta = _admissible_delta(ws, protocol, rho, spec)
    cert = ws.certificate(protocol, graph, rho, delta)
    if cert.status == "unstable":
        raise NotApplicableError(
            f"the sync-error loop is certified unstable ({cert.unstable_count} mode(s)): no "
            "stationary synchronization error, the RMS norm is unbounded")
    return delta


def _stable_loop(ws, protocol, graph, rho, spec):
    """(delta, loop, h2) of a case to simulate (see _stationary); the simulation is dense."""
    if graph.N > NETWORK_SIZE_MAX_N:
        _admissible_delta(ws, protocol, rho, spec)   # no admissible Q_rho is said first
        raise UntrustworthyError(f"N = {graph.N} > {NETWORK_SIZE_MAX_N}: beyond the network-"
                                 "size cap of the dense simulation")
    delta = _stationary(ws, protocol, graph, rho, spec)
    return delta, ws.loop(protocol, graph, rho, delta), ws.h2(protocol, graph, rho, delta)


def _outputs(h2, loop):
    """[(name, C, H2 enclosure (value, lower, upper))] for x-bar and the largest pair."""
    red = loop.proof
    (i, j), value, lo, hi, _, _ = pairwise_max(h2, loop.N, loop.n)
    S = pairwise_selector(i, j, loop.N, loop.n)
    Cp = S @ red.C
    return [("x-bar (stacked)", red.C, (h2.value, h2.lower, h2.upper)),
            (f"pair ({i}, {j})", Cp, (value, lo, hi))]


def gramian_error(h2):
    """A bound on ||X - X_true||_2 from the H2 result: |D| <= r Y / (1 - r_cert)
    (verify.numerics.norms)."""
    cert = h2.certificate
    return float(h2.residual * np.linalg.norm(np.asarray(cert.Y, float), 2)
                 / (1 - cert.residual))


def decide(estimate, se, exact, exact_error, stationary):
    """Verdict of E[z'z] = H2^2 from the estimate and its standard error: holds within
    HOLD_SE standard errors (the H2 error added), violated beyond VIOLATION_SE (the H2 error
    subtracted), inconclusive between; a failing stationarity identity never holds."""
    dev = abs(estimate - exact)
    if not se > 0:
        return Verdict.INCONCLUSIVE, "zero standard error: the estimate carries no spread"
    if dev - exact_error > VIOLATION_SE * se:
        return Verdict.VIOLATED, f"off by {dev / se:.1f} standard errors"
    if dev + exact_error <= HOLD_SE * se and stationary:
        return Verdict.HOLDS, f"within {dev / se:.2f} standard errors"
    if not stationary:
        return Verdict.INCONCLUSIVE, ("the discrete stationary identity X = Phi X Phi' + Q_h "
                                      "fails beyond its band: Gramian and discretization "
                                      "disagree")
    return Verdict.INCONCLUSIVE, (
        f"off by {dev / se:.3f} standard errors, {(dev + exact_error) / se:.3f} with the H2 "
        f"norm's error bound added: between {HOLD_SE:g} (holds) and {VIOLATION_SE:g} "
        "(violated), not decided")


def _mc_case(graph, rho, delta, name, enclosure, mc, j, base):
    value, lo, hi = enclosure
    exact, exact_err = value**2, (hi**2 - lo**2) / 2
    est, se = float(mc.estimates[j]), float(mc.standard_errors[j])
    verdict, why = decide(est, se, exact, exact_err, mc.stationarity["holds"])
    z = (est - exact) / se if se > 0 else None
    extra = {**base, "output": name, "se": se, "z": z, "replicas": mc.replicas,
             "steps": mc.steps, "h": mc.h, "horizon": mc.horizon, "seed": mc.seed,
             "intensity": mc.intensity, "h2": value, "h2_error_squared": exact_err,
             "h2_error_over_se": exact_err / se if se > 0 else None,
             "stationarity": mc.stationarity,
             "reason": f"{base['protocol_name']}, {name}: E[z'z] = {est:.5g} +- {se:.2g} (MC) vs "
                       f"H2^2 = {exact:.5g}: {why}"}
    return Case(graph.name, rho, delta, est, exact, verdict, lhs_enclosure=[est - se, est + se],
                rhs_enclosure=[lo**2, hi**2], extra=extra)


def rms_cases_at(ws, graph, protocol, rho, spec, origin, seed, intensity=UNIT_INTENSITY):
    """The two cases (x-bar, largest pair) of one graph, protocol and rho.

    ``intensity`` is the simulated noise's (1 in the claim; another value is a negative
    control: the estimate then tracks intensity * H2^2)."""
    base = _base(protocol, spec, origin)
    try:
        delta, loop, h2 = _stable_loop(ws, protocol, graph, rho, spec)
    except NotApplicableError as exc:
        return _failed(graph, rho, None, Verdict.NOT_APPLICABLE, f"hypothesis fails: {exc}",
                       base)
    except VerifyError as exc:
        return _failed(graph, rho, None, Verdict.INCONCLUSIVE, str(exc), base)
    outs = _outputs(h2, loop)
    red = loop.proof
    try:
        h = STEP_DECAY_TIMES / simulate.slowest_decay_rate(red.A)
        mc = simulate.monte_carlo_second_moment(
            red.A, red.B, [C for _, C, _ in outs], np.asarray(h2.gramian, float), h,
            HORIZON_STEPS, REPLICAS, seed, intensity=intensity, gramian_error=gramian_error(h2))
    except VerifyError as exc:
        return _failed(graph, rho, delta, Verdict.INCONCLUSIVE, f"simulation: {exc}", base)
    return [_mc_case(graph, rho, delta, name, enc, mc, j, base)
            for j, (name, _, enc) in enumerate(outs)]


def rms_cases(ws, intensity=UNIT_INTENSITY):
    """Every case of stoch.rms_equals_h2 on the selection (see rms_specs)."""
    cases = []
    for graph in ws.graphs:
        tree = conditions.spanning_tree(graph)
        for index, (rho, spec, origin) in enumerate(rms_specs(ws)):
            for protocol in PROTOCOLS:
                if tree.holds is False:
                    cases += _failed(graph, rho, None, Verdict.NOT_APPLICABLE,
                                     "hypothesis fails: " + tree.reason + " (no stationary "
                                     "synchronization error)", _base(protocol, spec, origin))
                    continue
                seed = case_seed(ws.selection.seed, graph, protocol, index)
                cases += rms_cases_at(ws, graph, protocol, rho, spec, origin, seed, intensity)
    return cases


def _se_margin(cases):
    """HOLD_SE - (|deviation| + H2 error) / SE at the worst case: positive when every case is
    within HOLD_SE standard errors (absolute, in standard errors)."""
    vals = [HOLD_SE - (abs(c.lhs - c.rhs) + c.extra["h2_error_squared"]) / c.extra["se"]
            for c in cases if c.lhs is not None and c.extra.get("se")]
    return min(vals) if vals else None


@claims.claim(
    "stoch.rms_equals_h2",
    ref="Introduction and Problem formulation: 'under linear protocols the stochastic RMS norm "
        "of synchronization error is the H2 norm of the transfer function from disturbance to "
        "the synchronization error'; Notations: the H2 norm as the RMS of the output under "
        "unit white noise",
    statement="With unit-intensity white noise w_i on every agent, the stationary mean square "
              "E[z'z] of the synchronization error (z = x-bar stacked, and z = x_i - x_j) "
              "equals ||T_wz||_H2^2, for Protocol 1 and Protocol 2, wherever the sync-error "
              "loop is Hurwitz.",
    uses=("cond.stabilizable",))
def stoch_rms_equals_h2(ws):
    cases = rms_cases(ws)
    specs = rms_specs(ws)
    res = claims.summarize_cases(
        claims.REGISTRY["stoch.rms_equals_h2"], cases, Rigor.NUMERICAL,
        method=f"Monte Carlo of the sync-error SDE (proof's block-triangular coordinates) by "
               f"exact discretization (Van Loan on a short sub-step, then exact doublings): "
               f"{REPLICAS} independent replicas from N(0, X), time average of z'z over "
               f"{HORIZON_STEPS} steps of {STEP_DECAY_TIMES:g} slowest decay time(s); holds "
               f"within {HOLD_SE:g} SE (H2 error bound added), violated beyond "
               f"{VIOLATION_SE:g} SE; the discrete stationary identity X = Phi X Phi' + Q_h "
               "checked on every case",
        coverage=f"{len(ws.graphs)} graph(s) x {len(specs)} rho x {len(PROTOCOLS)} protocols "
                 f"x 2 outputs (x-bar, largest pair), {REPLICAS} replicas x {HORIZON_STEPS} "
                 f"steps each, seed {ws.selection.seed}",
        tol=ws.tol,
        holds_reason=f"every Monte Carlo estimate is within {HOLD_SE:g} standard errors of "
                     "H2^2 (margin: standard errors to spare at the worst case)",
        margin_kind="absolute",
        details={"seed": ws.selection.seed, "rho_cases": [list(s) for s in specs]})
    res.margin = _se_margin(cases)
    res.tolerance = {**res.tolerance, "stochastic": TOLERANCES}
    return res


# ---------------------------------------------------------------------------------------------
# example.h2_decreases_in_rho


def decrease_specs(ws):
    """The paper's cases sorted by rho, else the selection's distinct (rho, delta), sorted."""
    seen, paper, rest = set(), [], []
    for c in ws.selection.cases:
        if (c.rho, c.delta) not in seen:
            seen.add((c.rho, c.delta))
            (paper if c.origin == "paper" else rest).append((c.rho, c.delta, c.origin))
    return sorted(paper if paper else rest, key=lambda s: s[0])


def _norms_at(ws, graph, rho, spec):
    """{"x-bar": (value, lo, hi), "pair": (value, lo, hi, (i, j))} and delta, Protocol 2."""
    delta = _stationary(ws, "partial", graph, rho, spec)
    h2 = ws.h2("partial", graph, rho, delta)   # structured beyond the dense cap
    (i, j), value, lo, hi, _, _ = pairwise_max(h2, graph.N, ws.model.n)
    return delta, {"x-bar (stacked)": (h2.value, h2.lower, h2.upper),
                   "largest pair": (value, lo, hi, f"pair ({i}, {j})")}


def _decrease_case(graph, small, large, output, scale=1.0):
    """lhs = H2 at the larger rho (times ``scale``: a negative control), rhs = H2 at the
    smaller; holds when the upper end of lhs is below the lower end of rhs."""
    (r0, d0, n0, _), (r1, d1, n1, _) = small, large
    v1, lo1, hi1 = (scale * x for x in n1[output][:3])
    v0, lo0, hi0 = n0[output][:3]
    verdict = (Verdict.HOLDS if hi1 < lo0 else Verdict.VIOLATED if lo1 > hi0
               else Verdict.INCONCLUSIVE)
    extra = {"output": output, "rho_smaller": r0, "delta_smaller": d0, "rho_larger": r1,
             "reason": f"{output}: H2 {v1:.6g} at rho = {r1:g} vs {v0:.6g} at rho = {r0:g}"}
    if len(n1[output]) > 3:
        extra["pairs"] = {"larger": n1[output][3], "smaller": n0[output][3]}
    return Case(graph.name, r1, d1, v1, v0, verdict, lhs_enclosure=[lo1, hi1],
                rhs_enclosure=[lo0, hi0], extra=extra)


def decrease_cases(ws, scale=1.0):
    """Consecutive rho of decrease_specs on every graph, x-bar and the largest pair."""
    cases, specs = [], decrease_specs(ws)
    for graph in ws.graphs:
        tree = conditions.spanning_tree(graph)
        if tree.holds is False:
            cases += _failed(graph, None, None, Verdict.NOT_APPLICABLE,
                             "hypothesis fails: " + tree.reason, {})
            continue
        if len(specs) < MIN_RHO_COMPARED:
            cases += _failed(graph, None, None, Verdict.NOT_APPLICABLE,
                             "fewer than two rho in the selection: nothing to compare", {})
            continue
        points = []
        for rho, spec, _ in specs:
            try:
                delta, nrm = _norms_at(ws, graph, rho, spec)
            except NotApplicableError as exc:
                cases += _failed(graph, rho, None, Verdict.NOT_APPLICABLE,
                                 f"hypothesis fails: {exc}", {})
                continue
            except VerifyError as exc:
                cases += _failed(graph, rho, None, Verdict.INCONCLUSIVE, str(exc), {})
                continue
            points.append((rho, delta, nrm, _proved_norms(ws, graph, rho, delta)))
        for small, large in zip(points, points[1:]):
            for out in ("x-bar (stacked)", "largest pair"):
                case = _decrease_case(graph, small, large, out, scale)
                cases.append(_prove_decrease(case, small[3], large[3], out, scale))
    return cases


def _proved_norms(ws, graph, rho, delta):
    """{"x-bar (stacked)": [lo, hi], "largest pair": [lo, hi]} of Protocol 2's loop at one
    case, proved in ball arithmetic (bound_proofs.loop_h2_enclosures, shared with
    thm2.bound_W), or a str saying why there is none."""
    if not ws.certifying:
        return "the proofs are switched off (VERIFY_CERTIFY=0)"
    if ws.structured(graph):
        return f"N = {graph.N}: the Gramian proof is dense"
    P, Q = ws.P_certified(), ws.Q_certified(rho, delta)
    if not (P.proved and Q.proved):
        return "not enclosed: " + (P.reason if not P.proved else Q.reason)
    gram, xbar, pair = bound_proofs.loop_h2_enclosures(ws, graph, P, Q, rho, delta, "partial")
    if gram is None or not xbar.proved or pair is None:
        return ("no float Gramian to start from" if gram is None else
                "the H2 norm is not enclosed: " + (gram.reason if not gram.proved
                                                   else "a pair's Gramian block"))
    return {"x-bar (stacked)": list(xbar.interval), "largest pair": list(pair)}


def _prove_decrease(case, small, large, output, scale):
    """Decide the case again on the proved enclosures: H2 at the larger rho (times scale)
    against H2 at the smaller."""
    missing = next((p for p in (small, large) if isinstance(p, str)), None)
    if missing is not None:
        return mark_proof(case, False, missing)
    lhs = bound_proofs.scaled_enclosure(large[output], float(scale), float(scale))
    return bound_proofs.decide_by_enclosures(case, lhs, small[output],
                                             "both H2 norms enclosed")


@claims.claim(
    "example.h2_decreases_in_rho",
    ref="Numerical example, Case I: 'The results show that by increasing rho, one can "
        "decrease the impact of disturbances on synchronization error'",
    statement="At the example's cases (Protocol 2, delta = 0.0004, rho = 4 < 6 < 10) the H2 "
              "norm of T_{w x-bar}, and the largest pairwise H2 norm, decrease strictly as rho "
              "increases, on each graph.",
    uses=("cond.stabilizable", "cond.detectable"))
def example_h2_decreases_in_rho(ws):
    cases = decrease_cases(ws)
    specs = decrease_specs(ws)
    res = claims.summarize_cases(
        claims.REGISTRY["example.h2_decreases_in_rho"], cases, Rigor.NUMERICAL,
        method="H2 norms of Protocol 2's sync-error loop from the Gramian with its rigorous "
               "error bound (proof's block-triangular coordinates); each consecutive pair of "
               "rho decided on the enclosures",
        coverage=f"{len(ws.graphs)} graph(s) x {max(len(specs) - 1, 0)} consecutive rho "
                 f"pair(s) ({', '.join(f'{s[0]:g}' for s in specs)}) x 2 outputs",
        tol=ws.tol,
        holds_reason="the H2 norm decreases strictly between every consecutive rho, beyond "
                     "the error bounds (margin: relative decrease at the smallest step)")
    res.tolerance = {**res.tolerance, "stochastic": TOLERANCES}
    paper_cases = ([s[0] for s in specs] == list(workspace.PAPER_RHO)
                   and all(s[1] == workspace.PAPER_DELTA for s in specs))
    paper_model = is_builtin(ws.model, "paper")
    paper = paper_cases and paper_model
    if not paper:
        what = ("not the example's model (the paper's triple integrator) nor its cases "
                "(rho = 4, 6, 10 at delta = 0.0004)" if not (paper_model or paper_cases) else
                "not the example's model (the paper's triple integrator)" if paper_cases else
                "not the statement's cases (rho = 4, 6, 10 at delta = 0.0004)")
        res.coverage += f"; {what}: the selection's, so the example itself is not evaluated"
    # the statement is about the example's cases alone: proving each of them proves it
    argument = ({"proved": True, "reason": "the statement is about the example's cases "
                 "(rho = 4, 6, 10 at delta = 0.0004): each consecutive pair is proved"}
                if paper else None)
    return certify_result(res, cases, argument)
