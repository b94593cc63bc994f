"""Lemma 1's matrix-tree sweep: det(L-bar) as an integer polynomial in the weights of every
labelled digraph on a few nodes, against its spanning trees (the directed matrix-tree
theorem), a reachability search, verify.systems.graph and sympy (part 2 of
:mod:`verify.numerics.laplacian_exact`'s account of the lemma).
"""

from __future__ import annotations

import itertools
import random
import time

from verify.numerics.laplacian_exact import _domain_matrix, _symbolic_laplacian, paper_reduction

__all__ = ["SWEEP_ALGORITHM", "lbar_det_poly", "reaches_all", "spanning_trees",
           "sweep_digraphs"]

#: Name of the algorithm behind :func:`sweep_digraphs`; part of the cache key, together with
#: a hash of the code it runs, so a changed algorithm never reads an old answer.
SWEEP_ALGORITHM = "lemma1-matrix-tree-sweep/1"
#: Largest recorded list of disagreeing graphs (bitmasks) per N in a sweep record.
MAX_RECORDED_DISAGREEMENTS = 10


def _pairs(N):
    """The ordered pairs (i, j), i != j, 0-based: variable k is the weight a_ij of pair k."""
    return [(i, j) for i in range(N) for j in range(N) if i != j]


def _p_add(p, q, sign=1):
    """p + sign * q for polynomials as ``{monomial: int}`` (monomial: sorted variable tuple)."""
    out = dict(p)
    for mono, coeff in q.items():
        value = out.get(mono, 0) + sign * coeff
        if value:
            out[mono] = value
        else:
            out.pop(mono, None)
    return out


def _p_mul(p, q):
    """p * q for dict polynomials."""
    out = {}
    for m1, c1 in p.items():
        for m2, c2 in q.items():
            mono = tuple(sorted(m1 + m2))
            value = out.get(mono, 0) + c1 * c2
            if value:
                out[mono] = value
            else:
                out.pop(mono, None)
    return out


def _p_det(matrix):
    """Determinant of a small square matrix of dict polynomials (Laplace expansion).

    Exact and division free; O(n!) products, meant for n <= 4 (the sweep uses n <= 3).
    """
    size = len(matrix)
    if size == 1:
        return dict(matrix[0][0])
    total = {}
    for col in range(size):
        if not matrix[0][col]:
            continue
        minor = [row[:col] + row[col + 1:] for row in matrix[1:]]
        term = _p_mul(matrix[0][col], _p_det(minor))
        total = _p_add(total, term, sign=-1 if col % 2 else 1)
    return total


def _laplacian_polys(N, present):
    """Rows of L as dict polynomials, one variable per present edge (index into _pairs)."""
    index = {pair: k for k, pair in enumerate(_pairs(N))}
    rows = [dict() for _ in range(N)]
    for i, j in present:
        k = index[i, j]
        rows[i][j] = {(k,): -1}
        rows[i][i] = _p_add(rows[i].get(i, {}), {(k,): 1})
    return rows


def _poly_reduction(rows, n):
    """:func:`paper_reduction` for dict polynomials (subtraction is :func:`_p_add`)."""
    out = []
    for i in range(n):
        row = [dict(rows[i].get(j, {})) for j in range(n)]
        for j in range(n):
            row[j] = _p_add(row[j], rows[n].get(j, {}), sign=-1)
        out.append(row)
    return out


def lbar_det_poly(N, present):
    """det(L-bar) as a polynomial in the weights of the present edges.

    Parameters
    ----------
    N : int
    present : iterable of (int, int)
        0-based pairs (i, j): a_ij is a free symbol (the edge j -> i); absent weights are 0.

    Returns
    -------
    dict
        ``{monomial: coefficient}``, a monomial being the sorted tuple of variable indices
        (index k is the k-th pair of ``[(i, j) for i in range(N) for j in range(N) if i != j]``,
        repeated for powers). Empty when the determinant is the zero polynomial.
    """
    return _p_det(_poly_reduction(_laplacian_polys(N, list(present)), N - 1))


