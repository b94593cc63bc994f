"""Theorem 2's dissipation step, thm2.V0: V0 = e-bar'(I kron Q_rho^-1) e-bar along (newsystem3).

Its three steps are checked as the paper writes them: (1) the identity from (arespecial3)
multiplied by Q^-1 (in mpmath on the float Q, and proved from the enclosed Q in ball
arithmetic), (2) Young's inequality as a Gram factorization, (3) the norm product; a strictly
feasible bounded real LMI is the cross-check. The shared case machinery is proofs.theorem2's.
"""

import functools

import numpy as np

from proofs.cases import NETWORK_SIZE_MAX_N, certify_result, mark_proof
from proofs.theorem2 import (CONDITION_IDS, GRAM_FACTOR, NORM_FACTOR, V0_CONGRUENCE_TOL, V0_DPS,
                             V0_IDENTITY_REL_TOL, V0_IDENTITY_VIOLATION,
                             V0_STRICT_GAMMA_FACTOR, _failure_case, _res, _specs, agent,
                             per_case, resolve)
from verify import certify, claims
from verify.certify import certify_loops
from verify.numerics import norms
from verify.claims import Case, Rigor, Verdict
from verify.core.errors import VerifyError
from verify.numerics.lyapunov import balance, norm2_upper
from verify.core.tolerances import EPS


# ---------------------------------------------------------------------------------------------
# thm2.V0


@functools.lru_cache(maxsize=2)
def symbolic_step_one(rho_squared_factor=1):
    """Step (1) for every rho, delta and every symmetric invertible Q solving (arespecial3),
    in sympy's noncommutative matrix algebra (matrix symbols of symbolic sizes n, w, p):

        Q^-1 (Q A' + A Q + EE' - delta^-2 Q C'C Q + rho^2 Q^2) Q^-1
            = (Q^-1 A_o + A_o' Q^-1) + rho^2 I + Q^-1 EE' Q^-1 + delta^-2 C'C,

    A_o = A - delta^-2 Q C'C, A_o' = A' - delta^-2 C'C Q (Q' = Q). The left side is 0 for a
    solution, so Q^-1 A_o + A_o'Q^-1 = -rho^2 I - Q^-1 EE'Q^-1 - delta^-2 C'C exactly.
    ``rho_squared_factor`` scales the rho^2 I of the right side (not 1: a negative control,
    a wrong identity that must not reduce to 0).

    Returns
    -------
    dict
        ``holds`` (sympy reduces the difference to the zero matrix) and the identity.
    """
    import sympy as sp

    n, w, p = sp.symbols("n w p", integer=True, positive=True)
    A, E = sp.MatrixSymbol("A", n, n), sp.MatrixSymbol("E", n, w)
    C, Q = sp.MatrixSymbol("C", p, n), sp.MatrixSymbol("Q", n, n)
    rho, delta = sp.symbols("rho delta", positive=True)
    Qi = Q.I
    are = Q * A.T + A * Q + E * E.T - delta ** -2 * Q * C.T * C * Q + rho ** 2 * Q * Q
    Ao, Ao_t = A - delta ** -2 * Q * C.T * C, A.T - delta ** -2 * C.T * C * Q
    rhs = (Qi * Ao + Ao_t * Qi + rho_squared_factor * rho ** 2 * sp.Identity(n)
           + Qi * E * E.T * Qi + delta ** -2 * C.T * C)
    difference = sp.expand(Qi * are * Qi - rhs)
    return {"holds": difference == sp.ZeroMatrix(n, n),
            "identity": "Q^-1 (arespecial3) Q^-1 = (Q^-1 A_o + A_o'Q^-1) + rho^2 I + "
                        "Q^-1 EE'Q^-1 + delta^-2 C'C, for symbolic A (n x n), E (n x w), "
                        "C (p x n), invertible symmetric Q",
            "method": "sympy noncommutative matrix expressions of symbolic size, expanded"}


