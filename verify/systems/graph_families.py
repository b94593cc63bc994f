"""The built-in graphs: the paper's two (paper-N3, paper-N20) and the families path:N, ring:N,
star:N, complete:N, random:N:SEED (with a directed spanning tree) and nospan:N:SEED (without
one, the negative control), by :func:`builtin_graph`.
"""

from __future__ import annotations

import re

import numpy as np
import scipy.sparse as sp

from verify.core.errors import InputError
from verify.systems.graph import Graph
from verify.systems.graph_validation import MAX_NODES, _coo, _show

__all__ = ["BUILTIN_GRAPH_NAMES", "MAX_COMPLETE_NODES", "builtin_graph"]

#: Largest N accepted for ``complete:N`` (N (N - 1) edges).
MAX_COMPLETE_NODES = 5000

#: The built-in graph names and family forms accepted by :func:`builtin_graph`.
BUILTIN_GRAPH_NAMES = (
    "paper-N3",
    "paper-N20",
    "path:N",
    "ring:N",
    "star:N",
    "complete:N",
    "random:N:SEED",
    "nospan:N:SEED",
)

_UNKNOWN_GRAPH = (
    "unknown graph {spec} (expected a built-in name paper-N3, paper-N20, a family path:N, "
    "ring:N, star:N, complete:N, random:N:SEED, nospan:N:SEED, or a file .toml/.json/.csv)"
)


_PAPER_N20_EDGES = (
    (1, 6), (2, 1), (3, 2), (4, 3), (5, 4), (6, 5), (7, 6), (8, 7), (9, 8), (10, 9),
    (11, 10), (12, 11), (13, 12), (13, 20), (14, 13), (15, 14), (15, 6), (16, 15),
    (17, 16), (18, 17), (19, 18), (20, 18),
)


def _path(N, rng=None):
    """a_{i+1,i} = 1 (0-based coordinates)."""
    k = np.arange(N - 1)
    return k + 1, k, np.ones(N - 1)


def _ring(N, rng=None):
    """a_{i+1,i} = 1 and a_{1,N} = 1."""
    k = np.arange(N)
    return (k + 1) % N, k, np.ones(N)


def _star(N, rng=None):
    """a_{i,1} = 1 for i = 2..N."""
    return np.arange(1, N), np.zeros(N - 1, dtype=np.int64), np.ones(N - 1)


def _complete(N, rng=None):
    """a_ij = 1 for all i != j, built directly in CSR form (int32 indices)."""
    cols = np.tile(np.arange(N - 1, dtype=np.int32), N)
    cols += cols >= np.repeat(np.arange(N, dtype=np.int32), N - 1)
    indptr = np.arange(N + 1, dtype=np.int64) * (N - 1)
    return sp.csr_array((np.ones(cols.size), cols, indptr), shape=(N, N))


def _tree_arcs(nodes, rng):
    """Random recursive tree on ``nodes`` rooted at ``nodes[0]``: (child, parent) arrays."""
    nodes = np.asarray(nodes)
    if nodes.size < 2:
        return np.empty(0, dtype=np.int64), np.empty(0, dtype=np.int64)
    parents = rng.integers(0, np.arange(1, nodes.size))
    return nodes[1:], nodes[parents]


def _random_pairs(N, rng):
    """Random distinct off-diagonal pairs (row, col), each present with p = min(1, 3/N)."""
    total = N * (N - 1)
    count = int(rng.binomial(total, min(1.0, 3.0 / N)))
    flat = np.sort(rng.choice(total, size=count, replace=False))
    rows, rest = np.divmod(flat, N - 1)
    return rows, rest + (rest >= rows)


def _weighted(N, rows, cols, rng):
    """Deduplicate 0-based arcs and give them weights uniform in [0.5, 2]."""
    flat = np.unique(np.asarray(rows, dtype=np.int64) * N + np.asarray(cols, dtype=np.int64))
    rows, cols = np.divmod(flat, N)
    return rows, cols, rng.uniform(0.5, 2.0, size=flat.size)


def _random(N, rng):
    """Random spanning tree rooted at a random node plus random extra arcs."""
    children, parents = _tree_arcs(rng.permutation(N), rng)
    rows, cols = _random_pairs(N, rng)
    return _weighted(N, np.r_[children, rows], np.r_[parents, cols], rng)


