"""The Riccati equations of Protocols 1 and 2: (arespecial) and (arespecial3).

The paper says "P > 0 is the unique solution of (arespecial)" and "for any rho >= 1 there
exists delta > 0 small enough such that Q_rho > 0 is the unique solution of (arespecial3)".
Both equations have several real symmetric solutions (2^k for k distinct Hamiltonian
eigenvalue pairs), so "unique" is checked in the sense it must mean: the unique positive
definite solution; the number of all real symmetric solutions is reported beside it.
"""

import numpy as np

from verify.certify import certify_riccati
from verify import claims
from verify.numerics import riccati, riccati_casadi, riccati_mp
from verify.claims import Case, Rigor, Verdict
from verify.core.errors import NotApplicableError, VerifyError
from verify.numerics.lyapunov import hurwitz_certificate
from verify.core.tolerances import EPS
from proofs.cases import certify_result, mark_proof

# casadi agreement with the scipy solution, relative 2-norm. The scipy Schur/CARE pair agree
# to ~1e-9 on the paper's cases; casadi runs in float64 too, so the same order is expected.
CASADI_AGREEMENT = 1e-6
MULTISTART_COUNT = 24


def _forward_error(closed_loop, residual):
    """First-order forward error of a Riccati solution: the linearized equation is the
    Lyapunov operator D -> Acl' D + D Acl, so |dX| <~ ||Res|| Z with Acl' Z + Z Acl = -I."""
    cert = hurwitz_certificate(closed_loop.T)
    if not cert.certified or cert.Y is None:
        return np.inf
    return float(residual * np.linalg.eigvalsh(cert.Y)[-1] / (1 - cert.residual))


def _eigenvalue_error(sol):
    """A bound on the error of lambda_min(X): the solution's forward error, plus (float64
    solutions) the backward error of eigvalsh. mpmath solutions carry their own forward
    error, computed at their precision, and lambda_min there is exact to that precision."""
    if "forward_error" in sol.params:
        return sol.params["forward_error"]
    return (_forward_error(sol.closed_loop, sol.residual)
            + 100 * len(sol.X) * EPS * sol.max_eigenvalue)


def _definiteness_case(sol, label, graph=None, rho=None, delta=None):
    """X > 0 decided against the error bound e of lambda_min(X): holds when
    lambda_min > e, violated when lambda_min < -e. Reported as lhs = e, rhs = lambda_min,
    so the margin 1 - e / lambda_min says how far outside its error band it is."""
    error = _eigenvalue_error(sol)
    verdict = claims.case_verdict(0.0, sol.min_eigenvalue, error)
    enclosure = ([sol.min_eigenvalue - error, sol.min_eigenvalue + error]
                 if np.isfinite(error) else None)
    return Case(graph, rho, delta, error, sol.min_eigenvalue, verdict,
                rhs_enclosure=enclosure, extra={
        "quantity": f"lambda_min({label}) against its error bound",
        "method": sol.method, "relative_residual": sol.relative_residual,
        "condition": sol.condition, "agreement": sol.agreement,
        "closed_loop_hurwitz": sol.certificate.reason,
        "reason": f"{label} > 0 by {sol.min_eigenvalue:.3e} (first-order error estimate "
                  f"{error:.1e}); "
                  f"{sol.certificate.reason}"})


#: The enumeration of every real symmetric solution (C(2n, n) subspaces) stops at this order.
ENUMERATION_MAX_ORDER = 6


def _uniqueness(a, G, q, mp_args=None):
    """(number of real symmetric solutions, number positive definite, complete?); (None,
    None, False) beyond ENUMERATION_MAX_ORDER, where no enumeration is run."""
    if a.shape[0] > ENUMERATION_MAX_ORDER:
        return None, None, False
    sols, complete = riccati.all_symmetric_solutions(a, G, q, ENUMERATION_MAX_ORDER)
    if not complete and mp_args is not None:
        sols, complete = riccati_mp.all_symmetric_solutions_mp(*mp_args)
    pd = [s for s in sols if np.linalg.eigvalsh(s)[0] > 0]
    return len(sols), len(pd), complete


CONTINUATION_STEPS = 20
CONTINUATION_START = 0.25   # start where delta is this fraction of delta_max (well posed)


