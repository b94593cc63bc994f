"""Exact and symbolic checks of Lemma 1 (LbarL): the spectrum of the reduced Laplacian L-bar.

Lemma 1 of the paper: for the Laplacian L of a graph with a directed spanning tree, the
eigenvalues of L-bar (``Lbar_ij = l_ij - l_Nj``, size N - 1) are the nonzero eigenvalues of L.
The lemma has two ingredients, checked here separately because they differ in content:

1. **An identity** that holds for *every* matrix with zero row sums, spanning tree or not.
   With ``Pi = [I, -1]`` and ``T = [Pi; e_N']`` (so ``T^-1 = [[I, 1], [0, 1]]``)::

       T L T^-1 = [[Lbar, 0], [l_N(1:N-1), 0]]

   (block lower-triangular), hence ``det(sI - L) = s det(sI - Lbar)``: the spectrum of L is
   that of L-bar plus one zero. The proof's maps ``Lbar = Pi L [I 0]'`` and
   ``L [I 0]' Pi = L`` are the same two facts. :func:`identity_check` proves these as
   polynomial identities over ``ZZ[a_ij]`` for the complete digraph (one symbol per weight;
   any digraph on N nodes is a specialization, weights set to zero). On its own the identity
   says little: it leaves open that L-bar has the eigenvalue 0 as well.
2. **The content**: 0 is not an eigenvalue of L-bar, i.e. ``det(Lbar) != 0``, exactly when
   the graph has a directed spanning tree. Comparing the coefficients of ``s`` in the
   identity, ``(-1)^(N-1) det(Lbar)`` is the coefficient of ``s`` in ``det(sI - L)``, which is
   ``(-1)^(N-1)`` times the sum of the principal (N-1)-minors ``det L^(r)`` (row and column
   r deleted): ``det(Lbar) = sum_r det L^(r)``. By the directed matrix-tree theorem each ``det L^(r)`` is the weighted count of
   the spanning trees rooted at r, so ``det(Lbar)`` is a polynomial in the weights whose
   monomials are exactly the spanning trees (any root), each with coefficient 1.
   :func:`sweep_digraphs` checks this on every labelled digraph on N <= 4 nodes against a
   brute-force enumeration of the trees and two independent reachability tests.

   *Orientation.* ``a_ij > 0`` is the edge ``j -> i`` (agent i hears j) and
   ``l_ii = sum_j a_ij`` (row sums: in-degrees in the information flow). Expanding
   ``det L^(r)`` picks, for every node ``i != r``, one ``j`` with ``a_ij > 0``: a parent that
   i *hears*. The surviving (acyclic) choices are the trees in which every node other than r
   has exactly one incoming information edge ``parent -> i``, and r has none: spanning
   *out*-arborescences rooted at r in the information-flow graph (r reaches everybody,
   the paper's "directed spanning tree" with root r). In the "hears" graph (edge ``i -> j``
   when ``a_ij > 0``) the same trees are in-arborescences converging to r. The edge set fixes
   the root (the one node without a parent), so distinct trees give distinct monomials.
3. **Per graph**, exactly: :func:`exact_similarity` forms ``T L T^-1`` in integer arithmetic
   (python-flint ``fmpz_mat``; float weights are dyadic rationals, scaled to integers by a
   power of two, which changes neither the similarity nor the zero pattern of det) and
   checks ``det(Lbar) != 0`` modulo a prime (a nonzero residue proves a nonzero integer).
   :func:`spectral_comparison` adds the floating-point view: computed eigenvalues of L and
   L-bar matched within a stated perturbation bound.

This module holds the identity, the matrix-tree sweep and the exact per-graph check. The
floating-point view (:func:`spectral_comparison`, :func:`eigenvalue_bound`, :func:`rounded`)
is in :mod:`verify.laplacian_float`, and the on-disk cache of the sweeps
(:func:`sweep_cached`, :func:`cache_dir`) in :mod:`verify.laplacian_cache`; their names are
importable from here as well.

References
----------
.. [1] W. T. Tutte, "The dissection of equilateral triangles into equilateral triangles",
   Proc. Cambridge Philos. Soc. 44 (1948) 463-482 (the directed matrix-tree theorem).
.. [2] S. Chaiken, "A combinatorial proof of the all minors matrix tree theorem",
   SIAM J. Algebraic Discrete Methods 3 (1982) 319-329.
"""