#: Why V0's inequality holds at every (rho, delta) where (arespecial3) has a solution
#: Q_rho > 0, once step (1) is proved symbolically: (2) 2 a'b <= |a|^2 + |b|^2 with
#: a = (I kron E'Q^-1) e-bar, b = (L-bar Pi kron I) w; (3) ||L-bar Pi|| <= ||L-bar|| ||Pi||.
V0_ARGUMENT = ("every rho >= 1 and delta with a solution Q_rho > 0 of (arespecial3): step (1) "
               "is an identity of the matrix algebra (proved symbolically: {identity}), (2) "
               "Young's inequality 2 a'b <= |a|^2 + |b|^2 and (3) the submultiplicativity of "
               "the 2-norm hold for every input; the existence of such delta is are.Q's")


def identity_check(A, C, E, Q, rho, delta, dps=V0_DPS):
    """Step (1): Q^-1 A + A'Q^-1 - 2 delta^-2 C'C = -rho^2 I - Q^-1 EE'Q^-1 - delta^-2 C'C,
    the congruence of (arespecial3) by Q^-1, evaluated in mpmath on Q as given (exact as a
    rational).

    Returns
    -------
    dict
        ``relative_residual`` (of the identity, relative to the norms of its terms),
        ``congruence_residual`` (|| Q^-1 Res Q^-1 - (lhs - rhs) || relative: the derivation),
        ``are_relative_residual`` (of (arespecial3)), ``dropped_term`` (||delta^-2 C'C||,
        what the paper's first "<=" drops), ``verdict``.
    """
    import mpmath as mp

    with mp.workdps(dps):
        def M(a):
            return mp.matrix(np.asarray(a, float).tolist())

        def fro(X):
            return mp.mnorm(X, "f")

        n = len(A)
        Am, Cm, Em, Qm = M(A), M(C), M(E), M(Q)
        r, d = mp.mpf(float(rho)), mp.mpf(float(delta))
        Qi = mp.inverse(Qm)
        CC = Cm.T * Cm / d**2
        QiE = Qi * Em
        lhs = Qi * Am + Am.T * Qi - 2 * CC
        rhs = -r**2 * mp.eye(n) - QiE * QiE.T - CC
        scale = 2 * fro(Qi * Am) + r**2 * mp.sqrt(n) + fro(QiE * QiE.T) + 3 * fro(CC)
        rel = fro(lhs - rhs) / scale
        res = Qm * Am.T + Am * Qm + Em * Em.T - Qm * CC * Qm + r**2 * Qm * Qm
        are_scale = 2 * fro(Am * Qm) + fro(Em * Em.T) + fro(Qm * CC * Qm) + r**2 * fro(Qm * Qm)
        congruence = fro(Qi * res * Qi - (lhs - rhs)) / scale
        QiE_f = np.array([[float(QiE[i, j]) for j in range(QiE.cols)] for i in range(n)])
        out = {"relative_residual": float(rel), "congruence_residual": float(congruence),
               "are_relative_residual": float(fro(res) / are_scale),
               "dropped_term": float(max(mp.eigsy(CC)[0])), "dps": dps,
               "Qinv_E": QiE_f}
    if out["congruence_residual"] > V0_CONGRUENCE_TOL:
        out["verdict"] = Verdict.INCONCLUSIVE
        out["reason"] = (f"(1) the congruence check lost its precision "
                         f"({out['congruence_residual']:.1e} > {V0_CONGRUENCE_TOL:.0e})")
    elif rel <= V0_IDENTITY_REL_TOL:
        out["verdict"] = Verdict.HOLDS
        out["reason"] = (f"(1) identity residual {float(rel):.1e} (relative to its terms) <= "
                         f"{V0_IDENTITY_REL_TOL:.0e}; it is Q^-1 Res Q^-1 exactly (congruence "
                         f"residual {out['congruence_residual']:.1e})")
    elif rel > V0_IDENTITY_VIOLATION:
        out["verdict"] = Verdict.VIOLATED
        out["reason"] = (f"(1) the identity fails: relative residual {float(rel):.3g} > "
                         f"{V0_IDENTITY_VIOLATION:.0e} (Q does not solve (arespecial3): its "
                         f"relative ARE residual is {out['are_relative_residual']:.3g})")
    else:
        out["verdict"] = Verdict.INCONCLUSIVE
        out["reason"] = f"(1) identity residual {float(rel):.1e} inside the undecided band"
    return out