#: The routes of the casadi cross-check, in the order they are tried: the independent ones
#: first (IPOPT from casadi's own starts; Newton continuation along the delta path from such a
#: root; the positive definite root among the multistart Newton roots), and last Newton from
#: the float64 reference itself, a refinement rather than an independent solve.
CASADI_ROUTES = ("ipopt", "continuation", "multistart", "newton_from_reference")
#: A casadi root is accepted only with an unscaled relative residual below this (recomputed
#: here, not taken from the solver's report).
CASADI_RESIDUAL = riccati_casadi.ATTAINABLE_REL_RESIDUAL
#: Exceptions a casadi route may raise; a route that raises is a failed route, not evidence.
_ROUTE_ERRORS = (RuntimeError, ValueError, ArithmeticError, np.linalg.LinAlgError)


def _min_eig(X):
    return float(np.linalg.eigvalsh((X + X.T) / 2)[0])


def _route_attempt(route, a, G, q, solve):
    """Run one route: (accepted root or None, a JSON-ready record of the attempt).

    A route's answer is accepted when it converged, is finite and positive definite, and its
    relative residual, recomputed on the unscaled equation, is at most CASADI_RESIDUAL."""
    record = {"route": route, "accepted": False}
    try:
        sol, note = solve()
    except _ROUTE_ERRORS as exc:
        record["status"] = f"error: {type(exc).__name__}: {exc}"
        return None, record
    if sol is None:
        record["status"] = note or "no root"
        return None, record
    if note and route == "multistart":
        record["note"] = note
    record.update({"status": sol.status, "method": sol.method,
                   "solver_converged": bool(sol.converged)})
    if not np.isfinite(sol.X).all():
        record["status"] += "; non-finite answer"
        return None, record
    residual = riccati_casadi.relative_residual(a, G, q, sol.X)
    min_eig = _min_eig(sol.X)
    record.update({"relative_residual": residual, "min_eigenvalue": min_eig,
                   "care_closed_loop_abscissa":
                       riccati_casadi.care_closed_loop_abscissa(a, G, sol.X)})
    why = [w for w, bad in (("did not converge", not sol.converged),
                            ("not positive definite", not min_eig > 0),
                            (f"residual {residual:.1e} > {CASADI_RESIDUAL:.0e}",
                             not residual <= CASADI_RESIDUAL)) if bad]
    if why:
        record["status"] += "; refused: " + ", ".join(why)
        return None, record
    record["accepted"] = True
    return sol, record


def _multistart_pick(roots, a, G, ref):
    """The positive definite root among the multistart roots: the only one, else the only
    CARE-stabilizing one (a - G X Hurwitz, the property that defines the Schur solution), else
    the one nearest the reference (said so in the note)."""
    pd = [r for r in roots if _min_eig(r) > 0]
    if not pd:
        return None, f"none of the {len(roots)} multistart roots is positive definite"
    if len(pd) == 1:
        return pd[0], "the only positive definite multistart root"
    stab = [r for r in pd if riccati_casadi.care_closed_loop_abscissa(a, G, r) < 0]
    if len(stab) == 1:
        return stab[0], f"the stabilizing one of {len(pd)} positive definite multistart roots"
    best = min(pd, key=lambda r: np.linalg.norm(r - ref, 2))
    return best, (f"nearest the reference among {len(pd)} positive definite multistart roots "
                  f"({len(stab)} stabilizing)")


def _as_solution(X, a, G, q, method, status):
    return riccati_casadi.CasadiSolution(X, method, True,
                                         riccati_casadi.relative_residual(a, G, q, X), status)


