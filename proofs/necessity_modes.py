"""The "only if" of (a): stabilizability and detectability are necessary, witnessed by exact
eigenvectors of the sync-error loop with an eigenvalue on or right of the imaginary axis, for
every rho and every gain (any protocol of the form (protoco1)). The shared machinery and the
conventions are in proofs.necessity.
"""

import numpy as np

from proofs.necessity import (BUILT_IN, GENERAL, IDENTITY_MAX_NODES, IDENTITY_RHOS, OWN,
                              PAPER_DELTA, WITNESS_DELTAS, WITNESS_EIGENVALUES, _classify,
                              _constants, _gains, _lam_json, _lam_text, _mode_json, _mode_text,
                              _q_admissibility, _residual_tol, _result, _vec_json, numbers_text,
                              own_modes,
                              tree_graphs, unobservable_witness, uncontrollable_witness,
                              witness_info)
from verify import claims
from verify.claims import Case, Rigor, Verdict
from verify.core.errors import VerifyError
from verify.numerics import conditions, riccati
from verify.systems import protocols


def check_uncontrollable_mode(model, q, lam, graph, rhos=IDENTITY_RHOS, gains=None,
                              band=0.0, mode_tol=0.0):
    """Check that q is an uncontrollable mode lam of (A, B), Re lam >= 0, and that every
    row e_k' (x) q' of the x-bar block is a left eigenvector of Protocol 1's and Protocol 2's
    sync-error state matrix with eigenvalue lam, for each rho and gain P (= Q).

    q'(x_i - x_N) then evolves as e^{lam t} whatever the protocol does: u enters only
    through B, and q'B = 0. This is the general necessity argument for (a).

    ``q`` is the row q' (complex for a complex mode). By default the mode must be exact
    (q'A = lam q' and q'B = 0 with zero residual) and Re lam >= 0; a computed mode of a
    model's own (see :func:`own_modes`) passes ``mode_tol`` (the residuals' tolerance) and
    ``band`` (Re lam >= -band: on the axis to within the eigenvalue error band, which the
    condition itself settles).

    Returns
    -------
    dict
        ``mode_residual`` ||q'A - lam q'||, ``coupling`` ||q'B||, ``loops`` (one record per
        protocol, rho and gain with its residual max |W A_red - lam W| and class),
        ``witness`` (bool: every part holds) and ``exact`` (every residual is 0).
    """
    A, B = model.A, model.B
    q = _as_vector(q)
    out = {"mode_residual": float(np.max(np.abs(q @ A - lam * q))),
           "coupling": float(np.max(np.abs(q @ B))), "eigenvalue": _lam_json(lam), "loops": []}
    gains = gains or _gains(model.n)
    for rho in rhos:
        for label, G in gains:
            for protocol in ("full", "partial"):
                loop = (protocols.protocol1(model.with_full_state(), graph, rho, G)
                        if protocol == "full"
                        else protocols.protocol2(model, graph, rho, WITNESS_DELTAS[0], G, G))
                out["loops"].append(_left_identity(loop, q, lam, protocol, rho, label))
    return _conclude_eigenvector_witness(out, lam, band, mode_tol)


def _as_vector(v):
    v = np.asarray(v)
    return v.astype(complex) if np.iscomplexobj(v) else v.astype(float)


def _conclude_eigenvector_witness(out, lam, band=0.0, mode_tol=0.0):
    """'exact' when the mode and its decoupling are exact and every loop identity is exact;
    'witness' when the mode is not stable (Re lam >= -band), the mode and decoupling
    residuals are within ``mode_tol`` (0: exact) and no loop identity fails."""
    exact_mode = out["mode_residual"] == 0 and out["coupling"] == 0
    mode_ok = out["mode_residual"] <= mode_tol and out["coupling"] <= mode_tol
    out.update({"mode_tolerance": mode_tol, "eigenvalue_band": band})
    out["exact"] = exact_mode and all(r["class"] == "exact" for r in out["loops"])
    out["witness"] = bool(np.real(lam) >= -band and mode_ok
                          and all(r["class"] != "fails" for r in out["loops"]))
    return out