def _nospan(N, rng):
    """Two source groups S1, S2 (no arcs into them from outside) and a rest T.

    Each source group is spanned by a random tree; T hangs off earlier nodes; extra random
    arcs are kept unless they enter a source group from outside it.
    """
    perm = rng.permutation(N)
    cut1 = int(rng.integers(1, N))
    cut2 = int(rng.integers(cut1 + 1, N + 1))
    group = np.full(N, 2)
    group[perm[:cut1]], group[perm[cut1:cut2]] = 0, 1
    arcs = [_tree_arcs(perm[:cut1], rng), _tree_arcs(perm[cut1:cut2], rng)]
    if cut2 < N:
        position = np.arange(cut2, N)
        arcs.append((perm[position], perm[rng.integers(0, position)]))
    rows, cols = _random_pairs(N, rng)
    keep = (group[rows] == 2) | (group[rows] == group[cols])
    arcs.append((rows[keep], cols[keep]))
    return _weighted(N, np.concatenate([a[0] for a in arcs]),
                     np.concatenate([a[1] for a in arcs]), rng)


_FAMILIES = {
    "path": (_path, False),
    "ring": (_ring, False),
    "star": (_star, False),
    "complete": (_complete, False),
    "random": (_random, True),
    "nospan": (_nospan, True),
}


def _family_args(spec, family, seeded):
    """Parse ``family:N[:SEED]``; return ``(N, SEED or None)``."""
    form = f"{family}:N:SEED" if seeded else f"{family}:N"
    top = MAX_COMPLETE_NODES if family == "complete" else MAX_NODES
    expected = f"expected '{form}' with an integer N in 2..{top}"
    expected += " and an integer SEED >= 0" if seeded else ""
    parts = spec.split(":")[1:]
    if len(parts) != (2 if seeded else 1) or not all(re.fullmatch(r"[0-9]{1,20}", p)
                                                     for p in parts):
        raise InputError("graph", f"{expected}, got {spec!r}")
    N = int(parts[0])
    if not 2 <= N <= top:
        raise InputError("graph", f"{expected}, got {spec!r}")
    return N, (int(parts[1]) if seeded else None)


def builtin_graph(spec):
    """Return a built-in graph by name.

    Parameters
    ----------
    spec : str
        ``paper-N3`` (a21 = a32 = 1), ``paper-N20`` (the 22 edges of the paper's Case II),
        or a family ``path:N``, ``ring:N``, ``star:N``, ``complete:N``, ``random:N:SEED``
        (seeded random digraph with a directed spanning tree, weights in [0.5, 2]) or
        ``nospan:N:SEED`` (seeded random digraph without one). N is an integer >= 2 (at
        most :data:`MAX_NODES`, :data:`MAX_COMPLETE_NODES` for complete), SEED >= 0.
        Seeded families are deterministic for a given numpy version.

    Returns
    -------
    Graph
        Named ``spec``.

    Raises
    ------
    InputError
        Field ``graph``: an unknown name or a malformed family name.
    """
    if not isinstance(spec, str):
        raise InputError("graph", f"expected a graph name, got {_show(spec)}")
    if spec == "paper-N3":
        return Graph.from_edges(3, [(2, 1), (3, 2)], name=spec)
    if spec == "paper-N20":
        return Graph.from_edges(20, _PAPER_N20_EDGES, name=spec)
    family = spec.split(":")[0]
    if family not in _FAMILIES:
        raise InputError("graph", _UNKNOWN_GRAPH.format(spec=_show(spec)))
    build, seeded = _FAMILIES[family]
    N, seed = _family_args(spec, family, seeded)
    rng = np.random.default_rng(seed) if seeded else None
    built = build(N, rng)
    graph = Graph(spec, built if sp.issparse(built) else _coo(N, *built))
    if family == "nospan" and graph.has_spanning_tree():
        raise AssertionError(f"{spec} was built with a directed spanning tree")
    if family == "random" and not graph.has_spanning_tree():
        raise AssertionError(f"{spec} was built without a directed spanning tree")
    return graph