def young_check(Lbar, Pi, QiE, cross_factor=1.0):
    """Step (2): 2 e'(M kron Q^-1 E) w <= e'(I kron Q^-1 EE'Q^-1) e + w'(M'M kron I) w,
    M = L-bar Pi, because the difference of the two sides is the Gram matrix H'H of
    H = [I kron E'Q^-1, -(M kron I)]: checked as the matrix identity D = H'H.
    ``cross_factor`` multiplies the cross term (a negative control: with any other factor
    the difference is not that Gram matrix).

    Returns
    -------
    dict
        ``residual`` ||D - H'H||, ``band``, ``verdict``.
    """
    k, w = Lbar.shape[0], QiE.shape[1]
    Mx = Lbar @ Pi
    cross = cross_factor * np.kron(Mx, QiE)
    D = np.block([[np.kron(np.eye(k), QiE @ QiE.T), -cross],
                  [-cross.T, np.kron(Mx.T @ Mx, np.eye(w))]])
    H = np.hstack([np.kron(np.eye(k), QiE.T), -np.kron(Mx, np.eye(w))])
    res = norm2_upper(D - H.T @ H)
    band = GRAM_FACTOR * len(D) * EPS * norm2_upper(H) ** 2
    verdict = Verdict.HOLDS if res <= band else Verdict.VIOLATED
    return {"residual": res, "band": band, "verdict": verdict,
            "reason": f"(2) D = H'H to {res:.1e} (band {band:.1e}): the difference is a Gram "
                      "matrix, so Young's inequality holds exactly"}


def norm_product_check(Lbar, Pi):
    """Step (3): ||L-bar Pi|| <= ||L-bar|| ||Pi|| (SVD 2-norms, with their rounding band)."""
    lhs = float(np.linalg.norm(Lbar @ Pi, 2))
    rhs = float(np.linalg.norm(Lbar, 2) * np.linalg.norm(Pi, 2))
    band = NORM_FACTOR * Pi.shape[1] * EPS * rhs
    verdict = Verdict.HOLDS if lhs <= rhs + band else Verdict.VIOLATED
    return {"lhs": lhs, "rhs": rhs, "band": band, "verdict": verdict,
            "margin": (rhs - lhs) / rhs,
            "reason": f"(3) ||L-bar Pi|| = {lhs:.6g} <= ||L-bar|| ||Pi|| = {rhs:.6g}"}


def strict_v0_check(Ao, E, rho, gamma_factor=V0_STRICT_GAMMA_FACTOR):
    """Cross-check: ||rho G_o||_Hinf < gamma_factor by a strictly feasible bounded real LMI
    (verify.numerics.lmi.bounded_real_feasible: re-checked X > 0 and L(X) < 0 beyond rounding) on
    the balanced agent system (an exact similarity with powers of two, and a scalar moved from
    the output to the input)."""
    from verify.numerics import lmi

    Ab, t = balance(Ao)
    Bb, Cb = E / t[:, None], np.diag(t)
    c = norms.pow2(np.sqrt(np.linalg.norm(Cb, 2) / max(np.linalg.norm(Bb, 2), 1e-300)))
    res = lmi.bounded_real_feasible(Ab, Bb * c, Cb / c, gamma_factor / rho)
    return {"gamma": gamma_factor / rho, "gamma_times_rho": gamma_factor, "ok": res.verdict_ok,
            "status": res.status, "reason": res.reason}


def _v0_agent(ws, rho, delta):
    def compute():
        m, a = ws.model, agent(ws, rho, delta)
        from verify.numerics import riccati_mp
        if m.n <= riccati_mp.MAX_ORDER:
            ident = identity_check(m.A, m.C, m.E, a["Q"], rho, delta)
        else:
            ident = _identity_float(m.A, m.C, m.E, a["Q"], rho, delta)
        return {"identity": ident, "strict": strict_v0_check(a["Ao"], m.E, rho)}
    return ws.memo(("thm2.v0", rho, delta), compute)


