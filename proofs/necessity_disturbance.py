"""The "only if" of the disturbance conditions: im E in im B (a lower bound on the H2 norm
uniform in rho and the protocol, proved) and minimum phase, left invertibility (no admissible
Q_rho for the paper's protocol; the general claim cited). The shared machinery and the
conventions are in proofs.necessity.
"""

import math

import numpy as np

from proofs.necessity import (BUILT_IN, C_MINPHASE, C_NONMINPHASE, DI_A, DI_B, E_INSIDE, E_OUTSIDE,
                              OWN, AgentModel, DELTA_GRID, GENERAL,
                              H2_RHOS, LITERATURE, MINPHASE_RHOS, PLATEAU_RATIO,
                              _first_tree_graph, _q_admissibility,
                              _result, numbers_text, witness_info)
from verify.certify import certify_lower
from verify import claims
from verify.numerics import conditions, norms, riccati, riccati_mp
from verify.numerics.riccati_obstruction import riccati_zero_obstruction
from verify.systems import protocols
from verify.claims import Case, Rigor, Verdict
from verify.core.errors import VerifyError
from verify.core.tolerances import EPS


# ------------------------------------------------------------------------ im E in im B


def h2_sequence(model, graph, rhos, tol):
    """||T_{w x-bar}||_H2 of Protocol 1 at each rho (None where it cannot be trusted)."""
    P = riccati.solve_P_checked(model, tol).X
    values = []
    for rho in rhos:
        red = protocols.protocol1(model.with_full_state(), graph, rho, P).sync_error
        try:
            values.append(float(norms.h2_norm(red.A, red.B, red.C, tol).value))
        except VerifyError:
            values.append(None)
    return values


def _ratio(values):
    if len(values) < 2 or values[-1] is None or not values[-2]:
        return None
    return values[-1] / values[-2]


@claims.claim(
    "nec.imE_in_imB",
    ref="Theorem 1 (mainthm2) 1 'only if' (d) ([saberi-lin-stoorvogel, Corollary 2.4]); "
        "Theorem 2 (mainthm4) 1 'only if' (e) ([saberi-lin-stoorvogel, Theorem 2.3])",
    statement="With im E not in im B, H2 almost synchronization fails: for every protocol of "
              "the form (protoco1) the H2 norm of T_{w x-bar} is bounded below uniformly in "
              "rho (for the paper's Protocol 1 it does not go to 0)."
              f" Basis: {GENERAL}.")