def spanning_trees(N, present):
    """All spanning trees of a digraph by brute force, as monomials.

    A tree rooted at r chooses for each node ``i != r`` one parent j with a_ij present (an
    edge j -> i: i hears j) such that following parents from any node ends at r: an
    out-arborescence of the information flow (an in-arborescence of the "hears" relation).

    Parameters
    ----------
    N : int
    present : iterable of (int, int)
        0-based pairs (i, j) with a_ij present.

    Returns
    -------
    set of tuple
        Each tree as the sorted tuple of its variable indices (see :func:`lbar_det_poly`).
    """
    present = set(present)
    index = {pair: k for k, pair in enumerate(_pairs(N))}
    heard = [[j for j in range(N) if (i, j) in present] for i in range(N)]
    trees = set()
    for root in range(N):
        others = [i for i in range(N) if i != root]
        for choice in itertools.product(*(heard[i] for i in others)):
            parent = dict(zip(others, choice))
            if _reaches_root(parent, root, N):
                trees.add(tuple(sorted(index[i, p] for i, p in parent.items())))
    return trees


def _reaches_root(parent, root, N):
    """Whether following ``parent`` from every node reaches ``root`` (no cycle)."""
    for start in parent:
        node, steps = start, 0
        while node != root:
            node, steps = parent[node], steps + 1
            if steps > N:
                return False
    return True


def reaches_all(N, present):
    """Whether some node reaches every node along the information flow j -> i.

    An independent reimplementation (breadth-first search from each node) of "the graph has
    a directed spanning tree", not using :mod:`verify.systems.graph`.

    Parameters
    ----------
    N : int
    present : iterable of (int, int)
        0-based pairs (i, j): the edge j -> i.

    Returns
    -------
    bool
    """
    hears_me = [[] for _ in range(N)]
    for i, j in present:
        hears_me[j].append(i)
    for root in range(N):
        seen, frontier = {root}, [root]
        while frontier:
            frontier = [i for j in frontier for i in hears_me[j] if i not in seen]
            seen.update(frontier)
        if len(seen) == N:
            return True
    return False


def _graph_py_tree(N, present):
    """``Graph.has_spanning_tree`` on the digraph with weight 1 on every present edge."""
    from verify.systems.graph import Graph

    edges = [(i + 1, j + 1, 1.0) for i, j in present]
    return Graph.from_edges(N, edges, name=f"sweep:{N}").has_spanning_tree()


def _sympy_complete_det(N):
    """det(L-bar) of the complete digraph by sympy, as a dict polynomial (second engine)."""
    rows, domain = _symbolic_laplacian(N)
    n = N - 1
    det = _domain_matrix(paper_reduction(rows, n), (n, n), domain).det()
    out = {}
    for exponents, coeff in det.terms():
        mono = tuple(k for k, e in enumerate(exponents) for _ in range(e))
        out[mono] = int(coeff)
    return out


def _restrict(poly, present_vars):
    """The polynomial with every absent variable set to 0: drop monomials that use one."""
    return {m: c for m, c in poly.items() if present_vars.issuperset(m)}


#: The counters of a sweep record (see :func:`sweep_digraphs`).
_COUNT_KEYS = ("graphs", "with_tree", "without_tree", "agree", "graph_py_agrees_reach",
               "trees_match", "sympy_match", "det_zero_without_tree", "trees_total",
               "tree_det_zero", "tree_det_not_positive")


def _masks(N, sample, seed):
    """Bitmasks of the digraphs to visit: all 2^(N(N-1)), or a seeded sample of them."""
    total = 1 << (N * (N - 1))
    if sample is None or sample >= total:
        return range(total)
    picked = set(random.Random(seed).sample(range(total), sample))
    # The empty and the complete digraph are the extreme cases; always keep them.
    return sorted(picked | {0, total - 1})


