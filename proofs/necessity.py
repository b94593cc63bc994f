"""The "only if" of part 1 of Theorems 1 and 2: each condition is necessary.

The paper argues necessity in two sentences per theorem (proof of mainthm2, last paragraph;
proof of mainthm4: "(a), (b) and (d) ... similar to Theorem 1", "(c) and (e)" from
[saberi-lin-stoorvogel, Theorem 2.3]; (d) of Theorem 1 from its Corollary 2.4). Each claim
here constructs its own witness input, one that violates the condition, and shows what the
argument says happens:

* stabilizable, detectable, spanning tree: an exact eigenvector of the sync-error loop with
  an eigenvalue on or right of the imaginary axis, for every rho and every gain (the
  argument is general: it holds for any protocol of the form (protoco1));
* closed LHP: letting L-bar -> 0 (weights scaled by epsilon), Protocol 1's loop is
  certified unstable (continuity of eigenvalues: general too);
* im E in im B, minimum phase: only the paper's protocol is witnessed (the H2 norm does not
  decay with rho; no admissible Q_rho exists); the general claim rests on the cited
  literature.

``details["basis"]`` says which of the two kinds each claim is. This module holds the shared
machinery; proofs.necessity_modes holds the eigenvector witnesses (stabilizable, detectable),
proofs.necessity_limits the spanning tree and the closed LHP, proofs.necessity_disturbance
im E in im B and minimum phase.

Which input witnesses each claim (``details["witness_source"]``, ``witness_model``,
``witness_graph``, and the first words of every reason):

* when the selection's own model (or, for the spanning tree, its own graph) FAILS the
  condition, the witness is built on it: its own uncontrollable / unobservable mode, its own
  eigenvalue in the open right half plane, its own E outside im B, its own zero; the
  selection's graphs with a spanning tree are used where a graph is needed (a small built-in
  one when none qualifies, and the reason says so);
* when it satisfies the condition (or the condition is undecidable for it), the argument still
  needs an input that violates it: a built-in counterexample agent (or graph), named.
"""

import numpy as np
import scipy.linalg as sla

from verify import claims
from verify.numerics import conditions, riccati
from verify.claims import Result, Verdict
from verify.core.errors import NotApplicableError, SolverError
from verify.systems.graph_families import builtin_graph
from verify.systems.model import AgentModel
from verify.core.tolerances import EPS
from verify.claims.workspace import PAPER_DELTA

GENERAL = "witnessed-general"
LITERATURE = "witnessed-for-paper-protocol; general claim cites [saberi-lin-stoorvogel]"
#: Which necessity argument each claim witnesses (for `verify list` and the README).
BASIS = {"nec.stabilizable": GENERAL, "nec.detectable": GENERAL, "nec.spanning_tree": GENERAL,
         "nec.closed_lhp": GENERAL, "nec.imE_in_imB": GENERAL,
         "nec.min_phase_left_invertible": LITERATURE}

