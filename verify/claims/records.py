"""The ``verify.norms/1`` records: the numbers themselves, one per (graph, protocol, rho, delta).

Every record has graph, N, protocol, rho, delta (and how it was chosen), P, Q (partial),
``spectral_abscissa`` (computed eigenvalues of the sync-error loop), ``certificate`` (the
Hurwitz decision), ``method`` (dense for N <= DENSE_MAX_N, structured above) and ``what``.
The parts ``what`` picks (``--what``; default ``default_what``) add:

* ``h2``        ``h2_xbar`` and ``h2_xbar_bounds``, ``certified_decay_rate``;
* ``pairwise``  ``h2_pairwise_max``, ``h2_pairwise_max_bounds``, ``h2_pairwise_argmax``;
* ``hinf``      ``hinf_xbar``: [lower, upper] from the dense Hamiltonian method, or beyond
  DENSE_MAX_N a lower bound by frequency evaluation (``verify.structured.kron_hinf``), upper None;
* ``proof``     the norms the proofs use:

* ``h2_T3_PiBX``  ||T3^-1 (Pi kron BX)||_H2, T3 = sI - I kron (A - rho BB'P);
* ``h2_T3_B``     ||T3^-1 (I kron B)||_H2 (network size, N-1 copies);
* ``h2_T3_B_agent`` ||(sI - A + rho BB'P)^-1 B||_H2 (one agent);
* ``hinf_T2inv``  ||T2^-1||_Hinf, T2 = sI - (I kron A - rho L-bar kron I), and rho times it;
* ``hinf_T_w_ebar`` (partial) ||T1^-1 (L-bar Pi kron E)||_Hinf = ||L-bar Pi|| ||G_o||_Hinf
  with G_o = (sI - A + delta^-2 Q C'C)^-1 E (exact Kronecker factorization);

All are computed on the sync-error realization in the proof's block-triangular coordinates
(protocols.ClosedLoop.proof, or its Kronecker cascade ``verify.structured.kron``), the same
transfer matrix as (x-bar, x-tilde, chi-bar).
"""

import numpy as np

from verify.numerics import norms
from verify.core.errors import InputError, NotApplicableError, UnstableLoopError, VerifyError
from verify.systems.protocols import pairs
from verify.core.tolerances import DENSE_MAX_N

SCHEMA = "verify.norms/1"


def block_traces(M, k, n):
    """The k x k matrix of traces of the n x n blocks of M (k n x k n)."""
    return np.einsum("aibi->ab", M[:k * n, :k * n].reshape(k, n, k, n))


def pairwise_h2(W, Y, scale, N, n):
    """H2 of x_i - x_j for all pairs from the x-bar block of the Gramian W.

    ||T_{w (x_i - x_j)}||^2 = T_ii + T_jj - 2 T_ij (symmetric block traces, T_N. = 0), and
    the error bound is ``scale`` times the same form of the certificate Y.

    Returns
    -------
    values, lower, upper : dict (i, j) -> float
    """
    T = np.zeros((N, N))
    S = np.zeros((N, N))
    T[:N - 1, :N - 1] = block_traces(W, N - 1, n)
    S[:N - 1, :N - 1] = block_traces(Y, N - 1, n)
    d, ds = np.diag(T), np.diag(S)
    sq = d[:, None] + d[None, :] - T - T.T
    err = scale * (ds[:, None] + ds[None, :] - S - S.T)
    values, lower, upper = {}, {}, {}
    for i, j in pairs(N):
        t, e = sq[i - 1, j - 1], err[i - 1, j - 1]
        values[(i, j)] = float(np.sqrt(max(t, 0.0)))
        lower[(i, j)] = float(np.sqrt(max(t - e, 0.0)))
        upper[(i, j)] = float(np.sqrt(t + e))
    return values, lower, upper


def pairwise_max(h2, N, n):
    """The largest pairwise norm ||T_{w (x_i - x_j)}||_H2 of an H2 result.

    A structured result (``verify.structured.kron_norms.StructuredH2``) has its block traces; a
    dense one (``verify.numerics.norms.H2Result`` or the time-scaled equivalent) its Gramian and
    certificate.

    Returns
    -------
    tuple
        ((i, j), value, lower, upper of that pair, the largest lower bound over pairs, the
        largest upper bound over pairs).
    """
    if hasattr(h2, "pairwise_max"):
        return h2.pairwise_max(N, n)
    scale = h2.residual / (1 - h2.certificate.residual)
    vals, lo, hi = pairwise_h2(h2.gramian, h2.certificate.Y, scale, N, n)
    arg = max(vals, key=vals.get)
    return (arg, vals[arg], lo[arg], hi[arg], max(lo.values()), max(hi.values()))