from __future__ import annotations

import itertools
import random
import time
from dataclasses import asdict, dataclass, field

from verify.laplacian_cache import (
    CACHE_ENV,
    CACHE_SUBDIR,
    DEFAULT_CACHE_ROOT,
    cache_dir,
    sweep_cached,
    sweep_version,
)
from verify.laplacian_float import (
    BEK_FACTOR,
    EIGVEC_CONDITION_MAX,
    SpectralCheck,
    eigenvalue_bound,
    rounded,
    spectral_comparison,
)
from verify.tolerances import EPS

__all__ = [
    "CACHE_ENV",
    "CACHE_SUBDIR",
    "DET_PRIMES",
    "EXACT_DENSE_MAX_N",
    "SWEEP_ALGORITHM",
    "IdentityCheck",
    "SimilarityCheck",
    "SpectralCheck",
    "cache_dir",
    "exact_laplacian",
    "exact_similarity",
    "identity_check",
    "lbar_det_poly",
    "paper_reduction",
    "reaches_all",
    "spanning_trees",
    "spectral_comparison",
    "sweep_digraphs",
    "sweep_cached",
]

# Also importable from here: the names that moved to verify.laplacian_float and
# verify.laplacian_cache, and EPS (proofs.lemma1 reads it from this module).
__all__ += ["BEK_FACTOR", "DEFAULT_CACHE_ROOT", "EIGVEC_CONDITION_MAX", "EPS",
            "eigenvalue_bound", "rounded", "sweep_version"]

#: Name of the algorithm behind :func:`sweep_digraphs`; part of the cache key, together with
#: a hash of the code it runs, so a changed algorithm never reads an old answer.
SWEEP_ALGORITHM = "lemma1-matrix-tree-sweep/1"
#: Primes for the determinant test: ``det(M) mod p != 0`` proves ``det(M) != 0`` for an
#: integer M; three independent primes make a false "zero" (p | det) practically impossible.
DET_PRIMES = (2**61 - 1, 2**31 - 1, 1_000_000_007)
#: Above this N the exact similarity is checked blockwise on the sparse rows (the blocks of
#: T L T^-1 written out by hand) instead of by dense integer matrix products.
EXACT_DENSE_MAX_N = 1000
#: Largest L-bar whose exact integer determinant is computed when every residue is zero.
EXACT_DET_MAX_N = 200
#: Largest recorded list of disagreeing graphs (bitmasks) per N in a sweep record.
MAX_RECORDED_DISAGREEMENTS = 10


# ============================================================================ common helpers


def paper_reduction(rows, n):
    """The paper's reduced Laplacian from sparse rows: ``Lbar_ij = l_ij - l_Nj``.

    Parameters
    ----------
    rows : list of dict
        Row ``i`` (0-based, ``i = 0..n``) maps column ``j`` to ``l_ij`` (absent: 0). The
        entries may be any ring elements supporting subtraction with ``int`` (Python or
        flint integers, sympy polynomial ring elements).
    n : int
        ``N - 1``; row ``n`` is the last row of L.

    Returns
    -------
    list of dict
        ``n`` rows, columns ``0..n-1``; exact zeros omitted.

    Notes
    -----
    Every exact check takes the candidate L-bar through a function of this signature, so
    the checks can be shown to reject a wrong definition (e.g. ``l_ij - l_1j``).
    """
    last = {j: v for j, v in rows[n].items() if j < n}
    out = []
    for i in range(n):
        row = {j: v for j, v in rows[i].items() if j < n}
        for j, v in last.items():
            row[j] = row.get(j, 0) - v
        out.append({j: v for j, v in row.items() if v != 0})
    return out


def _dense(rows, n_cols, zero=0):
    """Sparse rows (list of dict) to a dense list of lists."""
    out = []
    for row in rows:
        dense = [zero] * n_cols
        for j, v in row.items():
            dense[j] = v
        out.append(dense)
    return out


# ============================================================================ 1. the identity