#: rho values at which the eigenvector identities are checked ("for any rho").
IDENTITY_RHOS = (1.0, 10.0, 1000.0)
#: The eigenvalue of the appended uncontrollable / unobservable mode: on the axis, and right
#: of it.
WITNESS_EIGENVALUES = (0.0, 1.0)
#: Seed of the random positive definite gains P, Q (the identities hold for any gain).
GAIN_SEED = 20261215
#: The deltas of Protocol 2 at which the identities are checked (any delta; the paper's).
WITNESS_DELTAS = (1.0, PAPER_DELTA)
#: A float identity holds numerically when its residual is below this factor times
#: size * eps * ||A_red|| ||x||.
IDENTITY_FACTOR = 100.0
#: Graphs without a directed spanning tree: a seeded random one and two components.
NOSPAN_GRAPHS = ("nospan:6:1",)
TWO_COMPONENTS = ("two-components:4", 4, [(2, 1), (4, 3)])
#: Exact (rational) null vectors of L-bar up to this many nodes.
EXACT_MAX_NODES = 60
#: The dense eigenvector identities are checked on the selection's graphs with a spanning tree
#: up to this many nodes (the sync-error matrix has 2 or 3 (N - 1) n rows); paper-N3 is used
#: when none qualifies, and the reason says so (see tree_graphs).
IDENTITY_MAX_NODES = 60
#: At most this many of the selection's model's own uncontrollable / unobservable modes are
#: witnessed (the rightmost first).
OWN_MODE_LIMIT = 2
#: nec.closed_lhp and nec.imE_in_imB solve a Lyapunov equation per case: the first of the
#: selection's graphs with a spanning tree and at most this many nodes is used (paper-N3 when
#: none is).
LOOP_MAX_NODES = 20
#: The built-in graph used where the selection has no graph with a spanning tree small enough.
FALLBACK_GRAPH = "paper-N3"
#: Where the witness comes from (``details["witness_source"]``).
OWN, BUILT_IN = "selection", "built-in"
#: nec.closed_lhp: the shifted A has its rightmost eigenvalue at this real part.
UNSTABLE_SHIFT = 0.5
SMALL_EPSILONS = (1e-1, 1e-2, 1e-3, 1e-4)
LARGE_EPSILONS = (1e1, 1e2)
CLOSED_LHP_RHO = 1.0
#: nec.imE_in_imB: rho values and the ratio h2(rho_last) / h2(rho_prev) above which the
#: H2 norm has stopped decaying (a decay like 1/rho gives 0.1, like 1/sqrt(rho) 0.32).
H2_RHOS = (1.0, 10.0, 100.0, 1000.0)
PLATEAU_RATIO = 0.5
#: nec.min_phase_left_invertible: rho values and the delta grid searched for Q_rho > 0.
MINPHASE_RHOS = (1.0, 2.0, 10.0, 100.0)
DELTA_GRID = tuple(float(d) for d in np.logspace(1, -8, 19))
#: The witness agents of nec.imE_in_imB and nec.min_phase_left_invertible: the double
#: integrator with E = e1 (outside im B = span e2; control E = e2), and with C = [-1, 1]
#: (transfer (s - 1)/s^2, zero at +1; control C = [1, 1], zero at -1).
DI_A, DI_B = ((0.0, 1.0), (0.0, 0.0)), ((0.0,), (1.0,))
E_OUTSIDE, E_INSIDE = ((1.0,), (0.0,)), ((0.0,), (1.0,))
C_NONMINPHASE, C_MINPHASE = ((-1.0, 1.0),), ((1.0, 1.0),)


def _constants():
    return {"identity_rhos": list(IDENTITY_RHOS), "identity_factor": IDENTITY_FACTOR,
            "witness_eigenvalues": list(WITNESS_EIGENVALUES), "gain_seed": GAIN_SEED}


def _names(items):
    return ", ".join(f"'{x.name if hasattr(x, 'name') else x}'" for x in items)


def witness_info(source, models, graphs, why, graph_note="", model_kind=None,
                 graph_kind=None):
    """What a claim's witness rests on: JSON-ready, with the sentence its reason starts with.

    Parameters
    ----------
    source : {OWN, BUILT_IN}
    models : list of AgentModel or str
    graphs : list of Graph or str (empty when the witness needs no graph)
    why : str
        Why this witness (e.g. "the selection's model fails (a): ...", or "since the
        selection's model satisfies (a)").
    graph_note : str
        Why these graphs (e.g. the selection has none with a spanning tree).
    model_kind, graph_kind : str, optional
        How the models and graphs are introduced (default: from ``source``; "graph(s)").
    """
    model_names = [m.name if hasattr(m, "name") else str(m) for m in models]
    graph_names = [g.name if hasattr(g, "name") else str(g) for g in graphs]
    plural = "s" if len(model_names) > 1 else ""
    kind = model_kind or ("the selection's model" if source == OWN
                          else f"the built-in counterexample agent{plural}")
    text = f"witness: {kind} {_names(model_names)}"
    gkind = graph_kind or f"graph{'s' if len(graph_names) > 1 else ''}"
    if graph_names:
        text += f" on {gkind} {_names(graph_names)}"
        text += f" ({graph_note})" if graph_note else ""
    else:
        text += f" (no graph: {graph_note})" if graph_note else " (no graph needed)"
    text += f", {why}" if why else ""
    return {"witness_source": source, "witness_model": model_names[0] if model_names else None,
            "witness_models": model_names,
            "witness_graph": graph_names[0] if graph_names else None,
            "witness_graphs": graph_names, "witness_why": why, "witness_text": text}


def numbers_text(values):
    """Numbers as a reason lists them: ``1, 10, 1000`` (not a Python list's repr)."""
    return ", ".join(f"{v:g}" for v in values)