def nec_imE_in_imB(ws):
    graphs, graph_note = _first_tree_graph(ws)
    graph = graphs[0]
    own = conditions.im_E_in_im_B(ws.model.B, ws.model.E, ws.tol)
    notes, pair = [], None
    if own.holds is False:
        control = _projected_control(ws.model)
        try:
            h2w, h2c = (h2_sequence(m, graph, H2_RHOS, ws.tol) for m in (ws.model, control))
            if None in h2w or None in h2c:
                notes.append(f"{ws.model.name}: Protocol 1's loop on {graph.name} has no "
                             f"trusted H2 norm at every rho ({_fmt_list(h2w)}): the built-in "
                             "counterexample is used")
            else:
                pair = (ws.model, control, h2w, h2c, OWN,
                        f"since it fails (d) of Theorem 1 / (e) of Theorem 2: {own.reason}; "
                        f"control: the same agent with E replaced as the control's name "
                        f"says ('{control.name}')")
        except VerifyError as exc:
            notes.append(f"{ws.model.name}: no Protocol 1 witness ({exc}): the built-in "
                         "counterexample is used")
    if pair is None:
        witness = AgentModel("double-integrator, E = e1", DI_A, DI_B, None, E_OUTSIDE)
        control = AgentModel("double-integrator, E = e2", DI_A, DI_B, None, E_INSIDE)
        h2w, h2c = (h2_sequence(m, graph, H2_RHOS, ws.tol) for m in (witness, control))
        since = ("since the selection's model satisfies (d)/(e)" if own.holds else
                 f"since (d)/(e) is undecidable for the selection's model ({own.reason})"
                 if own.holds is None else
                 f"since the selection's model '{ws.model.name}', which fails (d)/(e), gives "
                 "no Protocol 1 witness (see notes)")
        pair = (witness, control, h2w, h2c, BUILT_IN,
                f"{since}; control: the same agent with E = e2 inside im B")
    model, control, h2w, h2c, source, why = pair
    cond = own if source == OWN else conditions.im_E_in_im_B(model.B, model.E, ws.tol)
    rw, rc = _ratio(h2w), _ratio(h2c)
    lower = certify_lower.h2_lower_bound(model, graph.N)
    proved = bool(cond.holds is False and lower is not None and lower["proved"]
                  and lower["value"] > 0)
    floats_ok = (rw is not None and rw > PLATEAU_RATIO and rc is not None
                 and rc < PLATEAU_RATIO)
    consistent = all(h is None or h >= lower["value"] for h in h2w) if proved else True
    ok = cond.holds is False and (proved and consistent or floats_ok and not proved)
    case = Case(graph.name, H2_RHOS[-1], None, lower["value"] if proved else PLATEAU_RATIO,
                min((h for h in h2w if h is not None), default=None) if proved else rw,
                Verdict.HOLDS if ok else Verdict.INCONCLUSIVE, extra={
                    "rhos": list(H2_RHOS), "h2_witness": h2w, "h2_control": h2c,
                    "ratio_witness": rw, "ratio_control": rc, "condition": cond.to_dict(),
                    "lower_bound": lower, "float_values_above_the_bound": consistent,
                    "reason": f"h2 of {model.name}: {_fmt_list(h2w)}; of the control "
                              f"{control.name}: {_fmt_list(h2c)}"})
    if proved:
        reason = (f"general argument (any protocol of the form (protoco1), every rho): "
                  f"{lower['reason']}; cross-check, the paper's Protocol 1 on {graph.name}: "
                  f"H2 = {_fmt_list(h2w)} at rho = {numbers_text(H2_RHOS)}, each above the bound"
                  + ("" if consistent else " (NOT: the float values contradict the bound)"))
    else:
        reason = (f"witnessed for the paper's Protocol 1 only; the general claim rests on "
                  f"[saberi-lin-stoorvogel]: with E outside im B, ||T_w x-bar||_H2 = "
                  f"{_fmt_list(h2w)} at rho = {numbers_text(H2_RHOS)} (last ratio {rw:.3g} > "
                  f"{PLATEAU_RATIO}: it plateaus), while the control with E inside im B decays "
                  f"({_fmt_list(h2c)}, last ratio {rc:.3g})") if ok else ""
    witness = witness_info(source, [model], [graph], why, graph_note)
    return _result("nec.imE_in_imB", [case], Rigor.CERTIFIED if proved and ok else
                   Rigor.NUMERICAL, reason, GENERAL if proved and ok else LITERATURE, ws,
                   "a lower bound on the H2 norm uniform in rho and in the protocol, proved "
                   "in ball arithmetic (verify.certify.certify_lower); the H2 norms of "
                   "Protocol 1's "
                   "sync-error realization (verify.numerics.norms.h2_norm) as a cross-check",
                   f"every rho and protocol by the bound; {len(H2_RHOS)} rho values, 2 models "
                   "cross-checked",
                   details={"witness_model_data": model.to_dict(),
                            "control_model": control.to_dict(),
                            "own_condition": own.to_dict(), "notes": notes},
                   tolerance={"plateau_ratio": PLATEAU_RATIO}, witness=witness)


def _projected_control(model):
    """The control of a model with E outside im B: E replaced by its projection B B^+ E onto
    im B (by B itself when that projection is zero)."""
    E = model.B @ np.linalg.pinv(model.B) @ model.E
    if not np.any(np.abs(E) > EPS * max(np.abs(model.E).max(), 1.0)):
        return AgentModel(f"{model.name}, E = B", model.A, model.B, model.C, model.B)
    return AgentModel(f"{model.name}, E = B B^+ E", model.A, model.B, model.C, E)


def _high(precisions):
    return sum(p != "float64" for p in precisions)


def _fmt_list(values):
    return "[" + ", ".join("n/a" if v is None else f"{v:.4g}" for v in values) + "]"


# ------------------------------------------------------------------------ minimum phase


def admissibility_table(model, rhos, deltas, tol):
    """For each rho, the answers "yes" / "no" / "unknown" of (arespecial3) on the deltas."""
    return {rho: [_q_admissibility(model, rho, d, tol) for d in deltas] for rho in rhos}


def decided_admissibility_table(model, rhos, deltas, tol):
    """:func:`admissibility_table`, with each float64 "unknown" decided again by mpmath at
    ``riccati_mp.DEFAULT_DPS`` digits when the model is small enough (riccati_mp.MAX_ORDER).

    Returns
    -------
    (answers, precisions)
        Both dicts rho -> list over deltas; a precision is "float64" or "mpmath-<dps>".
    """
    answers = admissibility_table(model, rhos, deltas, tol)
    precisions = {rho: ["float64"] * len(deltas) for rho in rhos}
    if model.n > riccati_mp.MAX_ORDER:
        return answers, precisions
    for rho in rhos:
        for k, d in enumerate(deltas):
            if answers[rho][k] == "unknown":
                answers[rho][k] = riccati_mp.admissibility_mp(model, rho, d)
                precisions[rho][k] = f"mpmath-{riccati_mp.DEFAULT_DPS}"
    return answers, precisions