def _casadi_check(a, G, q, ref, path=None):
    """casadi's positive definite root, scaled by the reference's diagonal only, compared with
    the reference ``ref``; the routes of CASADI_ROUTES are tried in order until one gives an
    accepted root (converged, positive definite, residual checked):

    * "ipopt": IPOPT with a Cholesky parametrization + Newton, at the case's data;
    * "continuation": given ``path = (data, params)``, IPOPT at the well-posed start of the
      parameter path and Newton continuation along it (near delta_max the root's basin is too
      small for a cold start); tried before "ipopt" when there is a path;
    * "multistart": the positive definite root among the Newton roots from random starts
      (also counted, an independent count for the uniqueness claim);
    * "newton_from_reference": Newton (casadi's exact AD Jacobian) from ``ref`` itself: it
      still has to converge to a root whose residual is checked, but it is a refinement of the
      reference, not an independent solve; the record says so.

    Returns
    -------
    dict
        ``converged``, ``route`` (which route produced the root, or None), ``independent``
        (bool), ``agreement`` (relative 2-norm distance to ``ref``; None when no route gave a
        root), ``relative_residual``, ``attempts`` (one record per route tried), the
        multistart counts, and ``reason`` when no route succeeded. Always JSON-ready with
        finite numbers or None.
    """
    D = np.sqrt(np.abs(np.diag(ref)))
    try:
        roots = riccati_casadi.multistart_roots(a, G, q, D, starts=MULTISTART_COUNT)
        multistart_error = None
    except _ROUTE_ERRORS as exc:
        roots, multistart_error = [], f"{type(exc).__name__}: {exc}"
    out = {"multistart_roots": len(roots),
           "multistart_positive_definite": int(sum(_min_eig(r) > 0 for r in roots)),
           "residual_limit": CASADI_RESIDUAL}

    def direct():
        return (riccati_casadi.positive_definite_root(a, G, q, D),
                "IPOPT + Newton found no positive definite root from its "
                f"{riccati_casadi.IPOPT_STARTS} starts")

    def along_path():
        data, params = path
        start = riccati_casadi.positive_definite_root(*data(params[0]), D)
        if start is None:
            return None, f"no positive definite root at the path's start {params[0]:.6g}"
        return riccati_casadi.continuation(data, params[1:], start.X, D), None

    def multistart():
        if multistart_error:
            raise RuntimeError(multistart_error)
        X, note = _multistart_pick(roots, a, G, ref)
        if X is None:
            return None, note
        return _as_solution(X, a, G, q, "casadi-newton-multistart", "converged"), note

    def from_reference():
        return riccati_casadi.newton(a, G, q, ref, D), None

    routes = {"ipopt": direct, "continuation": along_path, "multistart": multistart,
              "newton_from_reference": from_reference}
    order = list(CASADI_ROUTES)
    if path is None or len(path[1]) == 1:
        order.remove("continuation")   # no path: the direct solve is the whole of it
    else:
        order[:2] = ["continuation", "ipopt"]
    attempts = []
    for route in order:
        sol, record = _route_attempt(route, a, G, q, routes[route])
        attempts.append(record)
        if sol is not None:
            return {**out, "converged": True, "route": route,
                    "independent": route != "newton_from_reference",
                    "status": sol.status, "method": sol.method,
                    "agreement": float(np.linalg.norm(sol.X - ref, 2)
                                       / np.linalg.norm(ref, 2)),
                    "relative_residual": record["relative_residual"], "attempts": attempts}
    return {**out, "converged": False, "route": None, "independent": None,
            "status": "no route gave an accepted positive definite root",
            "agreement": None, "relative_residual": None, "attempts": attempts,
            "reason": "casadi found no accepted positive definite root: " + "; ".join(
                f"{r['route']}: {r['status']}" for r in attempts)}


def _delta_path(model, rho, delta, dmax):
    """Deltas from min(delta, CONTINUATION_START delta_max) up to delta, geometric in the
    distance to delta_max (Q_rho grows like its inverse, so the steps shrink near it)."""
    start = min(delta, CONTINUATION_START * dmax)
    if start < delta:
        # small steps both far from delta_max (geometric in delta) and near it (geometric in
        # the gap to it)
        near = dmax - np.geomspace(dmax - start, dmax - delta, CONTINUATION_STEPS)
        far = np.geomspace(start, delta, CONTINUATION_STEPS)
        params = sorted(set(near) | set(far))
    else:
        params = [delta]
    return (lambda d: riccati.care_data_Q(model, rho, d)), params


