"""The ``verify.norms/1`` records: the numbers themselves, one per (graph, protocol, rho, delta).

Besides the keys of the contract (graph, protocol, rho, delta, P, Q, spectral_abscissa,
h2_xbar, h2_pairwise_max, h2_pairwise_argmax) each record has the norms the proofs use:

* ``h2_T3_PiBX``  ||T3^-1 (Pi kron BX)||_H2, T3 = sI - I kron (A - rho BB'P);
* ``h2_T3_B``     ||T3^-1 (I kron B)||_H2 (network size, N-1 copies);
* ``h2_T3_B_agent`` ||(sI - A + rho BB'P)^-1 B||_H2 (one agent);
* ``hinf_T2inv``  ||T2^-1||_Hinf, T2 = sI - (I kron A - rho L-bar kron I), and rho times it;
* ``hinf_T_w_ebar`` (partial) ||T1^-1 (L-bar Pi kron E)||_Hinf = ||L-bar Pi|| ||G_o||_Hinf
  with G_o = (sI - A + delta^-2 Q C'C)^-1 E (exact Kronecker factorization);
* ``hinf_xbar``   ||T_{w x-bar}||_Hinf as [lower, upper].

All are computed on the sync-error realization in the proof's block-triangular coordinates
(protocols.ClosedLoop.proof), the same transfer matrix as (x-bar, x-tilde, chi-bar).
"""

import numpy as np

from verify import norms
from verify.errors import NotApplicableError, VerifyError
from verify.protocols import pairs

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


def _safe(compute):
    try:
        return compute()
    except VerifyError as exc:
        return {"error": str(exc)}


def proof_norms(loop, ws):
    """The single-agent and network norms of the proofs (T2, T3, T_{w e-bar})."""
    model, rho, n, N = loop.model, loop.rho, loop.n, loop.N
    A, B = model.A, model.B
    P = loop.P
    X = loop.X
    A3 = A - rho * B @ B.T @ P
    Lbar, Pi = np.asarray(loop.graph.reduced_laplacian()), np.asarray(loop.graph.pi())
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
    if loop.protocol == "partial":
        Ao = A - loop.Q @ model.C.T @ model.C / loop.delta**2
        g = _safe(lambda: norms.hinf_norm(Ao, model.E, np.eye(n), ws.tol))
        if isinstance(g, norms.HinfResult):
            s = float(np.linalg.norm(Lbar @ Pi, 2))
            out["hinf_T_w_ebar"] = {"lower": s * g.lower, "upper": s * g.upper,
                                    "norm_LbarPi": s, "hinf_G_o": g.summary()}
        else:
            out["hinf_T_w_ebar"] = g
    return out


def norms_record(ws, protocol, graph, spec, with_hinf=True):
    """One ``verify.norms/1`` record for a case; failures are recorded, not raised.

    A graph without a directed spanning tree (decided on the positive weights) gives status
    ``not_applicable`` and a reason naming the nodes no root reaches: both protocols need
    the tree (L-bar is singular without one), so no closed loop is built.
    """
    rec = {"graph": graph.name, "N": graph.N, "protocol": protocol,
           "rho": spec.rho, "delta": None, "delta_how": None}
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
        loop = ws.loop(protocol, graph, spec.rho, delta)
        red = loop.proof
        eigs = np.linalg.eigvals(red.A)
        rec["spectral_abscissa"] = float(np.max(eigs.real))
        h2 = ws.h2(protocol, graph, spec.rho, delta)
        rec["certified_decay_rate"] = h2.certificate.decay_bound
        rec["h2_xbar"] = h2.value
        rec["h2_xbar_bounds"] = [h2.lower, h2.upper]
        scale = h2.residual / (1 - h2.certificate.residual)
        vals, lo, hi = pairwise_h2(h2.gramian, h2.certificate.Y, scale, loop.N, loop.n)
        arg = max(vals, key=vals.get)
        rec["h2_pairwise_max"] = vals[arg]
        rec["h2_pairwise_max_bounds"] = [lo[arg], hi[arg]]
        rec["h2_pairwise_argmax"] = list(arg)
        if with_hinf:
            hinf = _safe(lambda: norms.hinf_norm(red.A, red.B, red.C, ws.tol))
            rec["hinf_xbar"] = hinf.summary() if isinstance(hinf, norms.HinfResult) else hinf
        rec.update(proof_norms(loop, ws))
        rec["status"] = "ok"
    except VerifyError as exc:
        rec["status"] = "not_applicable" if isinstance(exc, NotApplicableError) else "failed"
        rec["reason"] = str(exc)
    return rec