def _result(claim_id, cases, rigor, reason, basis, ws, method, coverage, details=None,
            tolerance=None, witness=None, scope=None):
    verdict = claims.combine([c.verdict for c in cases]) if cases else Verdict.INCONCLUSIVE
    if verdict is not Verdict.HOLDS:
        bad = [c for c in cases if c.verdict is verdict] or cases
        reason = (f"{len(bad)} case(s) {verdict.value}; first: {bad[0].extra.get('reason', '')}"
                  if bad else "no case could be checked")
    if witness is not None:
        reason = f"{witness['witness_text']}; {reason}"
    details = {"basis": basis, **(witness or {}), **(details or {})}
    # an exact witness of the general argument settles the necessity as stated; one that
    # witnesses the paper's protocol only (the general claim cited) covers its cases
    # (scope: a claim whose statement is about the paper's protocol alone may prove it whole)
    scope = scope or (claims.STATEMENT if basis == GENERAL else claims.CASES)
    if basis != GENERAL:
        details.setdefault("not_proved", "the necessity for every protocol of the form "
                                         "(protoco1) is cited, not proved: " + basis)
    return Result(claims.REGISTRY[claim_id], verdict, rigor, reason, coverage=coverage,
                  method=method, tolerance={**ws.tol.as_dict(), **(tolerance or {})},
                  cases=cases, details=details, proof_scope=scope)


def tree_graphs(ws, max_nodes):
    """The selection's graphs with a directed spanning tree and at most ``max_nodes`` nodes;
    else the built-in FALLBACK_GRAPH. Returns (graphs, note): the note says why the built-in
    one is used ("" when the selection's graphs are)."""
    good = [g for g in ws.graphs if g.has_spanning_tree() and g.N <= max_nodes]
    if good:
        return good, ""
    without = [g.name for g in ws.graphs if not g.has_spanning_tree()]
    large = [g.name for g in ws.graphs if g.has_spanning_tree() and g.N > max_nodes]
    parts = []
    if without:
        parts.append(f"without a spanning tree: {_names(without)}")
    if large:
        parts.append(f"more than {max_nodes} nodes: {_names(large)}")
    why = "; ".join(parts) or "the selection has no graph"
    return [builtin_graph(FALLBACK_GRAPH)], (f"the built-in {FALLBACK_GRAPH}, since no graph "
                                             f"of the selection qualifies ({why})")


def _first_tree_graph(ws):
    """([graph], note): the first of :func:`tree_graphs` (LOOP_MAX_NODES), for the claims
    that need one graph and solve a Lyapunov equation or a Gramian per case."""
    graphs, note = tree_graphs(ws, LOOP_MAX_NODES)
    if len(graphs) > 1 and not note:
        note = (f"the first of the selection's {len(graphs)} graphs with a spanning tree and "
                f"at most {LOOP_MAX_NODES} nodes")
    return graphs[:1], note


def _vec_json(v):
    """A vector as JSON: a list of floats when real, of [re, im] pairs when complex."""
    v = np.asarray(v)
    if not np.iscomplexobj(v) or np.all(v.imag == 0):
        return [float(x) for x in np.real(v)]
    return [conditions._c(x) for x in v]


def _lam_json(lam):
    lam = complex(lam)
    return lam.real if lam.imag == 0 else conditions._c(lam)


def _lam_text(lam):
    lam = complex(lam)
    return f"{lam.real:.6g}" if lam.imag == 0 else f"{lam:.6g}"


def _random_spd(n, rng):
    G = rng.standard_normal((n, n))
    return G @ G.T + n * np.eye(n)


def _gains(n, extra=()):
    """Named gains P (or Q): the identity, a random SPD matrix, and any extra ones."""
    rng = np.random.default_rng(GAIN_SEED)
    return [("I", np.eye(n)), ("random SPD", _random_spd(n, rng))] + list(extra)


# ------------------------------------------------------------- witness models (exact blocks)


def uncontrollable_witness(model, lam):
    """The model with an appended uncontrollable mode lam: A (+) lam, B and E padded by 0.

    Returns
    -------
    (AgentModel, q)
        q = e_{n+1}: q'A = lam q' and q'B = 0 exactly (block structure).
    """
    n = model.n
    A = sla.block_diag(model.A, [[lam]])
    B = np.vstack([model.B, np.zeros((1, model.m))])
    C = np.hstack([model.C, np.zeros((model.p, 1))])
    E = np.vstack([model.E, np.zeros((1, model.w))])
    q = np.zeros(n + 1)
    q[n] = 1.0
    return AgentModel(f"{model.name}+uncontrollable({lam:g})", A, B, C, E), q


def unobservable_witness(model, lam):
    """The model with an appended unobservable (but controllable) mode lam.

    A (+) lam, B (+) 1 (so (A, B) stays stabilizable and P exists), C padded by 0, E by 0.

    Returns
    -------
    (AgentModel, v)
        v = e_{n+1}: A v = lam v and C v = 0 exactly.
    """
    n = model.n
    A = sla.block_diag(model.A, [[lam]])
    B = sla.block_diag(model.B, [[1.0]])
    C = np.hstack([model.C, np.zeros((model.p, 1))])
    E = np.vstack([model.E, np.zeros((1, model.w))])
    v = np.zeros(n + 1)
    v[n] = 1.0
    return AgentModel(f"{model.name}+unobservable({lam:g})", A, B, C, E), v