@claims.claim(
    "nec.min_phase_left_invertible",
    ref="Theorem 2 (mainthm4) 1 'only if' (c) ([saberi-lin-stoorvogel, Theorem 2.3])",
    statement="With (A, E, C, 0) not minimum phase, the paper's Protocol 2 cannot be built "
              "for large rho, as H2 almost synchronization needs: (arespecial3) has no "
              "Q_rho > 0 for any delta once rho exceeds a bound set by a zero in the closed "
              "right half plane (every rho >= 1 for the built-in witness, a zero at s = 1)."
              f" Basis: {LITERATURE}.")
def nec_min_phase(ws):
    m = ws.model
    own = conditions.min_phase_left_invertible(m.A, m.E, m.C, ws.tol)
    control = AgentModel("double-integrator, C = [1, 1]", DI_A, DI_B, C_MINPHASE, DI_B)
    if own.holds is False:
        witness, source, cond = m, OWN, own
        why = (f"since it fails (c) of Theorem 2: {own.reason}; control: the built-in "
               f"'{control.name}' (zero at -1)")
    else:
        witness = AgentModel("double-integrator, C = [-1, 1]", DI_A, DI_B, C_NONMINPHASE,
                             DI_B)
        source = BUILT_IN
        cond = conditions.min_phase_left_invertible(witness.A, witness.E, witness.C, ws.tol)
        since = ("since the selection's model satisfies (c)" if own.holds else
                 f"since (c) is undecidable for the selection's model ({own.reason})")
        why = f"{since}; control: the built-in '{control.name}' (zero at -1)"
    obstruction, proved = _obstruction(witness, cond)
    rhos = _grid_rhos(obstruction)
    table, precisions = decided_admissibility_table(witness, rhos, DELTA_GRID, ws.tol)
    control_table = admissibility_table(control, rhos, DELTA_GRID, ws.tol)
    mp_count = sum(_high(p) for p in precisions.values())
    total = len(rhos) * len(DELTA_GRID)
    cases = []
    for rho in rhos:
        answers, ctrl = table[rho], control_table[rho]
        if proved and not obstruction.covers(rho):
            # below the bound the statement says nothing: Q_rho > 0 may exist there
            ok = "yes" in ctrl
        elif proved:  # the argument covers every delta; a float "yes" would contradict it
            ok = "yes" not in answers and "yes" in ctrl
        else:  # a grid alone decides nothing "for large rho"
            ok = False
        cases.append(Case(None, rho, None, None, None,
                          Verdict.HOLDS if ok else Verdict.INCONCLUSIVE, extra={
                              "deltas": list(DELTA_GRID), "answers": answers,
                              "answer_precision": precisions[rho], "control_answers": ctrl,
                              "reason": f"rho = {rho:g}: {witness.name} "
                                        f"{answers.count('no')} no, "
                                        f"{answers.count('unknown')} unknown, "
                                        f"{answers.count('yes')} yes "
                                        f"({_high(precisions[rho])} of them decided by "
                                        f"mpmath); control (zero at -1) "
                                        f"{ctrl.count('yes')} yes"
                                        + _partial_cover(obstruction, proved, rho, answers)
                                        + ("" if proved else NO_GRID_PROOF)}))
    grid = "as a cross-check, " if proved else ""
    from_rho = ("every rho >= 1" if proved and obstruction.covers(1.0) else
                f"every rho > {obstruction.rho_bound:.6g}" if proved else "")
    argument = (f"for {from_rho} and every delta > 0 by the argument: "
                f"{obstruction.text()}; " if proved else
                _not_proved_text(obstruction))
    reason = (f"witnessed for the paper's Protocol 2 only; the general claim rests on "
              f"[saberi-lin-stoorvogel]: {witness.name}"
              f"{' fails (c) (above)' if source == OWN else ': ' + cond.reason}; {argument}"
              f"{grid}on {len(DELTA_GRID)} deltas from {DELTA_GRID[0]:g} to "
              f"{DELTA_GRID[-1]:g} and rho = {numbers_text(rhos)}: "
              f"{_grid_text(table, rhos, obstruction if proved else None)} (each delta "
              f"decided in float64 or, where float64 cannot decide, by mpmath at "
              f"{riccati_mp.DEFAULT_DPS} digits ({mp_count} of {total}); any still "
              "undecidable is counted neither way), while the minimum-phase control (zero at "
              "-1) has admissible deltas at every rho"
              + ("" if proved else NO_GRID_PROOF))
    witness_d = witness_info(source, [witness], [], why,
                             "(arespecial3) does not involve the graph")
    method = ("exact: a zero direction of (A, E, C, 0) in the closed right half plane "
              "excludes Q_rho > 0 for every delta (verify.numerics.riccati_obstruction); "
              if proved else "")
    return _result("nec.min_phase_left_invertible", cases,
                   Rigor.SYMBOLIC if proved else Rigor.NUMERICAL, reason, LITERATURE, ws,
                   method + "post-checked Schur solution of (arespecial3) on a delta grid "
                   "(verify.numerics.riccati.solve_Q)",
                   (f"{from_rho}, every delta; the grid " if proved else "")
                   + f"{len(rhos)} rho x {len(DELTA_GRID)} delta", details={
                       "obstruction": obstruction.to_dict() if obstruction else None,
                       "control_obstruction": _control_obstruction(control),
                       "witness_model_data": witness.to_dict(),
                       "control_model": control.to_dict(),
                       "condition": cond.to_dict(), "own_condition": own.to_dict(),
                       "note": "left invertibility is not witnessed separately by the "
                               "built-in agent: a non-left-invertible witness (w > p) leaves "
                               "(arespecial3) undecidable in float64 on most of the grid "
                               "(mpmath decides those deltas for a selection's own model "
                               "that is not left invertible)"},
                   tolerance={"delta_grid": list(DELTA_GRID)}, witness=witness_d,
                   scope=claims.STATEMENT if proved else None)


