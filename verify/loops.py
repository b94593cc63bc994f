"""The closed loops out: python-control systems, and files for MATLAB and other tools.

The loops are the toolkit's own realizations (``verify.systems.protocols``), with the same P
and Q_rho (and the same automatic delta) the claims use:

- ``"xbar"``: w -> x-bar = (x_i - x_N), i < N, in the proof's block-triangular coordinates
  ((x-bar, e) for Protocol 1, (x-bar, e-bar, e) for Protocol 2: the transfer matrix whose H2
  norm the theorems bound; Hurwitz whenever the protocol synchronizes);
- ``"pair:i,j"``: w -> x_i - x_j on the same realization (1-based agents);
- ``"agents"``: the N-agent network w -> (x_1, ..., x_N), states (x, chi) or (x, x-hat,
  chi). Marginally stable (the synchronized motion): its H2 norm is infinite unless the
  agents are stable.

References
----------
.. [1] python-control, ``control.StateSpace`` (https://python-control.readthedocs.io).
"""

import json
import os
import re
from dataclasses import dataclass

import numpy as np

from verify.claims.paper_names import readable
from verify.core.errors import InputError, NotApplicableError
from verify.systems import protocols

__all__ = ["LoopMatrices", "loop_matrices", "closed_loop", "export_loop", "export_format",
           "EXPORT_FORMATS", "MAX_STATES"]

#: Dense realizations up to this many states (an (n k N)^2 matrix; 20000 states: 3.2 GB).
MAX_STATES = 20000
EXPORT_FORMATS = ("mat", "npz", "json")
_PAIR = re.compile(r"^pair:(\d+),(\d+)$")


@dataclass(frozen=True)
class LoopMatrices:
    """x' = A x + B w, y = C x (D = 0) of one closed loop, with what it is.

    Attributes
    ----------
    A, B, C, D : ndarray
    states, inputs, outputs : list of str
        Signal names, e.g. ``xbar_2_3`` (agent 2's x-bar, entry 3), ``w_1_1``,
        ``x1-x3_2`` (entry 2 of x_1 - x_3).
    info : dict
        protocol, model, graph, N, n, rho, delta (and how delta was chosen), output.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: list
    inputs: list
    outputs: list
    info: dict


def _names(block, agents, n):
    """``xbar_2_3``: agent 2's x-bar, entry 3 (python-control allows no '.' in names)."""
    block = block.replace("x-bar", "xbar").replace("e-bar", "ebar").replace("chi-bar", "chibar")
    return [f"{block}_{i}_{p}" for i in agents for p in range(1, n + 1)]


def _parse_output(output, N):
    if output in ("xbar", "agents"):
        return output, None
    m = _PAIR.match(str(output).replace(" ", ""))
    if not m:
        raise InputError("output", f"expected 'xbar', 'agents' or 'pair:i,j', got {output!r}")
    i, j = int(m.group(1)), int(m.group(2))
    if not (1 <= i <= N and 1 <= j <= N and i != j):
        raise InputError("output", f"expected two distinct agents 1..{N} in 'pair:i,j', got "
                                   f"{output!r}")
    return "pair", (i, j)


def _workspace(model, graph):
    from verify.claims.workspace import Workspace, default_selection
    import dataclasses

    return Workspace(dataclasses.replace(default_selection(), model=model, graphs=(graph,)))


def _admissible(ws, rho, delta):
    """InputError unless (arespecial3) has its positive definite Q_rho at this delta."""
    from verify.core.errors import SolverError

    try:
        dmax, _ = ws.delta_max(rho)
    except SolverError as exc:
        raise InputError("delta", f"delta_max({rho:g}) could not be decided: {exc}") from None
    if delta > dmax:
        raise InputError("delta", f"{delta:g} > delta_max({rho:g}) = {dmax:.6g}: the Riccati "
                                  "equation of Q_rho has no positive definite solution there; "
                                  "use a smaller delta or 'auto'")
    try:
        ws.Q(rho, delta)
    except (NotApplicableError, SolverError) as exc:
        raise InputError("delta", f"no Q_rho at delta = {delta:g}, rho = {rho:g}: "
                         f"{readable(str(exc))}") \
            from None