def own_modes(A, G, side, tol, limit=OWN_MODE_LIMIT):
    """The model's own uncontrollable (side "left", G = B) or unobservable (side "right",
    G = C) modes with Re(lambda) >= -band, computed here independently of
    verify.numerics.conditions.

    lambda = 0 is looked for exactly first (a rational left null vector of [A, B], or right
    null vector of [A; C], when the model is small); then every eigenvalue lambda of A with
    Re >= -band (band: the eigenvalue error band of verify.numerics.conditions) whose PBH matrix
    [A - lambda I, B] (or [A - lambda I; C]) has its n-th singular value within rounding,
    the vector being the matching singular vector. Conjugate pairs count once.

    Returns
    -------
    list of dict
        ``eigenvalue`` (complex), ``vector`` (the row q' with q'A ~ lambda q', q'B ~ 0, or the
        column v with A v ~ lambda v, C v ~ 0), ``exact`` (bool), ``sigma_min``, ``band``
        (0 for an exact mode), ``tolerance`` (what the mode and coupling residuals are
        judged against; 0 for an exact mode), rightmost first, at most ``limit``.
    """
    A, G = np.asarray(A, float), np.asarray(G, float)
    n = A.shape[0]
    M = np.hstack([A, G]) if side == "left" else np.vstack([A, G])
    out = []
    if max(M.shape) <= conditions.EXACT_MAX_ORDER:
        exact = conditions._exact_matrix(M)
        null = exact.T.nullspace() if side == "left" else exact.nullspace()
        if null:
            v = null[0] / max(abs(x) for x in null[0])
            out.append({"eigenvalue": 0j, "vector": np.array([float(x) for x in v]),
                        "exact": True, "sigma_min": 0.0, "band": 0.0, "tolerance": 0.0})
    band = conditions._eigen_band(A, tol)
    scale = max(np.linalg.norm(M, 2), 1.0)
    rank_tol = conditions.RANK_FACTOR * n * EPS * scale
    found = []
    for lam in np.linalg.eigvals(A):
        if lam.real < -band or lam.imag < 0:
            continue
        if out and abs(lam) <= band:
            continue  # the exact lambda = 0 mode already found
        shifted = A - lam * np.eye(n)
        P = np.hstack([shifted, G]) if side == "left" else np.vstack([shifted, G])
        U, sv, Vh = np.linalg.svd(P)
        if sv[n - 1] > rank_tol:
            continue
        vec = U[:, n - 1].conj() if side == "left" else Vh[n - 1].conj()
        k = int(np.argmax(np.abs(vec)))
        vec = vec * (abs(vec[k]) / vec[k])
        if np.all(np.abs(vec.imag) <= EPS * np.abs(vec).max()) and lam.imag == 0:
            vec = vec.real
        found.append({"eigenvalue": complex(lam), "vector": vec, "exact": False,
                      "sigma_min": float(sv[n - 1]), "band": float(band),
                      "tolerance": float(IDENTITY_FACTOR * n * EPS * scale)})
    found.sort(key=lambda m: -m["eigenvalue"].real)
    return (out + found)[:limit]


def _mode_json(mode):
    return {"eigenvalue": _lam_json(mode["eigenvalue"]), "vector": _vec_json(mode["vector"]),
            "exact": mode["exact"], "sigma_min": mode["sigma_min"], "band": mode["band"],
            "tolerance": mode["tolerance"]}


def _mode_text(mode, symbol):
    vec = _vec_json(mode["vector"])
    shown = ", ".join(f"{x:.4g}" if not isinstance(x, list) else f"{complex(*x):.3g}"
                      for x in vec)
    how = "exactly" if mode["exact"] else f"to rounding (sigma_min {mode['sigma_min']:.1e})"
    return f"lambda = {_lam_text(mode['eigenvalue'])}, {symbol} = [{shown}], {how}"


def _residual_tol(A_red, x):
    return IDENTITY_FACTOR * A_red.shape[0] * EPS * max(np.linalg.norm(A_red, 2), 1.0) * \
        np.linalg.norm(x)


def _classify(residual, tol):
    """"exact" (residual 0 in floating point), "numerical" (within tol) or "fails"."""
    if residual == 0.0:
        return "exact"
    return "numerical" if residual <= tol else "fails"


def _q_admissibility(model, rho, delta, tol):
    """"yes", "no" or "unknown": does (arespecial3) have a post-checked Q_rho > 0?"""
    try:
        riccati.solve_Q(model, rho, delta, "schur", tol)
    except NotApplicableError:
        return "no"
    except SolverError:
        return "unknown"
    return "yes"
