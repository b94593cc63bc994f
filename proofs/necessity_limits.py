"""The "only if" of part 1 of Theorems 1 and 2, the conditions witnessed through the graph and
the limits of the loop: a directed spanning tree (an exact null vector of L-bar) and eig(A)
in the closed left half plane (L-bar -> 0). The shared machinery and the conventions are in
proofs.necessity; im E in im B and minimum phase are in proofs.necessity_disturbance.
"""

import numpy as np

from proofs.necessity import (BUILT_IN, OWN, AgentModel, CLOSED_LHP_RHO, EXACT_MAX_NODES, GENERAL,
                              IDENTITY_MAX_NODES, IDENTITY_RHOS, LARGE_EPSILONS,
                              NOSPAN_GRAPHS, SMALL_EPSILONS, TWO_COMPONENTS, UNSTABLE_SHIFT,
                              _constants, _first_tree_graph, _lam_text, _names, _residual_tol,
                              _result, numbers_text, witness_info)
from verify import claims
from verify.numerics import conditions, exact_spectrum, riccati
from verify.systems import protocols
from verify.claims import Case, Rigor, Verdict
from verify.core.errors import InputError, SolverError, VerifyError
from verify.systems.graph import Graph
from verify.systems.graph_families import builtin_graph
from verify.numerics.lyapunov import hurwitz_certificate
from verify.systems.model import builtin_model
from verify.core.tolerances import EPS


# ------------------------------------------------------------------------- spanning tree


def _exact_reduced_laplacian(graph):
    """L-bar in exact rationals from the weights as stored (L_ii = sum_j a_ij exactly)."""
    import sympy

    N = graph.N
    L = sympy.zeros(N, N)
    for i, j, w in graph.edges():
        a = sympy.Rational(w)
        L[i - 1, j - 1] -= a
        L[i - 1, i - 1] += a
    return sympy.Matrix(N - 1, N - 1, lambda i, j: L[i, j] - L[N - 1, j])


def laplacian_null_vector(graph):
    """A null vector v of L-bar (L-bar v = 0), or None when L-bar is nonsingular.

    Exact (rational nullspace of the exactly formed L-bar) up to EXACT_MAX_NODES nodes;
    beyond, the right singular vector of the smallest singular value when that value is
    within rounding (``conditions.RANK_FACTOR * N * eps * ||L-bar||``).

    Returns
    -------
    dict or None
        ``vector`` (float, max-norm 1), ``exact`` (bool), ``exact_vector`` (strings) and
        ``exact_residual_zero`` (L-bar v = 0 checked in rationals).
    """
    if graph.N <= EXACT_MAX_NODES:
        Lbar = _exact_reduced_laplacian(graph)
        null = Lbar.nullspace()
        if not null:
            return None
        v = null[0] / max(abs(x) for x in null[0])
        return {"vector": np.array([float(x) for x in v]), "exact": True,
                "exact_vector": [str(x) for x in v],
                "exact_residual_zero": bool(all(x == 0 for x in Lbar * v))}
    Lbar = graph.reduced_laplacian()
    _, sv, Vh = np.linalg.svd(Lbar)
    if sv[-1] > conditions.RANK_FACTOR * graph.N * EPS * max(sv[0], 1.0):
        return None
    v = Vh[-1] / np.max(np.abs(Vh[-1]))
    return {"vector": v, "exact": False, "exact_vector": None, "exact_residual_zero": None}


def marginal_mode(A, tol):
    """An eigenpair (lam, a) of A with Re lam >= 0, for the spanning-tree witness.

    The exact kernel of A (lam = 0, rational) when it is nonzero; else the rightmost
    computed eigenpair if its real part is >= -band (closed_lhp's band); else None (A is
    Hurwitz: then synchronization without a spanning tree is possible, and the necessity of
    the spanning tree rests on the H2 part of the problem instead).

    Returns
    -------
    (lam, a, exact) or None
    """
    A = np.asarray(A, float)
    if A.shape[0] <= conditions.EXACT_MAX_ORDER:
        kernel = conditions._exact_matrix(A).nullspace()
        if kernel:
            a = kernel[0] / max(abs(x) for x in kernel[0])
            return 0.0, np.array([float(x) for x in a]), True
    eigs, vecs = np.linalg.eig(A)
    k = int(np.argmax(eigs.real))
    if eigs[k].real < -conditions._eigen_band(A, tol):
        return None
    return complex(eigs[k]), vecs[:, k], False