def _left_identity(loop, q, lam, protocol, rho, label):
    A_red = loop.sync_error.A
    N, n = loop.N, loop.n
    W = np.zeros((N - 1, A_red.shape[0]), dtype=q.dtype)
    for k in range(N - 1):
        W[k, k * n:(k + 1) * n] = q
    residual = float(np.max(np.abs(W @ A_red - lam * W)))
    return {"protocol": protocol, "rho": rho, "gain": label, "residual": residual,
            "class": _classify(residual, _residual_tol(A_red, W[0]))}


@claims.claim(
    "nec.stabilizable",
    ref="Theorem 1 (mainthm2) 1 'only if' (a); Theorem 2 (mainthm4) 1 'only if' (a) "
        "('similar to Theorem 1')",
    statement="Without (a) no protocol of the form (protoco1) synchronizes: an "
              "uncontrollable mode lambda with Re(lambda) >= 0 (q'A = lambda q', q'B = 0) "
              "makes q'(x_i - x_j) evolve as e^{lambda t}."
              f" Basis: {GENERAL}.")
def nec_stabilizable(ws):
    own_cond = conditions.stabilizable(ws.model.A, ws.model.B, ws.tol)
    graphs, graph_note = tree_graphs(ws, IDENTITY_MAX_NODES)
    witnesses, why = _eigenvector_witnesses(
        ws, own_cond, "(a)", "left", uncontrollable_witness,
        lambda m: conditions.stabilizable(m.A, m.B, ws.tol), "uncontrollable")
    cases, exact = [], True
    for model, mode, cond in witnesses:
        q, lam = mode["vector"], mode["eigenvalue"]
        lam = lam.real if lam.imag == 0 else lam
        for graph in graphs:
            check = check_uncontrollable_mode(model, q, lam, graph, band=mode["band"],
                                              mode_tol=mode["tolerance"])
            exact &= check["exact"]
            ok = check["witness"] and cond.holds is False
            cases.append(Case(graph.name, None, None, None, None,
                              Verdict.HOLDS if ok else Verdict.INCONCLUSIVE, extra={
                                  "witness_model": model.to_dict(), "q": _vec_json(q),
                                  "eigenvalue": _lam_json(lam), "mode": _mode_json(mode),
                                  "condition": cond.to_dict(), "check": check,
                                  "reason": _stab_reason(check, cond, lam)}))
    source = OWN if witnesses and witnesses[0][0] is ws.model else BUILT_IN
    witness = witness_info(source, _unique_models(witnesses), graphs, why, graph_note)
    modes = [_lam_text(m["eigenvalue"]) for _, m, _ in witnesses]
    return _result(
        "nec.stabilizable", cases, Rigor.SYMBOLIC if exact else Rigor.NUMERICAL,
        "general argument (any protocol of the form (protoco1)): q'(x_i - x_j) = "
        "e^{lambda t} q'(x_i(0) - x_j(0)) for an uncontrollable mode lambda with Re >= 0; "
        f"witnessed {'exactly' if exact else 'to rounding'}: the rows e_k' (x) q' of the "
        "sync-error loops of Protocols 1 and 2 are left eigenvectors with eigenvalue lambda "
        f"in [{', '.join(modes)}] for rho = "
        f"{numbers_text(IDENTITY_RHOS)} and every gain tried",
        GENERAL, ws,
        ("the selection's model's own uncontrollable mode" if source == OWN else
         "the selection's model with an appended uncontrollable mode") +
        "; left-eigenvector identity of the sync-error state matrix",
        f"{len(witnesses)} witness mode(s) x {len(graphs)} graph(s) x "
        f"{len(IDENTITY_RHOS)} rho x 2 gains x 2 protocols",
        details={"own_condition": own_cond.to_dict()}, tolerance=_constants(),
        witness=witness)


def _unique_models(witnesses):
    out = []
    for model, _, _ in witnesses:
        if all(model is not m for m in out):
            out.append(model)
    return out