def _apply_extra_checks(case, count, pd, complete, cas, unique_below=None, existential=False,
                        by_theorem=False):
    """Uniqueness and the casadi agreement on a case whose definiteness holds.

    For (arespecial3) the paper's claim is existential (``existential``: "there exists delta
    small enough such that Q_rho > 0 is the unique solution"): several positive definite
    solutions at the case's delta leave the claim standing when a smaller delta makes it
    unique (``unique_below``); the case records both, and the protocol uses the stabilizing
    solution. When no delta of the finite search does, the claim is not refuted either (a
    finite search cannot reach every smaller delta): inconclusive, with the evidence."""
    case.extra.update({"symmetric_solutions": count, "positive_definite_solutions": pd,
                       "enumeration_complete": complete, "casadi": cas})
    if case.verdict is not Verdict.HOLDS:
        return case
    if by_theorem and count is None:
        # (arespecial): uniqueness is a theorem (P_UNIQUENESS); the enumeration, a cross-check,
        # is not run at this size
        case.extra["reason"] += (f"; unique by the theorem (the enumeration of all solutions, a "
                                 f"cross-check, runs for n <= {ENUMERATION_MAX_ORDER} only)")
        return case
    if count is None:
        case.verdict = Verdict.INCONCLUSIVE
        case.extra["reason"] = (f"uniqueness undecided: the enumeration of all solutions runs "
                                f"for n <= {ENUMERATION_MAX_ORDER} only")
    elif not complete:
        case.verdict = Verdict.INCONCLUSIVE
        case.extra["reason"] = "uniqueness undecided: the Hamiltonian's eigenvalues are not " \
                               "separated in the working precision"
    elif pd == 0:
        # the checked solution is positive definite: an enumeration without it lost it
        case.verdict = Verdict.INCONCLUSIVE
        case.extra["reason"] = ("the enumeration finds no positive definite solution, though "
                                "the checked one is: float64 lost it (ill-conditioned "
                                "Hamiltonian)")
    elif pd != 1 and unique_below is None and existential:
        case.verdict = Verdict.INCONCLUSIVE
        case.extra["reason"] = (
            f"{pd} positive definite solutions at this delta and at every delta / 10^k, "
            f"k = 1..{UNIQUENESS_SEARCH_DECADES}: no delta of the search makes Q_rho > 0 "
            "unique, which a finite search cannot turn into a refutation of 'there exists "
            "delta small enough'; the stabilizing solution (A - Q (delta^-2 C'C - rho^2 I) "
            "Hurwitz, from the Hamiltonian's stable subspace) is unique and is the one used")
        case.extra["unique_below_delta"] = None
    elif pd != 1 and unique_below is None:
        case.verdict = Verdict.VIOLATED
        case.extra["reason"] = f"{pd} positive definite solutions, not one"
    elif pd != 1:
        case.extra["unique_below_delta"] = unique_below
        case.extra["reason"] += (f"; at this delta {pd} positive definite solutions (the "
                                 f"stabilizing one is used); unique at delta = "
                                 f"{unique_below:.3g}")
    elif cas is not None and not cas["converged"]:
        case.verdict = Verdict.INCONCLUSIVE
        case.extra["reason"] = cas["reason"]
    elif cas is not None and not cas["agreement"] <= CASADI_AGREEMENT:
        case.verdict = Verdict.INCONCLUSIVE
        case.extra["reason"] = (f"casadi disagrees: agreement {cas['agreement']:.1e} > "
                                f"{CASADI_AGREEMENT:.0e} (route {cas['route']}, "
                                f"{cas['status']})")
    else:
        case.extra["reason"] += (f"; {count} real symmetric solutions, exactly one positive "
                                 "definite")
        if cas is not None and not cas["independent"]:
            case.extra["reason"] += ("; casadi's root by Newton from the float64 solution (the "
                                     "independent routes failed): a refinement, not an "
                                     "independent solve")
    return case


@claims.claim(
    "are.P",
    ref="(arespecial), Protocol 1",
    statement="A'P + PA - PBB'P + I = 0 has a unique positive definite solution P, and "
              "A - BB'P is Hurwitz.",
    uses=("cond.stabilizable",))