def _identity_float(A, C, E, Q, rho, delta):
    """Step (1) in float64 (models too large for mpmath): the same quantities."""
    n = len(A)
    Qi = np.linalg.inv(Q)
    CC = C.T @ C / delta**2
    QiE = Qi @ E
    lhs = Qi @ A + A.T @ Qi - 2 * CC
    rhs = -rho**2 * np.eye(n) - QiE @ QiE.T - CC
    scale = (2 * np.linalg.norm(Qi @ A) + rho**2 * np.sqrt(n) + np.linalg.norm(QiE @ QiE.T)
             + 3 * np.linalg.norm(CC))
    rel = float(np.linalg.norm(lhs - rhs) / scale)
    verdict = Verdict.HOLDS if rel <= V0_IDENTITY_REL_TOL else \
        Verdict.VIOLATED if rel > V0_IDENTITY_VIOLATION else Verdict.INCONCLUSIVE
    return {"relative_residual": rel, "congruence_residual": None, "dps": None,
            "dropped_term": float(np.linalg.norm(CC, 2)), "Qinv_E": QiE, "verdict": verdict,
            "reason": f"(1) identity residual {rel:.1e} (float64, relative to its terms)"}


# Steps (2) and (3) of V0 are identities, true for every input (a Gram matrix is positive
# semidefinite; the 2-norm is submultiplicative): their evaluation checks the toolkit's own
# algebra, never the paper, and is not counted as evidence. Only step (1), which fails when
# Q_rho does not solve (arespecial3), can decide the claim.
IDENTITY_STEPS = ("young", "norm_product")


def v0_verdict(steps):
    """The verdict of a V0 case: step (1) decides; an identity step whose evaluation falls
    outside its rounding band means the toolkit's own algebra is off (inconclusive), never
    a violation of the paper."""
    for name in IDENTITY_STEPS:
        steps[name]["kind"] = "identity (not counted as evidence)"
    steps["identity"]["kind"] = "check"
    broken = [n for n in IDENTITY_STEPS if steps[n]["verdict"] is not Verdict.HOLDS]
    decided = steps["identity"]["verdict"]
    if broken and decided is Verdict.HOLDS:
        return Verdict.INCONCLUSIVE
    return decided


def v0_case(ws, graph, rho, spec):
    try:
        delta, how, _ = resolve(ws, rho, spec)
        ag = _v0_agent(ws, rho, delta)
    except VerifyError as exc:
        return _failure_case(graph.name, rho, spec, exc)
    Lbar = np.asarray(graph.reduced_laplacian(), float)
    Pi = np.asarray(graph.pi(), float)
    ident = ag["identity"]
    steps = {"identity": {k: v for k, v in ident.items() if k != "Qinv_E"}}
    if graph.N <= NETWORK_SIZE_MAX_N:
        steps["young"] = young_check(Lbar, Pi, ident["Qinv_E"])
    else:
        steps["young"] = {"verdict": Verdict.HOLDS, "evaluated": False, "reason": (
            f"(2) N > {NETWORK_SIZE_MAX_N}: D = H'H by the Kronecker mixed-product rule "
            "(an identity); not evaluated at network size")}
    steps["norm_product"] = norm_product_check(Lbar, Pi)
    verdict = v0_verdict(steps)
    extra = {"delta_spec": spec, "delta_how": how,
             "steps": {k: {kk: (vv.value if isinstance(vv, Verdict) else vv)
                           for kk, vv in v.items()} for k, v in steps.items()},
             "strict_cross_check": ag["strict"],
             "first_inequality": ("the paper's first '<=' drops -delta^-2 e-bar'(I kron C'C) "
                                  "e-bar <= 0 (C'C is a Gram matrix), of norm "
                                  f"{ident['dropped_term']:.3g}")}
    bad = [s["reason"] for s in steps.values() if s["verdict"] is not Verdict.HOLDS]
    extra["reason"] = ("; ".join(bad) if bad else steps["identity"]["reason"] +
                       "; (2) and (3) are identities (recorded, not counted)")
    return _prove_v0(ws, rho, delta, Case(graph.name, rho, delta, None, None, verdict,
                                          extra=extra))