def _eigenvector_witnesses(ws, own_cond, letter, side, append, condition_of, word):
    """The witnesses of nec.stabilizable (side "left") and nec.detectable (side "right"):
    the selection's model's own modes when it fails the condition, else the model with an
    appended mode lambda in WITNESS_EIGENVALUES (``append(model, lam)``).

    Returns
    -------
    (list of (AgentModel, mode dict, Condition), why)
    """
    G = ws.model.B if side == "left" else ws.model.C
    if own_cond.holds is False:
        modes = own_modes(ws.model.A, G, side, ws.tol)
        if modes:
            listed = "; ".join(_mode_text(m, "q" if side == "left" else "v") for m in modes)
            return ([(ws.model, m, own_cond) for m in modes],
                    f"its own {word} mode(s) ({listed}), since it fails {letter}: "
                    f"{own_cond.reason}")
        since = (f"since no {word} mode of it could be isolated in floating point although "
                 f"it fails {letter} ({own_cond.reason})")
    elif own_cond.holds is None:
        since = f"since {letter} is undecidable for it ({own_cond.reason})"
    else:
        since = f"since the selection's model satisfies {letter}"
    why = f"the selection's model '{ws.model.name}' with an appended {word} mode, {since}"
    out = []
    for lam in WITNESS_EIGENVALUES:
        model, vec = append(ws.model, lam)
        out.append((model, {"eigenvalue": complex(lam), "vector": vec, "exact": True,
                            "sigma_min": 0.0, "band": 0.0, "tolerance": 0.0},
                    condition_of(model)))
    return out, why


def _stab_reason(check, cond, lam):
    if cond.holds is not False:
        return f"the witness model is not recognized as non-stabilizable: {cond.reason}"
    if not check["witness"]:
        bad = [r for r in check["loops"] if r["class"] == "fails"]
        return f"the left-eigenvector identity fails: {bad[:1]}"
    return (f"lambda = {_lam_text(lam)}: identity "
            f"{'exact' if check['exact'] else 'to rounding'}")


# ---------------------------------------------------------------------------- detectable


def check_unobservable_mode(model, v, lam, graph, rhos=IDENTITY_RHOS, P_gains=None,
                            Q_gains=None, deltas=WITNESS_DELTAS, band=0.0, mode_tol=0.0):
    """Check that v is an unobservable mode lam of (C, A), Re lam >= 0, and that
    (e_k (x) v, 0, 0) is a right eigenvector of Protocol 2's sync-error state matrix with
    eigenvalue lam, for each rho, gain P, gain Q and delta.

    With x-bar(0) = e_k (x) v and every protocol state 0, zeta = 0 forever (C v = 0), so the
    protocol never acts and x-bar grows as e^{lam t}: the general necessity argument for
    detectability. ``band`` and ``mode_tol`` as in :func:`check_uncontrollable_mode`.

    Returns
    -------
    dict
        ``mode_residual`` ||A v - lam v||, ``coupling`` ||C v||, ``loops``, ``witness``,
        ``exact``.
    """
    A, C = model.A, model.C
    v = _as_vector(v)
    out = {"mode_residual": float(np.max(np.abs(A @ v - lam * v))),
           "coupling": float(np.max(np.abs(C @ v))), "eigenvalue": _lam_json(lam), "loops": []}
    P_gains = P_gains or _gains(model.n)
    Q_gains = Q_gains or _gains(model.n)
    for rho in rhos:
        for (pl, P), (ql, Q) in zip(P_gains, Q_gains):
            for delta in deltas:
                loop = protocols.protocol2(model, graph, rho, delta, P, Q)
                out["loops"].append(_right_identity(loop, v, lam, rho, f"P={pl}, Q={ql}",
                                                    delta))
    return _conclude_eigenvector_witness(out, lam, band, mode_tol)


def _right_identity(loop, v, lam, rho, label, delta):
    A_red = loop.sync_error.A
    N, n = loop.N, loop.n
    worst = 0.0
    for k in range(N - 1):
        x = np.zeros(A_red.shape[0], dtype=v.dtype)
        x[k * n:(k + 1) * n] = v
        worst = max(worst, float(np.max(np.abs(A_red @ x - lam * x))))
    return {"protocol": "partial", "rho": rho, "gain": label, "delta": delta,
            "residual": worst, "class": _classify(worst, _residual_tol(A_red, v))}