def spanning_tree_witness(model, graph, rho, P, mode):
    """(v (x) a, 0) in Protocol 1's sync-error loop: residual, and its Hurwitz certificate.

    With L-bar v = 0 and A a = lam a, the block structure gives A_red (v (x) a, 0) =
    lam (v (x) a, 0): the first block is (I (x) A)(v (x) a) = lam v (x) a, the second
    rho (L-bar v) (x) a = 0.

    Returns
    -------
    dict or None
        None when L-bar is nonsingular (the graph has a spanning tree: no witness).
    """
    null = laplacian_null_vector(graph)
    if null is None:
        return None
    lam, a, exact_mode = mode
    loop = protocols.protocol1(model.with_full_state(), graph, rho, P)
    A_red = loop.sync_error.A
    x = np.concatenate([np.kron(null["vector"], a), np.zeros(A_red.shape[0] // 2)])
    residual = float(np.linalg.norm(A_red @ x - lam * x))
    cert = hurwitz_certificate(A_red)
    return {"graph": graph.name, "rho": rho, "eigenvalue": conditions._c(lam),
            "a": [conditions._c(z) for z in a], "null_vector": null["vector"].tolist(),
            "null_vector_exact": null["exact_vector"], "exact": bool(
                null["exact"] and null["exact_residual_zero"] and exact_mode),
            "residual": residual, "residual_tolerance": _residual_tol(A_red, x),
            "holds": residual <= _residual_tol(A_red, x), "certificate": cert.summary(),
            "not_certified": cert.status != "hurwitz"}


def _two_components():
    name, N, edges = TWO_COMPONENTS
    return Graph.from_edges(N, edges, name=name)


def _witness_agent(ws):
    """The selection's model when it has a mode with Re >= 0 and a P; else the paper's."""
    notes = []
    for model, P_of in ((ws.model, ws.P), (builtin_model("paper"), None)):
        mode = marginal_mode(model.A, ws.tol)
        if mode is None:
            notes.append(f"{model.name}: A is Hurwitz, so synchronization without a spanning "
                         "tree is possible; the necessity of (c) then rests on the H2 part "
                         "(two source components carry independent disturbances)")
            continue
        try:
            P = P_of().X if P_of else riccati.solve_P_checked(model, ws.tol).X
        except VerifyError as exc:
            notes.append(f"{model.name}: no P ({exc})")
            continue
        return model, P, mode, notes
    raise SolverError("no witness agent: " + "; ".join(notes))


@claims.claim(
    "nec.spanning_tree",
    ref="Theorem 1 (mainthm2) 1 'only if' (c); Theorem 2 (mainthm4) 1 'only if' (d) "
        "('It is well-known that state synchronization is impossible ... without a directed "
        "spanning tree')",
    statement="Without a directed spanning tree L-bar is singular, and with L-bar v = 0 and "
              "A a = lambda a (Re lambda >= 0), (v (x) a, 0) is an eigenvector of Protocol 1's "
              "sync-error loop with eigenvalue lambda: the components never converge."
              f" Basis: {GENERAL}.")
def nec_spanning_tree(ws):
    model, P, mode, notes = _witness_agent(ws)
    own_graphs = [g for g in ws.graphs if not g.has_spanning_tree()]
    usable = [g for g in own_graphs if g.N <= IDENTITY_MAX_NODES]
    if usable:
        graphs, graph_source = usable, OWN
        why = ("the selection's own graph(s) without a directed spanning tree: "
               + "; ".join(conditions.spanning_tree(g).reason for g in usable))
        if len(usable) < len(own_graphs):
            notes.append(f"graphs with more than {IDENTITY_MAX_NODES} nodes skipped: "
                         f"{_names(g for g in own_graphs if g not in usable)}")
    else:
        graphs = [builtin_graph(g) for g in NOSPAN_GRAPHS] + [_two_components()]
        graph_source = BUILT_IN
        why = ("built-in graphs without a spanning tree, since every graph of the selection "
               "has one" if not own_graphs else
               f"built-in graphs without a spanning tree, since the selection's own "
               f"({_names(own_graphs)}) have more than {IDENTITY_MAX_NODES} nodes")
    if model is not ws.model:
        why += f"; the agent is {model.name}, since {notes[0] if notes else 'see notes'}"
    cases, exact = [], True
    for graph in graphs:
        for rho in IDENTITY_RHOS:
            w = spanning_tree_witness(model, graph, rho, P, mode)
            ok = w is not None and w["holds"] and w["not_certified"]
            exact &= bool(w and w["exact"])
            cases.append(Case(graph.name, rho, None, None, None,
                              Verdict.HOLDS if ok else Verdict.INCONCLUSIVE,
                              extra={"witness": w, "reason": _tree_reason(w, graph)}))
    witness = witness_info(
        graph_source, [model], graphs, why,
        model_kind="the selection's model" if model is ws.model else "the built-in agent",
        graph_kind=("the selection's graph" if graph_source == OWN else "the built-in graph")
        + ("s" if len(graphs) > 1 else ""))
    witness["witness_model_source"] = OWN if model is ws.model else BUILT_IN
    return _result(
        "nec.spanning_tree", cases, Rigor.SYMBOLIC if exact else Rigor.NUMERICAL,
        "general argument (any protocol of the form (protoco1)): a singular L-bar leaves the "
        "mode lambda of A undamped along v (x) a; witnessed on "
        f"{len(graphs)} graph(s) without a spanning tree with {model.name}'s mode lambda = "
        f"{_lam_text(mode[0])} (L-bar v = 0 "
        f"{'exactly in rationals' if exact else 'to rounding'}); "
        "the Hurwitz certificate does not certify any of these loops", GENERAL, ws,
        "null vector of L-bar (exact rationals), eigenvector of A, eigenvector identity of "
        "Protocol 1's sync-error loop, Lyapunov certificate",
        f"{len(graphs)} graph(s) x {len(IDENTITY_RHOS)} rho",
        details={"notes": notes}, tolerance=_constants(), witness=witness)


def _tree_reason(w, graph):
    if w is None:
        return f"{graph.name}: L-bar is nonsingular, no null vector"
    if not w["holds"]:
        return f"{graph.name}: residual {w['residual']:.1e} > {w['residual_tolerance']:.1e}"
    if not w["not_certified"]:
        return f"{graph.name}: the loop was certified Hurwitz ({w['certificate']['reason']})"
    return (f"{graph.name}: eigenvector identity residual {w['residual']:.1e}; certificate "
            f"{w['certificate']['status']}")


# --------------------------------------------------------------------------- closed LHP


def scaled_graph(graph, eps):
    """The graph with every weight multiplied by eps (L-bar -> eps L-bar)."""
    return Graph.from_edges(graph.N, [(i, j, eps * w) for i, j, w in graph.edges()],
                            name=f"{graph.name}*{eps:g}")


def shifted_witness(model, tol):
    """A + sigma I with the rightmost eigenvalue moved to Re = UNSTABLE_SHIFT, and its P.

    Returns
    -------
    (AgentModel, P) ; raises VerifyError when the shifted pair has no P.
    """
    sigma = UNSTABLE_SHIFT - float(np.max(np.linalg.eigvals(model.A).real))
    shifted = AgentModel(f"{model.name}{sigma:+g}I", model.A + sigma * np.eye(model.n),
                         model.B, model.C, model.E)
    return shifted, riccati.solve_P_checked(shifted, tol).X


def exact_instability(A, graph, rho=CLOSED_LHP_RHO):
    """The exact witness that Protocol 1's loop on ``graph`` with weights scaled by a small
    eps is unstable, for A with an eigenvalue in the open right half plane (as stored).

    The e-block I kron A - rho eps L-bar kron I of the block-triangular sync-error loop
    (newsystem2, newsystem22; the same block in Protocol 2's newsystem3) has the eigenvalues
    mu - rho eps lambda (mu in eig(A), lambda in eig(L-bar): a Kronecker sum). With mu the
    root of A's exact characteristic polynomial whose real part is proved >= r > 0 (isolated
    over Q) and |lambda| <= l = ||L-bar||_inf (exact, from the weights as stored), every
    eps <= r / (2 rho l) leaves Re(mu - rho eps lambda) >= r / 2 > 0.

    Returns
    -------
    dict or None
        ``eps`` (a float <= the exact bound), ``real_part_lower`` r, ``lbar_inf_norm`` l, the
        text; None when A has no eigenvalue proved in the open right half plane (or it is too
        large for the exact test).
    """
    from fractions import Fraction

    A = np.asarray(A, float)
    if A.shape[0] > conditions.EXACT_SPECTRUM_MAX_ORDER:
        return None
    _, loc = exact_spectrum.eigenvalue_location(A)
    if loc is None or loc.rhp == 0:
        return None
    r = max(root["real_enclosure"][0] for root in loc.roots if root["side"] == "rhp")
    Lbar = _exact_reduced_laplacian(graph)
    ell = max(sum(abs(Fraction(int(x.p), int(x.q))) for x in Lbar.row(i))
              for i in range(Lbar.rows))
    bound = Fraction(r) / (2 * Fraction(rho).limit_denominator(10**12) * ell) \
        if ell else Fraction(1)
    eps = float(bound)
    if Fraction(eps) > bound:
        eps = float(np.nextafter(eps, 0.0))
    return {"eps": eps, "real_part_lower": r, "lbar_inf_norm": float(ell), "rho": rho,
            "text": (f"exactly: A as stored has an eigenvalue mu with Re mu >= {r:.6g} "
                     f"(isolated over Q), and |lambda| <= ||L-bar||_inf = {float(ell):.6g} for "
                     f"every eigenvalue of {graph.name}'s L-bar, so the block I kron A - rho "
                     f"eps L-bar kron I of the block-triangular loop (rho = {rho:g}) has an "
                     f"eigenvalue with Re >= {r / 2:.6g} > 0 for eps <= {eps:.6g}: the loop on "
                     f"{graph.name}*{eps:.6g} is unstable")}


def certificate_shift(model, P):
    """A shift s > 0 for the small-epsilon certificates: the middle of the widest gap between
    0 and the rightmost real part of eig(A) among the real parts of eig(A) and eig(A - F)
    (F = rho B B'P), the eigenvalues of Protocol 1's loop at epsilon = 0.

    The inertia of A_red - s I (an eigenvalue with Re > s certified) proves A_red unstable,
    and stays decidable when A has other eigenvalues on the imaginary axis (an integrator
    chain beside the unstable mode), which would leave A_red's own certificate undecided."""
    F = CLOSED_LHP_RHO * model.B @ model.B.T @ P
    reals = np.concatenate([np.linalg.eigvals(model.A).real,
                            np.linalg.eigvals(model.A - F).real])
    top = float(np.max(np.linalg.eigvals(model.A).real))
    if not top > 0:
        return None   # float64 does not see the eigenvalue in the right half plane
    points = np.unique(np.clip(np.concatenate([[0.0, top], reals]), 0.0, top))
    gaps = np.diff(points)
    k = int(np.argmax(gaps))
    return float((points[k] + points[k + 1]) / 2)


def _per_graph_witness(small):
    """One case per base graph: witnessed (holds) when the loop at some small eps is certified
    unstable, which is all the argument needs (one graph on which Protocol 1 fails); a small
    eps whose certificate cannot decide (an eigenvalue at the shift, say) is no evidence
    either way and does not spoil the others."""
    out = []
    for name in dict.fromkeys(c.extra["base_graph"] for c in small):
        mine = [c for c in small if c.extra["base_graph"] == name]
        unstable = [c for c in mine if c.extra["status"] == "unstable"]
        verdict = Verdict.HOLDS if unstable else Verdict.INCONCLUSIVE
        at = ", ".join(format(c.extra["epsilon"], "g") for c in unstable)
        why = (f"{name}: certified unstable at eps = {at}" if unstable else
               f"{name}: no small eps certified unstable: "
               + "; ".join(c.extra["reason"] for c in mine))
        out.append(Case(name, CLOSED_LHP_RHO, None, None, None, verdict, extra={
            "epsilons": [c.extra["epsilon"] for c in mine],
            "unstable_at": [c.extra["epsilon"] for c in unstable], "reason": why}))
    return out


def _epsilon_case(model, P, graph, eps, tol, expect_unstable, shift=0.0):
    try:
        g = scaled_graph(graph, eps)
    except InputError as exc:  # eps times a weight leaves the range float64 carries
        return Case(f"{graph.name}*{eps:g}", CLOSED_LHP_RHO, None, None, None,
                    Verdict.INCONCLUSIVE if expect_unstable else Verdict.NOT_APPLICABLE,
                    extra={"epsilon": eps, "base_graph": graph.name, "status": "not tried",
                           "unstable_count": None,
                           "role": "small epsilon (must be unstable)" if expect_unstable
                           else "large epsilon (information)",
                           "reason": f"{graph.name}, eps = {eps:g}: not tried, the scaled "
                                     f"weights leave the range of graph weights ({exc.expected})"})
    A_red = protocols.protocol1(model.with_full_state(), g, CLOSED_LHP_RHO, P).sync_error.A
    used = shift if expect_unstable else 0.0
    cert = hurwitz_certificate(A_red - used * np.eye(A_red.shape[0]), tol)
    if expect_unstable:
        verdict = Verdict.HOLDS if cert.status == "unstable" else Verdict.INCONCLUSIVE
    else:
        verdict = Verdict.NOT_APPLICABLE  # information only: never counted as evidence
    what = (f"A_red - {used:.3g} I (an eigenvalue with Re > {used:.3g} certified makes "
            "A_red unstable)" if used else "A_red")
    return Case(g.name, CLOSED_LHP_RHO, None, None, None, verdict, extra={
        "epsilon": eps, "base_graph": graph.name, "status": cert.status,
        "unstable_count": cert.unstable_count, "certified_matrix": what,
        "certificate_shift": used,
        "computed_spectral_abscissa": float(np.max(np.linalg.eigvals(A_red).real)),
        "role": "small epsilon (must be unstable)" if expect_unstable
        else "large epsilon (information)",
        "reason": f"{graph.name}, eps = {eps:g}, certificate of {what}: {cert.reason}"})


def _closed_lhp_agent(ws):
    """(model, P, gain name, source, why, notes) of nec.closed_lhp: the selection's model
    itself when it has an eigenvalue in the open right half plane (with its P of (arespecial),
    or the identity gain when it has none: any gain, the argument is general); else A shifted
    to Re = UNSTABLE_SHIFT (the selection's model's, or the paper's when that has no P)."""
    own = conditions.closed_lhp(ws.model.A, ws.tol)
    notes = []
    if own.holds is False:
        try:
            return (ws.model, ws.P().X, "P of (arespecial)", OWN,
                    f"since it fails (b): {own.reason}", notes, own)
        except VerifyError as exc:
            notes.append(f"{ws.model.name} has no P of (arespecial) ({exc}): the identity "
                         "gain is used (the continuity argument holds for any gain)")
            return (ws.model, np.eye(ws.model.n), "identity", OWN,
                    f"since it fails (b): {own.reason}", notes, own)
    since = ("since the selection's model satisfies (b)" if own.holds else
             f"since (b) is undecidable for the selection's model ({own.reason})")
    try:
        model, P = shifted_witness(ws.model, ws.tol)
        why = f"the selection's model '{ws.model.name}' shifted right, {since}"
    except VerifyError as exc:
        notes.append(f"{ws.model.name} shifted has no P ({exc}); using the paper's model")
        model, P = shifted_witness(builtin_model("paper"), ws.tol)
        why = (f"the paper's model shifted right, {since} (and '{ws.model.name}' shifted has "
               "no P)")
    return model, P, "P of (arespecial)", BUILT_IN, why, notes, own


@claims.claim(
    "nec.closed_lhp",
    ref="Theorem 1 (mainthm2) 1 'only if' (b) ('By letting L-bar -> 0 ...'); Theorem 2 "
        "(mainthm4) 1 'only if' (b) ('similar to Theorem 1')",
    statement="With an eigenvalue of A in the open right half plane, the sync-error loop "
              "cannot be stable for every graph: scaling the weights by epsilon -> 0, "
              "Protocol 1's loop at rho = 1 is unstable."
              f" Basis: {GENERAL}.")
def nec_closed_lhp(ws):
    model, P, gain, source, why, notes, own = _closed_lhp_agent(ws)
    graphs, graph_note = _first_tree_graph(ws)
    exact = {g.name: exact_instability(model.A, g) for g in graphs}
    shift = certificate_shift(model, P)
    if shift is None:
        notes.append("float64 does not see the eigenvalue in the open right half plane (every "
                     "computed real part is <= 0): no float certificate of instability is tried")
    small = ([_epsilon_case(model, P, g, e, ws.tol, True, shift)
              for g in graphs for e in SMALL_EPSILONS] if shift is not None else [])
    large = [_epsilon_case(model, P, g, e, ws.tol, False) for g in graphs for e in LARGE_EPSILONS]
    witnessed = _exact_or_float_witness(graphs, exact, small)
    certified = [c for c in small if c.extra["status"] == "unstable"]
    counts = {f"{c.extra['base_graph']}*{c.extra['epsilon']:g}": c.extra["unstable_count"]
              for c in certified}
    not_certified = sorted({c.extra["epsilon"] for c in small} -
                           {c.extra["epsilon"] for c in certified}, reverse=True)
    stable_large = [c.graph for c in large if c.extra["status"] == "hurwitz"]
    rightmost = float(np.max(np.linalg.eigvals(model.A).real))
    tail = (f"for {', '.join(stable_large)} the same loop is certified Hurwitz, so the failure "
            "is for some graphs, as the necessity needs" if stable_large else
            f"no large eps tried ({numbers_text(LARGE_EPSILONS)}) gives a certified Hurwitz loop "
            "(information only)")
    shown = ", ".join(f"{k}: {v}" for k, v in counts.items())
    missed = (f"; at eps = {numbers_text(not_certified)} not certified on every graph (see "
              "details.epsilon_cases)" if not_certified else "")
    floats = (f"in floating point, Protocol 1's loop scaled by eps is certified unstable at "
              f"{', '.join(counts)} (an eigenvalue with Re > {shift:.3g}: inertia of A_red - "
              f"{shift:.3g} I; eigenvalues to its right: {shown}){missed}"
              if shift is not None and certified else
              f"in floating point, no scaled loop is certified unstable (eps = "
              f"{numbers_text(SMALL_EPSILONS)}; see details.epsilon_cases)" if shift is not None
              else "no float certificate (float64 does not see the eigenvalue)")
    proof = "; ".join(e["text"] for e in exact.values() if e)
    reason = (f"general argument by continuity of eigenvalues (any protocol of the form "
              f"(protoco1)): with {model.name} (computed rightmost real part {rightmost:.6g}) "
              f"and gain {gain}: " + (proof + "; " if proof else "") + f"{floats}; {tail}")
    witness = witness_info(source, [model], graphs, why, graph_note)
    symbolic = all(exact.values()) and bool(exact)
    return _result("nec.closed_lhp", witnessed, Rigor.SYMBOLIC if symbolic else Rigor.NUMERICAL,
                   reason, GENERAL, ws,
                   "exactly: a root of A's characteristic polynomial isolated in the open "
                   "right half plane and ||L-bar||_inf bound the e-block's eigenvalues; in "
                   "floating point, the inertia of a checked Lyapunov solution "
                   "(verify.numerics.lyapunov), as a cross-check",
                   f"{len(graphs)} graph(s) x ({len(small)} small + {len(large)} large epsilon "
                   "certificates, and the exact argument)",
                   details={"witness_model_data": model.to_dict(), "gain": gain,
                            "own_condition": own.to_dict(), "notes": notes,
                            "exact_witness": exact,
                            "epsilon_cases": [c.to_dict() for c in small],
                            "large_epsilon_information": [c.to_dict() for c in large]},
                   tolerance={"shift": UNSTABLE_SHIFT, "rho": CLOSED_LHP_RHO,
                              "certificate_shift": shift}, witness=witness)


def _exact_or_float_witness(graphs, exact, small):
    """One case per graph: witnessed exactly (exact_instability), or else by a float
    certificate of instability at some small eps (_per_graph_witness)."""
    floats = {c.graph: c for c in _per_graph_witness(small)}
    out = []
    for g in graphs:
        e = exact.get(g.name)
        if e:
            out.append(Case(g.name, CLOSED_LHP_RHO, None, None, None, Verdict.HOLDS, extra={
                "eps": e["eps"], "exact": True, "reason": f"{g.name}: {e['text']}"}))
        elif g.name in floats:
            out.append(floats[g.name])
        else:
            out.append(Case(g.name, CLOSED_LHP_RHO, None, None, None, Verdict.INCONCLUSIVE,
                            extra={"reason": f"{g.name}: no exact witness (A has no eigenvalue "
                                             "proved in the open right half plane, or is too "
                                             "large) and no float certificate"}))
    return out