def _graph_record(N, mask, pairs, complete_det):
    """Every test on one digraph (bitmask over ``pairs``): a dict of booleans."""
    present = [pair for k, pair in enumerate(pairs) if mask >> k & 1]
    present_vars = {k for k in range(len(pairs)) if mask >> k & 1}
    det = lbar_det_poly(N, present)
    trees = spanning_trees(N, present)
    return {
        "positive": bool(det) and all(c > 0 for c in det.values()),
        "zero": not det,
        "reach": reaches_all(N, present),
        "graph_py": _graph_py_tree(N, present),
        "trees_match": det == {tree: 1 for tree in trees},
        "trees": len(trees),
        "monomials": len(det),
        "sympy_match": det == _restrict(complete_det, present_vars),
    }


def sweep_digraphs(N, sample=None, seed=0):
    """The matrix-tree check on every labelled digraph on N nodes (or a seeded sample).

    For each digraph (one symbol per present weight): det(L-bar) as a polynomial; whether
    it is nonzero with positive coefficients; whether a directed spanning tree exists by
    :meth:`verify.systems.graph.Graph.has_spanning_tree` (weights 1) and by :func:`reaches_all`;
    whether its monomials are exactly the brute-force spanning trees of
    :func:`spanning_trees`, each with coefficient 1; and whether it is the sympy
    determinant of the complete digraph with the absent weights set to zero.

    Parameters
    ----------
    N : int
        Number of nodes, 2..4 in practice (2^(N(N-1)) digraphs: 4, 64, 4096).
    sample : int, optional
        Visit only this many digraphs (seeded, plus the empty and complete ones).
    seed : int, optional
        Seed of the sample.

    Returns
    -------
    dict
        Counts: ``graphs``, ``with_tree``, ``without_tree`` (by :func:`reaches_all`),
        ``agree`` (positive det <=> tree, by both tree tests), ``graph_py_agrees_reach``,
        ``trees_match`` (monomials = trees, coefficients 1), ``sympy_match``,
        ``det_zero_without_tree`` (the negative control), ``trees_total``,
        ``tree_det_zero`` (a spanning tree and det(L-bar) = 0: the lemma would fail),
        ``tree_det_not_positive`` (a spanning tree and a coefficient <= 0, or det = 0),
        ``complete``, ``disagreements`` (the first few bitmasks), ``seconds``.

    References
    ----------
    .. [1] W. T. Tutte (1948); S. Chaiken (1982): see the module docstring.
    """
    start = time.perf_counter()
    pairs = _pairs(N)
    complete_det = _sympy_complete_det(N)
    counts = dict.fromkeys(_COUNT_KEYS, 0)
    disagreements = []
    for mask in _masks(N, sample, seed):
        rec = _graph_record(N, mask, pairs, complete_det)
        counts["graphs"] += 1
        counts["with_tree" if rec["reach"] else "without_tree"] += 1
        agree = rec["positive"] == rec["reach"] == rec["graph_py"]
        counts["agree"] += agree
        counts["graph_py_agrees_reach"] += rec["graph_py"] == rec["reach"]
        counts["trees_match"] += rec["trees_match"]
        counts["sympy_match"] += rec["sympy_match"]
        counts["det_zero_without_tree"] += rec["zero"] and not rec["reach"]
        counts["trees_total"] += rec["trees"]
        # The lemma's own failure mode: a spanning tree (by both tests) and yet det = 0.
        tree = rec["reach"] and rec["graph_py"]
        counts["tree_det_zero"] += tree and rec["zero"]
        counts["tree_det_not_positive"] += tree and not rec["positive"]
        ok = agree and rec["trees_match"] and rec["sympy_match"]
        if not ok and len(disagreements) < MAX_RECORDED_DISAGREEMENTS:
            disagreements.append(mask)
    return counts | {"N": N, "complete": sample is None or counts["graphs"] == 1 << len(pairs),
                     "disagreements": disagreements,
                     "seconds": time.perf_counter() - start}