def _obstruction(witness, cond):
    """The exact obstruction of the witness and whether it proves the claim for every
    rho >= 1 (rho^2 > |u|^2 / |x|^2 at rho = 1). Its exact kernel vector at z with Re z >= 0
    is itself the exact proof that (c) fails; a float test saying (c) holds would contradict
    it, and then nothing is proved."""
    obstruction = riccati_zero_obstruction(witness.A, witness.E, witness.C)
    return obstruction, bool(obstruction and cond.holds is not True)


#: Why the grid alone leaves nec.min_phase_left_invertible inconclusive.
NO_GRID_PROOF = ("; no exact obstruction proves it, and a grid of rho decides nothing for "
                 "large rho")


def _grid_rhos(obstruction):
    """The cross-check's rho: MINPHASE_RHOS, and the first power of ten the obstruction
    covers when none of them is (a zero far in the right half plane)."""
    rhos = list(MINPHASE_RHOS)
    if obstruction is not None and not any(obstruction.covers(r) for r in rhos):
        rhos.append(10.0 ** (math.floor(math.log10(obstruction.rho_bound)) + 1))
    return tuple(rhos)


def _grid_text(table, rhos, obstruction):
    """What the grid found, split at the obstruction's bound when there is one."""
    def found(group):
        admitted = [r for r in group if "yes" in table[r]]
        return ("no delta admits Q_rho > 0" if not admitted else
                "Q_rho > 0 for some delta at rho = " + numbers_text(admitted))

    if obstruction is None:
        return found(rhos)
    above = [r for r in rhos if obstruction.covers(r)]
    below = [r for r in rhos if not obstruction.covers(r)]
    text = f"above the bound, {found(above)}"
    return text + (f"; below it (where the statement says nothing), {found(below)}"
                   if below else "")


def _partial_cover(obstruction, proved, rho, answers):
    """What the exact obstruction says at a rho it does not cover (a zero far in the right
    half plane excludes Protocol 2 only for large rho)."""
    if obstruction is None:
        return ""
    if obstruction.covers(rho):
        return ("" if proved else
                f"; the exact obstruction excludes every delta at this rho ({obstruction.text()})")
    found = " (Q_rho > 0 found here)" if "yes" in answers else ""
    return (f"; the exact obstruction excludes every delta only for rho > "
            f"{obstruction.rho_bound:.6g}, not at rho = {rho:g}{found}: below its bound the "
            "statement says nothing (Protocol 2 is excluded for large rho, which is what H2 "
            "almost synchronization needs)")


def _not_proved_text(obstruction):
    if obstruction is None:
        return ("no exact obstruction (no zero with Re >= 0 and rational parts, or the system "
                "too large for the exact zero polynomial); ")
    return (f"the exact obstruction covers rho > {obstruction.rho_bound:.6g} only "
            f"({obstruction.text()}), not every rho >= 1; ")


def _control_obstruction(control):
    """The negative control: a minimum-phase agent has no obstruction (None)."""
    found = riccati_zero_obstruction(control.A, control.E, control.C)
    return found.to_dict() if found else None