def are_P(ws):
    this = claims.REGISTRY["are.P"]
    try:
        sol = ws.P()
    except VerifyError as exc:
        verdict = Verdict.NOT_APPLICABLE if isinstance(exc, NotApplicableError) \
            else Verdict.INCONCLUSIVE
        return claims.Result(this, verdict, Rigor.NUMERICAL, f"no checked P: {exc}",
                             tolerance=ws.tol.as_dict())
    case = _definiteness_case(sol, "P")
    a, G, q = riccati.care_data_P(ws.model)
    count, pd, complete = _uniqueness(a, G, q)
    cas = _casadi_check(a, G, q, sol.X) if ws.model.n <= 8 else None
    _apply_extra_checks(case, count, pd, complete, cas, by_theorem=True)
    proof = ws.P_certified()
    case.extra["enclosure"] = proof.summary()
    case.extra["proved_count"] = certify_riccati.solution_count(
        certify_riccati.care_data_P_ball(ws.model), proof)
    mark_proof(case, proof.proved, proof.reason, rhs_enclosure=proof.lambda_min)
    _proof_decides(case, proof.proved)
    result = claims.summarize_cases(
        this, [case], Rigor.NUMERICAL,
        method="Schur (ordered Hamiltonian) and scipy CARE, agreeing; casadi IPOPT with a "
               "Cholesky parametrization + Newton (AD Jacobian), falling back to the positive "
               "definite multistart root, then to Newton from the reference (the route used "
               "is recorded); all real symmetric solutions from the Hamiltonian's invariant "
               "subspaces; casadi multistart Newton",
        coverage="the model's P",
        tol=ws.tol, holds_reason=case.extra["reason"],
        details={"P": sol.X.tolist(), "summary": sol.summary(), "casadi": cas,
                 "symmetric_solutions": count, "positive_definite_solutions": pd})
    return certify_result(result, [case], argument=P_UNIQUENESS)


#: Why the enclosed P is the only positive definite solution: with q = I > 0, (I, A) is
#: observable, and (A, B) is stabilizable (the proved A - BB'P Hurwitz shows it), so the ARE
#: has exactly one positive semidefinite solution, the stabilizing one.
P_UNIQUENESS = {
    "proved": True,
    "uniqueness": "(A, B) is stabilizable (A - BB'P is proved Hurwitz, so K = -B'P stabilizes "
                  "it) and (I, A) observable: the unique "
                  "positive semidefinite solution of A'P + PA - PBB'P + I = 0 is the "
                  "stabilizing one (Zhou, Doyle, Glover, Robust and Optimal Control, 1996, "
                  "Corollary 13.8); the enclosed P is stabilizing (proved), so it is that one"}


def _q_case(ws, spec):
    case = Case(None, spec.rho, None, None, None, Verdict.INCONCLUSIVE,
                extra={"delta_spec": spec.delta, "origin": spec.origin})
    try:
        delta, how = ws.delta_for(spec.rho, spec.delta)
        case.delta = delta
        case.extra["delta_how"] = how
        dmax, precision = ws.delta_max(spec.rho)
        case.extra.update({"delta_max": dmax, "delta_max_precision": precision,
                           "delta_over_delta_max": delta / dmax})
        sol = ws.Q(spec.rho, delta)
    except VerifyError as exc:
        case.verdict = Verdict.NOT_APPLICABLE if isinstance(exc, NotApplicableError) \
            else Verdict.INCONCLUSIVE
        if case.verdict is Verdict.NOT_APPLICABLE and spec.delta == "auto":
            # the claim is "there is delta small enough": a search that ends at its lower
            # bound has not shown that none exists
            case.verdict = Verdict.INCONCLUSIVE
            case.extra["reason"] = (f"{exc}: a limit of the search's range and precision, not "
                                    "a failing hypothesis")
            return case
        case.extra["reason"] = (f"hypothesis fails: {exc}" if case.verdict is
                                Verdict.NOT_APPLICABLE else str(exc))
        return case
    done = _definiteness_case(sol, "Q_rho", rho=spec.rho, delta=delta)
    done.extra.update(case.extra)
    proof = ws.Q_certified(spec.rho, delta)
    done.extra["enclosure"] = proof.summary()
    done.extra["precision"] = "float64" if sol.method in ("schur", "care") else sol.method
    if "float64_failure" in sol.params:
        done.extra["float64_failure"] = sol.params["float64_failure"]
    a, G, q = riccati.care_data_Q(ws.model, spec.rho, delta)
    count, pd, complete = _uniqueness(a, G, q, (ws.model, spec.rho, delta))
    cas = None
    if done.extra["precision"] == "float64" and ws.model.n <= 8:
        cas = _casadi_check(a, G, q, sol.X, _delta_path(ws.model, spec.rho, delta, dmax))
    unique_below = _unique_below(ws.model, spec.rho, delta) if complete and pd > 1 else None
    done = _apply_extra_checks(done, count, pd, complete, cas, unique_below, existential=True)
    # the enclosure proves existence, Q > 0, A_o Hurwitz and uniqueness near Q; that no other
    # positive definite solution exists, the count in ball arithmetic
    count = certify_riccati.solution_count(
        certify_riccati.care_data_Q_ball(ws.model, spec.rho, delta), proof)
    done.extra["proved_count"] = count
    if not proof.proved:
        return mark_proof(done, False, proof.reason)
    if not count["decided"] or count["positive_definite"] != 1:
        why = count["reason"] if not count["decided"] else (
            f"{count['positive_definite']} positive definite solutions (proved)")
        return mark_proof(done, False, "existence, Q_rho > 0 and A - delta^-2 Q C'C Hurwitz "
                          f"proved; uniqueness not: {why}")
    mark_proof(done, True, f"{proof.reason}; {count['reason']}",
               rhs_enclosure=proof.lambda_min)
    return _proof_decides(done, True)