@claims.claim(
    "nec.detectable",
    ref="Theorem 2 (mainthm4) 1 'only if' (a), second half ('similar to Theorem 1')",
    statement="Without detectability no protocol of the form (protoco1) synchronizes: an "
              "unobservable mode lambda with Re(lambda) >= 0 (A v = lambda v, C v = 0) with "
              "x-bar(0) = e_k (x) v and zero protocol states gives zeta = 0 and x-bar = "
              "e^{lambda t} x-bar(0)."
              f" Basis: {GENERAL}.")
def nec_detectable(ws):
    own_cond = conditions.detectable(ws.model.A, ws.model.C, ws.tol)
    graphs, graph_note = tree_graphs(ws, IDENTITY_MAX_NODES)
    witnesses, why = _eigenvector_witnesses(
        ws, own_cond, "(a) of Theorem 2", "right", unobservable_witness,
        lambda m: conditions.detectable(m.A, m.C, ws.tol), "unobservable")
    cases, exact = [], True
    prepared = {}
    for model, mode, cond in witnesses:
        v, lam = mode["vector"], mode["eigenvalue"]
        lam = lam.real if lam.imag == 0 else lam
        if id(model) not in prepared:
            prepared[id(model)] = (_gains(model.n, _paper_P(model, ws))[-2:],
                                   _q_admissibility(model, IDENTITY_RHOS[0], PAPER_DELTA,
                                                    ws.tol))
        P_gains, q_state = prepared[id(model)]
        for graph in graphs:
            check = check_unobservable_mode(model, v, lam, graph, P_gains=P_gains,
                                            band=mode["band"], mode_tol=mode["tolerance"])
            exact &= check["exact"]
            ok = check["witness"] and cond.holds is False
            cases.append(Case(graph.name, None, None, None, None,
                              Verdict.HOLDS if ok else Verdict.INCONCLUSIVE, extra={
                                  "witness_model": model.to_dict(), "v": _vec_json(v),
                                  "eigenvalue": _lam_json(lam), "mode": _mode_json(mode),
                                  "condition": cond.to_dict(),
                                  "Q_rho_admissible_at_paper_delta_rho1": q_state,
                                  "check": check, "reason": _det_reason(check, cond, lam)}))
    source = OWN if witnesses and witnesses[0][0] is ws.model else BUILT_IN
    witness = witness_info(source, _unique_models(witnesses), graphs, why, graph_note)
    modes = [_lam_text(m["eigenvalue"]) for _, m, _ in witnesses]
    return _result(
        "nec.detectable", cases, Rigor.SYMBOLIC if exact else Rigor.NUMERICAL,
        "general argument (any protocol of the form (protoco1)): an unobservable mode "
        f"lambda with Re >= 0 is invisible to zeta; witnessed "
        f"{'exactly' if exact else 'to rounding'}: (e_k (x) v, 0, 0) is a right eigenvector "
        f"of Protocol 2's sync-error loop with eigenvalue lambda in [{', '.join(modes)}] for "
        f"rho = {numbers_text(IDENTITY_RHOS)}, every P, Q and delta tried (Q_rho of (arespecial3) "
        "itself does not exist for such a model)", GENERAL, ws,
        ("the selection's model's own unobservable mode" if source == OWN else
         "the selection's model with an appended unobservable, controllable mode") +
        "; right-eigenvector identity of Protocol 2's sync-error state matrix",
        f"{len(witnesses)} witness mode(s) x {len(graphs)} graph(s) x "
        f"{len(IDENTITY_RHOS)} rho x 2 gains x 2 delta",
        details={"own_condition": own_cond.to_dict()}, tolerance=_constants(),
        witness=witness)


def _paper_P(model, ws):
    """The witness's own P of (arespecial), when it exists, as an extra gain."""
    try:
        return [("P of (arespecial)", riccati.solve_P_checked(model, ws.tol).X)]
    except VerifyError:
        return []


def _det_reason(check, cond, lam):
    if cond.holds is not False:
        return f"the witness model is not recognized as undetectable: {cond.reason}"
    if not check["witness"]:
        bad = [r for r in check["loops"] if r["class"] == "fails"]
        return f"the right-eigenvector identity fails: {bad[:1]}"
    return (f"lambda = {_lam_text(lam)}: identity "
            f"{'exact' if check['exact'] else 'to rounding'}")
