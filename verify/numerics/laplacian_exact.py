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
   r deleted): ``det(Lbar) = sum_r det L^(r)``. By the directed matrix-tree theorem each ``det
   L^(r)`` is the weighted count of the spanning trees rooted at r, so ``det(Lbar)`` is a
   polynomial in the weights whose monomials are exactly the spanning trees (any root), each with
   coefficient 1.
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

This module holds the identity and the exact per-graph check. The matrix-tree sweep
(:func:`~verify.numerics.laplacian_sweep.sweep_digraphs`) is in
:mod:`verify.numerics.laplacian_sweep`, its on-disk cache in
:mod:`verify.numerics.laplacian_cache`, and the floating-point view
(:func:`~verify.numerics.laplacian_float.spectral_comparison`) in
:mod:`verify.numerics.laplacian_float`.

References
----------
.. [1] W. T. Tutte, "The dissection of equilateral triangles into equilateral triangles",
   Proc. Cambridge Philos. Soc. 44 (1948) 463-482 (the directed matrix-tree theorem).
.. [2] S. Chaiken, "A combinatorial proof of the all minors matrix tree theorem",
   SIAM J. Algebraic Discrete Methods 3 (1982) 319-329.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field


__all__ = ["DET_PRIMES", "EXACT_DENSE_MAX_N", "IdentityCheck", "SimilarityCheck",
           "exact_laplacian", "exact_similarity", "identity_check", "paper_reduction"]

#: Primes for the determinant test: ``det(M) mod p != 0`` proves ``det(M) != 0`` for an
#: integer M; three independent primes make a false "zero" (p | det) practically impossible.
DET_PRIMES = (2**61 - 1, 2**31 - 1, 1_000_000_007)
#: Above this N the exact similarity is checked blockwise on the sparse rows (the blocks of
#: T L T^-1 written out by hand) instead of by dense integer matrix products.
EXACT_DENSE_MAX_N = 1000
#: Largest L-bar whose exact integer determinant is computed when every residue is zero.
EXACT_DET_MAX_N = 200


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


# ============================================================================ 3. exact, per graph


def exact_laplacian(graph):
    """The exact Laplacian of a graph, scaled to integers.

    Every float weight is a dyadic rational ``p / 2^k`` (converted exactly, as
    :class:`fractions.Fraction` would); multiplying by ``scale = 2^max k`` makes every weight
    and every row sum an integer. A positive scale changes neither the similarity
    ``T (cL) T^-1 = c T L T^-1`` nor whether det(L-bar) vanishes.

    Parameters
    ----------
    graph : verify.systems.graph.Graph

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
    graph : verify.systems.graph.Graph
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