def _proof_decides(case, proved):
    """A case whose statement is proved in ball arithmetic (existence, definiteness, the
    stabilizing property and uniqueness) holds, whatever the float64 checks beside it said:
    their enumeration or casadi's root can fail on an ill-conditioned Hamiltonian, the proof
    cannot be wrong that way. What they said is kept in the case."""
    if proved and case.verdict is not Verdict.HOLDS:
        case.extra["float64_verdict"] = case.verdict.value
        case.extra["float64_reason"] = case.extra.get("reason", "")
        case.verdict = Verdict.HOLDS
        case.extra["reason"] = ("proved in ball arithmetic; the float64 checks beside it were "
                                f"{case.extra['float64_verdict']}: "
                                f"{case.extra['float64_reason']}")
    return case


UNIQUENESS_SEARCH_DECADES = 8


def _unique_below(model, rho, delta):
    """The first delta / 10^k (k = 1..UNIQUENESS_SEARCH_DECADES) at which (arespecial3) has
    exactly one positive definite solution, or None.

    A float64 count of one is confirmed in high precision before it is believed: as delta
    shrinks the Hamiltonian's entries grow like delta^-2, and float64 eigenvectors can lose
    solutions while the enumeration still looks complete (mimo4 at delta = 3e-5: 4 real
    symmetric solutions in float64, 8 and two of them positive definite in mpmath). A model
    too large for mpmath gets no confirmation and so no uniqueness from this search."""
    for k in range(1, UNIQUENESS_SEARCH_DECADES + 1):
        d = delta / 10**k
        count, pd, complete = _uniqueness(*riccati.care_data_Q(model, rho, d),
                                          (model, rho, d))
        if complete and pd == 1 and _confirmed_unique(model, rho, d):
            return d
    return None


def _confirmed_unique(model, rho, delta):
    if model.n > riccati_mp.MAX_ORDER:
        return False
    sols, complete = riccati_mp.all_symmetric_solutions_mp(model, rho, delta)
    pd = [s for s in sols if np.linalg.eigvalsh(np.asarray(s, float))[0] > 0]
    return complete and len(pd) == 1


def _decay_fit(cases):
    """Least-squares fit delta_max = c rho^-k over the largest decade of rho."""
    pts = sorted((c.rho, c.extra["delta_max"]) for c in cases
                 if c.extra.get("delta_max") and np.isfinite(c.extra["delta_max"]))
    pts = [(r, d) for r, d in pts if r >= pts[-1][0] / 10] if pts else []
    if len(pts) < 2:
        return None
    x, y = np.log([p[0] for p in pts]), np.log([p[1] for p in pts])
    k, logc = np.polyfit(x, y, 1)
    return {"exponent": float(-k), "constant": float(np.exp(logc)),
            "rho_range": [pts[0][0], pts[-1][0]]}