def _safe(compute):
    try:
        return compute()
    except VerifyError as exc:
        return {"error": str(exc)}


#: What ``verify norms --what`` can compute (the keys each adds are in the module docstring).
WHAT = ("h2", "pairwise", "hinf", "proof")


def default_what(graph):
    """h2, pairwise and proof at every N; hinf too where the dense Hamiltonian method gives
    both bounds fast (N <= DENSE_MAX_N). Beyond, hinf is a lower bound by frequency
    evaluation at N^3 cost per frequency: asked for, not default."""
    return WHAT if graph.N <= DENSE_MAX_N else ("h2", "pairwise", "proof")


def parse_what(text):
    """The set of ``--what`` items from 'h2,pairwise,...' (None: the default per graph)."""
    if text is None:
        return None
    items = [t.strip() for t in str(text).split(",") if t.strip()]
    bad = [t for t in items if t not in WHAT]
    if len(set(items)) != len(items):
        raise InputError("what", f"expected distinct parts, got {text!r}")
    if bad or not items:
        raise InputError("what", f"expected a comma-separated subset of {', '.join(WHAT)}, "
                                 f"got {text!r}")
    return tuple(t for t in WHAT if t in items)


def proof_norms(ws, protocol, graph, rho, delta):
    """The single-agent and network norms of the proofs (T2, T3, T_{w e-bar})."""
    model, n, N = ws.model, ws.model.n, graph.N
    A, B = model.A, model.B
    P = ws.P().X
    X = np.linalg.pinv(B) @ model.E
    A3 = A - rho * B @ B.T @ P
    Lbar, Pi = np.asarray(graph.reduced_laplacian()), np.asarray(graph.pi())
    out = {}
    agent_B = _safe(lambda: norms.h2_norm(A3, B, np.eye(n), ws.tol).value)
    agent_BX = _safe(lambda: norms.h2_norm(A3, B @ X, np.eye(n), ws.tol).value)
    # Exact Kronecker structure: the Gramian of I kron A3 driven by Pi kron BX is
    # (Pi Pi') kron W1, so the network norm is sqrt(trace(Pi Pi')) times the agent's.
    tr_pipi = float(np.trace(Pi @ Pi.T))
    out["h2_T3_B_agent"] = agent_B
    out["h2_T3_B"] = (agent_B * np.sqrt(N - 1)) if isinstance(agent_B, float) else agent_B
    out["h2_T3_PiBX"] = (agent_BX * np.sqrt(tr_pipi)) if isinstance(agent_BX, float) \
        else agent_BX
    if N - 1 <= 60:
        A2 = np.kron(np.eye(N - 1), A) - rho * np.kron(Lbar, np.eye(n))
        I = np.eye(A2.shape[0])
        h = _safe(lambda: norms.hinf_norm(A2, I, I, ws.tol))
        out["hinf_T2inv"] = h.summary() if isinstance(h, norms.HinfResult) else h
        if isinstance(h, norms.HinfResult):
            out["rho_hinf_T2inv"] = [rho * h.lower, rho * h.upper]
    if protocol == "partial":
        Ao = A - ws.Q(rho, delta).X @ model.C.T @ model.C / delta**2
        g = _safe(lambda: norms.hinf_norm(Ao, model.E, np.eye(n), ws.tol))
        if isinstance(g, norms.HinfResult):
            s = float(np.linalg.norm(Lbar @ Pi, 2))
            out["hinf_T_w_ebar"] = {"lower": s * g.lower, "upper": s * g.upper,
                                    "norm_LbarPi": s, "hinf_G_o": g.summary()}
        else:
            out["hinf_T_w_ebar"] = g
    return out