@dataclass
class IdentityCheck:
    """The polynomial identities of Lemma 1 for the complete digraph on N nodes.

    Attributes
    ----------
    N : int
    similarity : bool
        ``T L T^-1`` has top-left block L-bar, top-right column 0 and corner 0, exactly.
    inverse : bool
        ``T T^-1 = I``, so ``T L T^-1`` is a similarity.
    bottom_left : bool
        The free block ``*`` is ``l_N(1:N-1)``, as derived by hand.
    maps : bool
        ``Lbar = Pi L [I 0]'`` and ``L [I 0]' Pi = L`` (the proof's two maps).
    charpoly : bool or None
        ``det(sI - L) = s det(sI - Lbar)`` by direct characteristic polynomials
        (None: not computed at this N).
    seconds_similarity, seconds_charpoly : float
    generators : int
        Number of weight symbols, N (N - 1).
    """

    N: int
    similarity: bool
    inverse: bool
    bottom_left: bool
    maps: bool
    charpoly: bool | None
    seconds_similarity: float
    seconds_charpoly: float
    generators: int

    @property
    def holds(self):
        """bool: every identity that was computed holds."""
        parts = [self.similarity, self.inverse, self.bottom_left, self.maps]
        return all(parts) and self.charpoly is not False

    def to_dict(self):
        return asdict(self) | {"holds": self.holds}


def _symbolic_laplacian(N):
    """L of the complete digraph over ``ZZ[a_ij]``: sparse rows and the polynomial domain."""
    import sympy

    pairs = [(i, j) for i in range(N) for j in range(N) if i != j]
    symbols = [sympy.Symbol(f"a_{i + 1}_{j + 1}") for i, j in pairs]
    domain = sympy.ZZ[tuple(symbols)]
    rows = [dict() for _ in range(N)]
    for (i, j), gen in zip(pairs, domain.gens):
        rows[i][j] = -gen
        rows[i][i] = rows[i].get(i, domain.zero) + gen
    return rows, domain


def _domain_matrix(rows, shape, domain):
    """A sympy DomainMatrix from sparse rows of domain elements (or ints)."""
    from sympy.polys.matrices import DomainMatrix

    dense = [[domain.convert(v) for v in row] for row in _dense(rows, shape[1], domain.zero)]
    return DomainMatrix(dense, shape, domain)


def _structure_matrices(N, domain):
    """T = [Pi; e_N'], T^-1 = [[I, 1], [0, 1]], Pi = [I, -1] and E = [I 0]' over ``domain``."""
    n = N - 1
    T = [{i: 1, n: -1} for i in range(n)] + [{n: 1}]
    T_inv = [{i: 1, n: 1} for i in range(n)] + [{n: 1}]
    embed = [{i: 1} for i in range(n)] + [{}]
    return (_domain_matrix(T, (N, N), domain), _domain_matrix(T_inv, (N, N), domain),
            _domain_matrix(T[:n], (n, N), domain), _domain_matrix(embed, (N, n), domain))


def _blocks(M, n):
    """Top-left n x n, top-right column, bottom-left row and corner of an (n+1)-square."""
    return (M.extract(range(n), range(n)), M.extract(range(n), [n]),
            M.extract([n], range(n)), M.extract([n], [n]))


def identity_check(N, charpoly=True, reducer=paper_reduction):
    """Prove the identities of Lemma 1's proof for the complete digraph on N nodes.

    All arithmetic is exact over the polynomial ring ``ZZ[a_ij]`` (sympy ``DomainMatrix``):
    an identity of matrices of polynomials holds iff every entry of the difference expands
    to the zero polynomial, which is what the ring's equality tests.

    Parameters
    ----------
    N : int
        Number of nodes, >= 2.
    charpoly : bool, optional
        Also compare the characteristic polynomials directly (Berkowitz, division free; the
        cost grows fast: about 1 s at N = 6 and a minute at N = 7).
    reducer : callable, optional
        ``reducer(rows, n) -> rows``, the candidate L-bar (default the paper's definition);
        a wrong one must make the checks fail.

    Returns
    -------
    IdentityCheck

    Notes
    -----
    The similarity implies the characteristic-polynomial identity without computing it:
    ``T L T^-1`` is block lower-triangular, so
    ``det(sI - L) = det(sI - T L T^-1) = det(sI - Lbar) * s``. Both rely only on
    ``L 1 = 0``; see the module docstring for why the spanning tree is still needed.
    """
    start = time.perf_counter()
    rows, domain = _symbolic_laplacian(N)
    n = N - 1
    L = _domain_matrix(rows, (N, N), domain)
    Lbar = _domain_matrix(reducer(rows, n), (n, n), domain)
    T, T_inv, Pi, embed = _structure_matrices(N, domain)
    top_left, top_right, bottom_left, corner = _blocks(T * L * T_inv, n)
    zero_col = _domain_matrix([{} for _ in range(n)], (n, 1), domain)
    zero_corner = _domain_matrix([{}], (1, 1), domain)
    last_row = _domain_matrix([{j: v for j, v in rows[n].items() if j < n}], (1, n), domain)
    result = IdentityCheck(
        N=N,
        similarity=top_left == Lbar and top_right == zero_col and corner == zero_corner,
        inverse=T * T_inv == _domain_matrix([{i: 1} for i in range(N)], (N, N), domain),
        bottom_left=bottom_left == last_row,
        maps=Pi * L * embed == Lbar and L * embed * Pi == L,
        charpoly=None, seconds_similarity=time.perf_counter() - start, seconds_charpoly=0.0,
        generators=N * (N - 1))
    if charpoly:
        start = time.perf_counter()
        p_L, p_Lbar = L.charpoly(), Lbar.charpoly()
        # det(sI - L) = s det(sI - Lbar): same coefficients, shifted by one power of s.
        result.charpoly = list(p_L) == list(p_Lbar) + [domain.zero]
        result.seconds_charpoly = time.perf_counter() - start
    return result