def _prove_v0(ws, rho, delta, case):
    """V0 proved: the enclosure holds an exact solution Q_rho > 0 of (arespecial3), so step
    (1) is exact algebra (its congruence by Q^-1); its two sides' difference evaluated in
    ball arithmetic must contain 0 (a check of that algebra on the enclosure, which fails if
    the enclosure is wrong); (2) and (3) are identities for every input."""
    if case.verdict is not Verdict.HOLDS:
        return mark_proof(case, False, "the float verdict is not 'holds'")
    qc = ws.Q_certified(rho, delta)
    if not qc.proved:
        return mark_proof(case, False, "Q_rho not proved: " + qc.reason)
    with certify.working_precision():
        D = certify_loops.identity_v0(ws.model, qc.X, rho, delta)
        contains = D.contains(D.__class__(D.nrows(), D.ncols()))
        width = max(certify.mid_rad(D)[1].max(), 0.0)
    case.extra["identity_enclosure_radius"] = float(width)
    if not contains:
        return mark_proof(case, False, "(1) in ball arithmetic does not contain 0: the "
                          "enclosure and the identity disagree")
    return mark_proof(case, True, "an exact solution Q_rho > 0 of (arespecial3) is enclosed "
                      f"({qc.enclosure.reason}); (1) is its congruence by Q^-1, whose ball "
                      f"evaluation contains 0 (radius {width:.1e}); (2), (3) are identities")


@claims.claim(
    "thm2.V0",
    ref="proof of Theorem 2: V0 = e-bar' (I kron Q_rho^-1) e-bar, from (arespecial3)",
    statement="V0' <= -rho^2 |e-bar|^2 + ||L-bar||^2 ||Pi||^2 |w|^2 along (newsystem3): by "
              "(1) Q^-1 A + A'Q^-1 - 2 delta^-2 C'C = -rho^2 I - Q^-1 EE'Q^-1 - delta^-2 C'C "
              "((arespecial3) times Q^-1 on both sides), (2) Young's inequality for the cross "
              "term, (3) ||L-bar Pi|| <= ||L-bar|| ||Pi||.",
    uses=("are.Q",) + CONDITION_IDS)
def thm2_V0(ws):
    cases = per_case(ws, v0_case)
    done = [c for c in cases if "steps" in c.extra]
    worst_id = max((c.extra["steps"]["identity"]["relative_residual"] for c in done),
                   default=None)
    strict_bad = sorted({(c.rho, c.delta) for c in done if not c.extra["strict_cross_check"]
                         ["ok"]})
    details = {
        "worst_identity_relative_residual": worst_id,
        "strict_cross_check_not_confirmed": [list(x) for x in strict_bad],
        "semidefinite": "at the paper's certificate X = I kron Q^-1 the bounded real matrix "
                        "[[I kron (Q^-1 A_o + A_o'Q^-1) + rho^2 I, L-bar Pi kron Q^-1 E], "
                        "[., -||L-bar||^2 ||Pi||^2 I]] = I kron R1 - I kron delta^-2 C'C - H'H "
                        "- (||L-bar||^2 ||Pi||^2 I - Pi'L-bar'L-bar Pi) kron I, R1 the identity "
                        "residual: only semidefinite (exact null directions), so it is proved "
                        "by these steps, not by a floating-point eigenvalue"}
    reason = (f"(1) holds on every case (largest relative residual {worst_id:.1e}); (2) Young's "
              "inequality and (3) the norm product are identities (recorded, not counted); "
              "strict cross-check ||rho G_o||_Hinf < "
              f"{V0_STRICT_GAMMA_FACTOR} by a re-checked LMI "
              + ("on every case" if not strict_bad else
                 f"not confirmed at {len(strict_bad)} (rho, delta)")) if worst_id is not None \
        else ""
    res = _res(
        ws, "thm2.V0", cases, Rigor.NUMERICAL,
        method="the paper's steps, each checked: (1) the identity in mpmath on the float64 "
               "Q_rho, with the congruence Q^-1 Res Q^-1 it comes from; (2) the Gram "
               "factorization behind Young's inequality (network size, N <= 30); (3) the "
               "2-norms; a strictly feasible bounded real LMI (cvxpy + Clarabel, re-checked) "
               "as a cross-check",
        coverage=f"{len(ws.graphs)} graph(s) x {len(_specs(ws))} (rho, delta) case(s) with rho "
                 ">= 1; at any other rho step (1) is exact algebra given a solution Q_rho > 0 of "
                 "(arespecial3) (are.Q), and (2), (3) are identities",
        holds_reason=reason, details=details)
    step_one = symbolic_step_one()
    details["symbolic_step_one"] = step_one
    return certify_result(res, cases, {
        "proved": bool(step_one["holds"]),
        "reason": V0_ARGUMENT.format(identity=step_one["identity"]) if step_one["holds"]
        else "step (1) is not reduced to 0 symbolically: " + step_one["identity"]})