def norms_record(ws, protocol, graph, spec, what=None):
    """One ``verify.norms/1`` record for a case; failures are recorded, not raised.

    ``what`` picks the parts (``WHAT``; None: ``default_what(graph)``); a part not asked for
    leaves its keys out. A graph without a directed spanning tree (decided on the positive
    weights) gives status ``not_applicable`` and a reason naming the nodes no root reaches:
    both protocols need the tree (L-bar is singular without one), so no closed loop is built.
    """
    what = default_what(graph) if what is None else what
    rec = {"graph": graph.name, "N": graph.N, "protocol": protocol,
           "rho": spec.rho, "delta": None, "delta_how": None, "what": list(what),
           "method": "structured" if ws.structured(graph) else "dense"}
    try:
        rec["P"] = ws.P().X.tolist()
        delta = None
        if protocol == "partial":
            delta, how = ws.delta_for(spec.rho, spec.delta)
            rec["delta"], rec["delta_how"] = delta, how
            rec["Q"] = ws.Q(spec.rho, delta).X.tolist()
        if not graph.has_spanning_tree():
            raise NotApplicableError(f"graph {graph.name}: {graph.spanning_tree_reason()}; "
                                     "the protocols need a directed spanning tree")
        rec["spectral_abscissa"] = _spectral_abscissa(ws, protocol, graph, spec.rho, delta)
        cert = ws.certificate(protocol, graph, spec.rho, delta)
        rec["certificate"] = cert.summary()
        if "h2" in what or "pairwise" in what:
            h2 = ws.h2(protocol, graph, spec.rho, delta)
            rec["certified_decay_rate"] = h2.certificate.decay_bound
        if "h2" in what:
            rec["h2_xbar"] = h2.value
            rec["h2_xbar_bounds"] = [h2.lower, h2.upper]
        if "pairwise" in what:
            arg, value, lo, hi, _, _ = pairwise_max(h2, graph.N, ws.model.n)
            rec["h2_pairwise_max"] = value
            rec["h2_pairwise_max_bounds"] = [lo, hi]
            rec["h2_pairwise_argmax"] = list(arg)
            if graph.labels is not None:  # a networkx graph's nodes, for the agents 1..N
                rec["h2_pairwise_argmax_nodes"] = [str(graph.labels[k - 1]) for k in arg]
        if "hinf" in what:
            rec["hinf_xbar"] = _hinf(ws, protocol, graph, spec.rho, delta)
        if "proof" in what:
            rec.update(proof_norms(ws, protocol, graph, spec.rho, delta))
        rec["status"] = "ok"
    except VerifyError as exc:
        rec["status"] = ("not_applicable" if isinstance(exc, NotApplicableError) else
                         "unstable" if isinstance(exc, UnstableLoopError) else "failed")
        rec["reason"] = str(exc) + (": the loop does not synchronize at this rho, and its H2 "
                                    "norm is infinite where the unstable modes reach the "
                                    "output" if rec["status"] == "unstable" else "")
    return rec


def _spectral_abscissa(ws, protocol, graph, rho, delta):
    """The computed spectral abscissa of the sync-error loop (floating-point eigenvalues; the
    certificate is what proves stability): dense eigenvalues, or, structured, the largest
    real part over the types' blocks (agent eigenvalues plus gamma times those of L-bar's
    Schur form)."""
    if not ws.structured(graph):
        return float(np.max(np.linalg.eigvals(ws.loop(protocol, graph, rho, delta).proof.A)
                            .real))
    from verify.structured.kron_norms import spectral_abscissa

    return spectral_abscissa(ws.kron_loop(protocol, graph, rho, delta),
                             ws.kron_schur(protocol, graph, rho, delta))


def _hinf(ws, protocol, graph, rho, delta):
    """[lower, upper] from the dense Hamiltonian method where dense, else the structured
    lower bound with ``upper`` None and the reason."""
    if not ws.structured(graph):
        red = ws.loop(protocol, graph, rho, delta).proof
        h = _safe(lambda: norms.hinf_norm(red.A, red.B, red.C, ws.tol))
        return h.summary() if isinstance(h, norms.HinfResult) else h
    from verify.structured.kron_hinf import hinf_lower_bound

    out = hinf_lower_bound(ws.kron_loop(protocol, graph, rho, delta),
                           ws.kron_schur(protocol, graph, rho, delta)).summary()
    out["upper_reason"] = (f"no upper bound for N > {DENSE_MAX_N}: the Hamiltonian method "
                           "needs the dense loop")
    return out