# ============================================================================ 2. matrix-tree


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
    a directed spanning tree", not using :mod:`verify.graph`.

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
    from verify.graph import Graph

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
    :meth:`verify.graph.Graph.has_spanning_tree` (weights 1) and by :func:`reaches_all`;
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


# ============================================================================ 3. exact, per graph


def exact_laplacian(graph):
    """The exact Laplacian of a graph, scaled to integers.

    Every float weight is a dyadic rational ``p / 2^k`` (converted exactly, as
    :class:`fractions.Fraction` would); multiplying by ``scale = 2^max k`` makes every weight
    and every row sum an integer. A positive scale changes neither the similarity
    ``T (cL) T^-1 = c T L T^-1`` nor whether det(L-bar) vanishes.

    Parameters
    ----------
    graph : verify.graph.Graph

    Returns
    -------
    rows : list of dict
        Row i maps j to ``scale * l_ij`` (Python ints); the diagonal is the exact row sum.
    scale : int
        A power of two (1 for integer weights).
    """
    coo = graph.weights.tocoo()
    ratios = [float(w).as_integer_ratio() for w in coo.data]
    scale = max((q for _, q in ratios), default=1)
    rows = [dict() for _ in range(graph.N)]
    for i, j, (p, q) in zip(coo.row.tolist(), coo.col.tolist(), ratios):
        weight = p * (scale // q)
        rows[i][j] = -weight
        rows[i][i] = rows[i].get(i, 0) + weight
    return rows, scale


@dataclass
class SimilarityCheck:
    """The exact per-graph check: ``T L T^-1 = [[Lbar, 0], [*, 0]]`` and det(L-bar) != 0.

    Attributes
    ----------
    graph : str
    N : int
    method : str
        ``"dense fmpz_mat"`` or ``"blockwise"`` (the blocks written out by hand).
    similarity : bool
        Top-left block equals the candidate L-bar, top-right column and corner are zero.
    failure : str or None
        The first failing entry (a witness), else None.
    det_nonzero : bool or None
        det(L-bar) != 0 proved (True), det(L-bar) = 0 exactly (False), or undecided (None:
        zero modulo every prime and too large for the exact determinant).
    det_proof : str
        How det was decided (the prime with a nonzero residue, or "exact").
    scale : int
        The power of two that made the weights integers.
    seconds : float
    """

    graph: str
    N: int
    method: str
    similarity: bool
    failure: str | None
    det_nonzero: bool | None
    det_proof: str
    scale: int
    seconds: float = 0.0
    candidate: list = field(default=None, repr=False)

    def to_dict(self):
        out = asdict(self)
        out.pop("candidate")
        out["scale_log2"] = self.scale.bit_length() - 1
        out.pop("scale")
        return out


def _dense_blocks(rows, candidate, N):
    """T L T^-1 by dense integer products; return the first failing entry or None."""
    import flint

    n = N - 1
    T = flint.fmpz_mat(_dense([{i: 1, n: -1} for i in range(n)] + [{n: 1}], N))
    T_inv = flint.fmpz_mat(_dense([{i: 1, n: 1} for i in range(n)] + [{n: 1}], N))
    if T * T_inv != flint.fmpz_mat(_dense([{i: 1} for i in range(N)], N)):
        return "T T^-1 != I"
    entries = (T * flint.fmpz_mat(_dense(rows, N)) * T_inv).entries()
    expected = _dense(candidate, n)
    for i in range(n):
        for j in range(n):
            if entries[i * N + j] != expected[i][j]:
                return f"top-left ({i + 1}, {j + 1}) of T L T^-1 differs from L-bar"
        if entries[i * N + n] != 0:
            return f"top-right entry ({i + 1}, {N}) of T L T^-1 is not 0"
    if entries[n * N + n] != 0:
        return f"corner ({N}, {N}) of T L T^-1 is not 0"
    return None


def _sparse_blocks(rows, candidate, N):
    """T L T^-1 blockwise from sparse rows; return the first failing entry or None.

    With ``L = [[L11, l12], [l21, l22]]``, ``T = [[I, -1], [0, 1]]`` and
    ``T^-1 = [[I, 1], [0, 1]]``, multiplying out by hand::

        T L T^-1 = [[L11 - 1 l21,  (L11 - 1 l21) 1 + l12 - 1 l22],
                    [l21,          l21 1 + l22                  ]]

    so the top-right column is (row sum of row i) - (row sum of row N) and the corner is the
    row sum of row N; each is formed here from the integer entries, not assumed zero.
    """
    n = N - 1
    # The block L11 - 1 l21 is, entry by entry, the paper's definition of L-bar; what this
    # form adds is the zero blocks (from the integer row sums). The dense path forms the
    # products themselves, and the tests check that both paths agree.
    top_left = paper_reduction(rows, n)
    for i in range(n):
        if top_left[i] != candidate[i]:
            j = min(k for k in set(top_left[i]) | set(candidate[i])
                    if top_left[i].get(k, 0) != candidate[i].get(k, 0))
            return f"top-left ({i + 1}, {j + 1}) of T L T^-1 differs from L-bar"
        if sum(top_left[i].values()) + rows[i].get(n, 0) - rows[n].get(n, 0) != 0:
            return f"top-right entry ({i + 1}, {N}) of T L T^-1 is not 0"
    if sum(rows[n].values()) != 0:
        return f"corner ({N}, {N}) of T L T^-1 is not 0"
    return None


def _det_status(candidate, n):
    """Decide det(L-bar) != 0 for integer L-bar: residues mod primes, then exactly."""
    import flint

    for p in DET_PRIMES:
        dense = _dense([{j: v % p for j, v in row.items()} for row in candidate], n)
        if int(flint.nmod_mat(dense, p).det()) != 0:
            return True, f"residue mod {p} is nonzero"
    if n <= EXACT_DET_MAX_N:
        det = flint.fmpz_mat(_dense(candidate, n)).det()
        return det != 0, "exact integer determinant"
    return None, f"zero modulo {len(DET_PRIMES)} primes, too large for the exact determinant"


def exact_similarity(graph, reducer=paper_reduction, dense_max_n=EXACT_DENSE_MAX_N):
    """Check Lemma 1 exactly on one graph: the similarity and det(L-bar) != 0.

    Parameters
    ----------
    graph : verify.graph.Graph
    reducer : callable, optional
        ``reducer(rows, n) -> rows``: the candidate L-bar from the integer rows of L (default
        the paper's ``l_ij - l_Nj``).
    dense_max_n : int, optional
        Dense integer products up to this N, the blockwise form above.

    Returns
    -------
    SimilarityCheck
        With ``similarity`` and ``det_nonzero`` both True the spectrum of L-bar is exactly
        the spectrum of L with one zero removed, and contains no zero.
    """
    start = time.perf_counter()
    rows, scale = exact_laplacian(graph)
    N, n = graph.N, graph.N - 1
    candidate = reducer(rows, n)
    dense = N <= dense_max_n
    failure = (_dense_blocks if dense else _sparse_blocks)(rows, candidate, N)
    det_nonzero, det_proof = _det_status(candidate, n)
    return SimilarityCheck(graph.name, N, "dense fmpz_mat" if dense else "blockwise",
                           failure is None, failure, det_nonzero, det_proof, scale,
                           time.perf_counter() - start, candidate)