def loop_matrices(model="paper", graph="paper-N3", protocol="full", rho=4.0, delta=None,
                  output="xbar"):
    """The matrices of one closed loop (see the module docstring for ``output``).

    Parameters
    ----------
    model : str, path, AgentModel or control.StateSpace
    graph : str, path, Graph or networkx graph
    protocol : {"full", "partial"}
        Protocol 1 (full-state coupling) or Protocol 2 (partial-state coupling).
    rho : float
        The gain parameter, > 0.
    delta : float or "auto", optional
        Protocol 2's observer parameter; None or "auto": delta_max(rho) / 2, as the claims
        choose it. Not used by Protocol 1.
    output : str
        ``"xbar"``, ``"pair:i,j"`` or ``"agents"``.

    Returns
    -------
    LoopMatrices

    Raises
    ------
    InputError
        A parameter out of range (the message names it), a loop larger than ``MAX_STATES``,
        or a delta that is not admissible at this rho.
    """
    from verify.runs import load_graph, load_model

    model, graph = load_model(model), load_graph(graph)
    if protocol not in ("full", "partial"):
        raise InputError("protocol", f"expected 'full' or 'partial', got {protocol!r}")
    if isinstance(rho, bool) or not isinstance(rho, (int, float)) or not (
            np.isfinite(rho) and rho > 0):
        raise InputError("rho", f"expected a finite number > 0, got {rho!r}")
    kind, pair = _parse_output(output, graph.N)
    n, N = model.n, graph.N
    types = 2 if protocol == "full" else 3
    size = types * n * (N if kind == "agents" else N - 1)
    if size > MAX_STATES:
        raise InputError("graph", f"the loop has {size} states, more than the {MAX_STATES} a "
                                  "dense realization is built for (use verify norms: the "
                                  "structured route)")
    ws = _workspace(model, graph)
    rho = float(rho)
    info = {"protocol": protocol, "model": model.name, "graph": graph.name, "N": N,
            "n": n, "rho": rho, "output": str(output)}
    d = None
    if protocol == "partial":
        spec = "auto" if delta is None else delta
        if spec != "auto" and (isinstance(spec, bool) or not isinstance(spec, (int, float))
                               or not (np.isfinite(spec) and spec > 0)):
            raise InputError("delta", f"expected a finite number > 0 or 'auto', got {delta!r}")
        try:
            d, how = ws.delta_for(rho, spec)
        except NotApplicableError as exc:  # auto: no admissible delta at this rho
            raise InputError("delta", f"{spec}: {readable(str(exc))}; verify run says why "
                             "(is (A, E, C, 0) minimum phase?)") from None
        if spec != "auto":
            _admissible(ws, rho, float(spec))
        info.update(delta=float(d), delta_how=how)
    from verify.numerics.conditions import spanning_tree

    if spanning_tree(graph).holds is False:
        info["note"] = (f"graph {graph.name} has no directed spanning tree: the theorems do "
                        "not apply, and the sync-error loop is stable only if A is Hurwitz")
    loop = ws.loop(protocol, graph, rho, d)
    w = model.E.shape[1]
    inputs = _names("w", range(1, N + 1), w)
    if kind == "agents":
        net = loop.network
        blocks = ("x", "chi") if protocol == "full" else ("x", "x-hat", "chi")
        states = [s for b in blocks for s in _names(b, range(1, N + 1), n)]
        C = np.hstack([np.eye(N * n), np.zeros((N * n, (types - 1) * N * n))])
        return LoopMatrices(net.A, net.B, C, np.zeros((N * n, N * w)), states, inputs,
                            _names("x", range(1, N + 1), n), info)
    real = loop.proof
    states = [s for b in real.blocks for s in _names(b, range(1, N), n)]
    if kind == "xbar":
        C, outputs = real.C, _names("x-bar", range(1, N), n)
    else:
        i, j = pair
        C = protocols.pairwise_selector(i, j, N, n) @ real.C
        outputs = [f"x{i}-x{j}_{p}" for p in range(1, n + 1)]
    return LoopMatrices(real.A, real.B, C, np.zeros((C.shape[0], N * w)), states, inputs,
                        outputs, info)