def _q_holds_reason(cases):
    """What the holding cases show: unique at their own delta, or only at a smaller one."""
    counted = [c for c in cases if c.verdict is Verdict.HOLDS]
    several = [c for c in counted if c.extra.get("positive_definite_solutions") not in (None, 1)]
    head = ("every case has a positive definite solution, definite beyond its error bound, with "
            "A - delta^-2 Q C'C certified Hurwitz")
    if not several:
        return head + "; it is the only positive definite solution at the case's delta"
    first = several[0]
    return (f"{head}; unique at the case's delta on {len(counted) - len(several)} of "
            f"{len(counted)} case(s); on the others ({len(several)}, first rho = {first.rho:g}, "
            f"delta = {first.delta:.3g}: {first.extra['positive_definite_solutions']} positive "
            "definite solutions) it is unique at a smaller delta, which is what the paper claims "
            "(the protocol uses the stabilizing one)")


@claims.claim(
    "are.Q",
    ref="(arespecial3), Protocol 2",
    statement="For every rho >= 1 there is delta > 0 such that "
              "Q A' + A Q + EE' - delta^-2 Q C'C Q + rho^2 Q^2 = 0 has a unique positive "
              "definite solution Q_rho, with A - delta^-2 Q_rho C'C Hurwitz; checked at the "
              "delta of every case (explicit, or delta_max/2 for 'auto').",
    uses=("cond.detectable", "cond.min_phase_left_invertible"))
def are_Q(ws):
    this = claims.REGISTRY["are.Q"]
    cases = [_q_case(ws, spec) for spec in ws.selection.cases if spec.rho >= 1]
    float_ok = [c.rho for c in cases if c.extra.get("precision") == "float64"
                and c.verdict is Verdict.HOLDS]
    high = [c.rho for c in cases if str(c.extra.get("precision", "")).startswith("mpmath")]
    details = {
        "delta_max": {str(c.rho): c.extra.get("delta_max") for c in cases},
        "delta_max_fit": _decay_fit(cases),
        "float64_trustworthy_rho": sorted(set(float_ok)),
        "high_precision_rho": sorted(set(high)),
        "float64_trustworthy_up_to": max(float_ok) if float_ok else None,
    }
    family = ws.Q_family()
    details["existence"] = family.to_dict()
    if family.proved:
        elsewhere = ("for every other rho >= 1 a solution exists, proved (details.existence: "
                     "the scaled equation enclosed for every Delta of a box), its uniqueness "
                     "proved at the cases only")
    else:
        elsewhere = ("for other rho nothing here computes it: the existence of delta rests on "
                     "(A, E, C, 0) minimum phase and left invertible "
                     "(cond.min_phase_left_invertible) through the cited H2 almost "
                     "disturbance decoupling results [saberi-lin-stoorvogel]")
    result = claims.summarize_cases(
        this, cases, Rigor.NUMERICAL,
        method="Schur and scipy CARE (dual form, indefinite weight) agreeing, or mpmath at "
               f"{riccati_mp.DEFAULT_DPS} digits confirmed at "
               f"{riccati_mp.DEFAULT_DPS + riccati_mp.CHECK_DPS_EXTRA} where float64 fails; "
               "casadi IPOPT + Newton (continuation along delta, then IPOPT at the case, the "
               "positive definite multistart root, Newton from the reference: the route used "
               "is recorded per case); all symmetric solutions from the Hamiltonian",
        coverage=(f"{len(cases)} (rho, delta) cases, rho from {min(c.rho for c in cases):g} to "
                  f"{max(c.rho for c in cases):g}; {elsewhere}") if cases else "no case",
        tol=ws.tol,
        holds_reason=_q_holds_reason(cases) + ("; a solution Q_rho > 0 with A_o Hurwitz "
                                               "exists for every rho >= 1 (proved: "
                                               "details.existence)" if family.proved else ""),
        details=details)
    # "for every rho >= 1 there is delta": the cases are proved; for other rho the existence
    # is proved for an integrator chain (details.existence) or cited, and the uniqueness is
    # not reached: the claim as stated stays proved on its cases only
    return certify_result(result, cases, {"proved": False, "reason": (
        "beyond the cases: the existence of Q_rho > 0 for every rho >= 1 is "
        + ("proved (details.existence)" if family.proved else "cited")
        + "; its uniqueness among the positive definite solutions is not reached")})


def existence_for_every_rho(result):
    """Whether an are.Q result proves that a solution Q_rho > 0 with A_o Hurwitz exists for
    every rho >= 1 (the part of are.Q that the arguments for every rho rest on)."""
    return bool(result.details.get("existence", {}).get("proved"))