def closed_loop(model="paper", graph="paper-N3", protocol="full", rho=4.0, delta=None,
                output="xbar"):
    """One closed loop as a python-control ``StateSpace`` (parameters as ``loop_matrices``).

    ``control.norm(sys, 2)``, ``control.step_response``, ``control.bode_plot`` and the rest
    work on it; its signals carry the names of ``loop_matrices``.

    Returns
    -------
    control.StateSpace

    Raises
    ------
    InputError
        As ``loop_matrices``; also when python-control is not installed.
    """
    try:
        import control
    except ImportError as exc:
        raise InputError("closed_loop", "needs python-control: pip install control") from exc
    lm = loop_matrices(model, graph, protocol, rho, delta, output)
    name = f"{lm.info['protocol']}:{lm.info['graph']}:rho={lm.info['rho']:g}"
    return control.ss(lm.A, lm.B, lm.C, lm.D, states=lm.states, inputs=lm.inputs,
                      outputs=lm.outputs, name=name)


def export_format(path):
    """The export format a path's suffix names ("mat", "npz" or "json").

    Raises
    ------
    InputError
        ``out``: the suffix is none of EXPORT_FORMATS.
    """
    fmt = os.path.splitext(os.fspath(path))[1].lstrip(".").lower()
    if fmt not in EXPORT_FORMATS:
        raise InputError("out", f"expected a file ending in .mat, .npz or .json, got "
                         f"{os.fspath(path)!r}")
    return fmt


def export_loop(lm, path, fmt=None):
    """Write a loop's matrices and info to ``path`` (.mat, .npz or .json), atomically.

    Parameters
    ----------
    lm : LoopMatrices
    path : str or path-like
    fmt : {"mat", "npz", "json"}, optional
        Default: from the file's suffix.

    Returns
    -------
    str
        The path written.

    Raises
    ------
    InputError
        An unknown format, or a location that cannot be written.
    """
    path = os.fspath(path)
    fmt = fmt or export_format(path)
    if fmt not in EXPORT_FORMATS:
        raise InputError("out", f"expected a file ending in .mat, .npz or .json, got {path!r}")
    from verify.report import check_output_path, replace_atomically

    check_output_path(path, "out")
    replace_atomically(path, lambda tmp: _write(lm, tmp, fmt))
    return path


def _write(lm, tmp, fmt):
    arrays = {"A": lm.A, "B": lm.B, "C": lm.C, "D": lm.D}
    if fmt == "mat":
        import scipy.io

        # appendmat=False: the temporary's name does not end in .mat
        scipy.io.savemat(tmp, {**arrays, "states": np.array(lm.states, dtype=object),
                               "inputs": np.array(lm.inputs, dtype=object),
                               "outputs": np.array(lm.outputs, dtype=object),
                               "info": json.dumps(lm.info)}, do_compression=True,
                         appendmat=False)
    elif fmt == "npz":
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, **arrays, states=np.array(lm.states),
                                inputs=np.array(lm.inputs), outputs=np.array(lm.outputs),
                                info=np.array(json.dumps(lm.info)))
    else:
        with open(tmp, "w") as fh:
            json.dump({"schema": "verify.loop/1", "info": lm.info,
                       **{k: v.tolist() for k, v in arrays.items()}, "states": lm.states,
                       "inputs": lm.inputs, "outputs": lm.outputs}, fh)
