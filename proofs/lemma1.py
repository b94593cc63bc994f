"""Lemma 1 (LbarL): the eigenvalues of L-bar are the nonzero eigenvalues of L.

Three parts, all reported in one :class:`~verify.claims.Result` of ``lemma1.spectrum``:

1. **Identity** (symbolic, sympy over ``ZZ[a_ij]``): ``T L T^-1 = [[Lbar, 0], [*, 0]]`` with
   ``T = [Pi; e_N']``, the proof's maps, and ``det(sI - L) = s det(sI - Lbar)``, for the
   complete digraph with one symbol per weight. True for every zero-row-sum matrix, so it
   proves little alone (0 could still be an eigenvalue of L-bar).
2. **Matrix-tree** (exact integer polynomials): on every labelled digraph on 2..4 nodes,
   ``det(Lbar)`` has positive coefficients, one per spanning tree, exactly when the graph has
   a directed spanning tree; without one it is 0 identically (the hypothesis is needed).
3. **Per graph** (the selection's graphs and seeded random digraphs up to N = 500): the
   similarity in exact integer arithmetic and ``det(Lbar) != 0`` modulo a prime, plus a
   floating-point comparison of the computed spectra within a stated perturbation bound.

The heavy parts are set by the module constants below (read at call time, so a test may
monkeypatch them); ``verify run`` uses them as they are.

References
----------
.. [1] W. T. Tutte, "The dissection of equilateral triangles into equilateral triangles",
   Proc. Cambridge Philos. Soc. 44 (1948) 463-482.
.. [2] S. Chaiken, "A combinatorial proof of the all minors matrix tree theorem",
   SIAM J. Algebraic Discrete Methods 3 (1982) 319-329.
"""

import copy
import functools
import time
import weakref
from dataclasses import asdict, dataclass

import numpy as np

from verify import claims
from verify.core import progress
from verify.core.tolerances import EPS
from verify.numerics import laplacian_exact as lx
from verify.numerics import laplacian_float as lf
from verify.numerics import laplacian_cache as lc
from verify.claims import Case, Rigor, Verdict
from verify.systems.graph_families import builtin_graph

#: The symbolic similarity and maps are proved for N = IDENTITY_MIN_N..IDENTITY_MAX_N
#: (about 4 s in all at 24; 1 s at N = 30 alone, the ring has N (N - 1) generators).
IDENTITY_MIN_N = 2
IDENTITY_MAX_N = 24
#: The direct characteristic polynomials up to this N (1 s at N = 6, about a minute at 7).
CHARPOLY_MAX_N = 6
#: Every labelled digraph on 2..SWEEP_MAX_N nodes (4 + 64 + 4096 = 4,164 at 4).
SWEEP_MAX_N = 4
#: Sizes of the seeded random digraphs ``random:N:SEED`` of part 3.
RANDOM_LADDER = (10, 50, 100, 200, 500)
#: The seed of those digraphs.
RANDOM_SEED = 1
#: Cache folder of the sweep (None: ``$XDG_CACHE_HOME/verify`` or ``~/.cache/verify``).
CACHE_DIRECTORY = None
#: Decimals kept in the recorded timings (seconds).
TIMING_DIGITS = 4

SPECTRUM_ID = "lemma1.spectrum"
STATEMENT_ID = "lemma1"
REF = "Lemma 1 (LbarL)"
SPECTRUM_STATEMENT = ("For a Laplacian L of a graph with a directed spanning tree, the "
                      "eigenvalues of L-bar (Lbar_ij = l_ij - l_Nj, size N-1) are the nonzero "
                      "eigenvalues of L.")
SPECTRUM_USES = ("cond.spanning_tree",)

IDENTITY_NOTE = (
    "T L T^-1 = [[Lbar, 0], [*, 0]] (hence det(sI - L) = s det(sI - Lbar)) uses only L 1 = 0: "
    "it holds for every matrix with zero row sums, spanning tree or not, so on its own it "
    "proves little - it leaves 0 as a possible eigenvalue of L-bar. The content is "
    "det(L-bar) != 0, which needs the spanning tree (part matrix_tree).")
ORIENTATION_NOTE = (
    "a_ij > 0 is the edge j -> i (agent i hears j), l_ii = sum_j a_ij. det L^(r) (row and "
    "column r deleted) counts, with weights, the spanning trees in which every node i != r "
    "has one parent j it hears: out-arborescences of the information flow rooted at r "
    "(in-arborescences towards r of the 'hears' relation). det(L-bar) = sum_r det L^(r), "
    "one monomial per tree, coefficient 1 (directed matrix-tree theorem: Tutte 1948, "
    "Chaiken 1982).")
NEGATIVE_NOTE = (
    "without a directed spanning tree det(L-bar) = 0 identically: 0 stays an eigenvalue of "
    "L-bar and the spectral statement fails - the hypothesis is needed")
FLOAT_NOTE = (
    "computed eig(L) vs computed eig(L-bar) + {0}, matched by linear_sum_assignment on "
    "|difference|; bound = bound(L) + bound(L-bar), each the Bauer-Fike (2n-1) kappa(V) ||E|| "
    "when the computed eigenvector matrix has kappa <= "
    f"{lf.EIGVEC_CONDITION_MAX:.0e}, else the Bhatia-Elsner-Krause worst case "
    "4 2^(-1/n) (2||A|| + ||E||)^(1-1/n) ||E||^(1/n) (defective matrices scatter like "
    "||E||^(1/k)), with ||E|| = (c n + 1) eps ||A||_F, c = definiteness_factor")


@dataclass(frozen=True)
class Parameters:
    """What a run of ``lemma1.spectrum`` covers (see the module constants)."""

    identity_min_n: int
    identity_max_n: int
    charpoly_max_n: int
    sweep_max_n: int
    random_ladder: tuple
    random_seed: int
    cache_directory: object = None


def default_parameters():
    """The parameters of ``verify run``, read from the module constants now."""
    return Parameters(IDENTITY_MIN_N, IDENTITY_MAX_N, CHARPOLY_MAX_N, SWEEP_MAX_N,
                      tuple(RANDOM_LADDER), RANDOM_SEED, CACHE_DIRECTORY)


# ============================================================================ part 1


@functools.lru_cache(maxsize=1)
def general_identity():
    """The similarity for every N at once (sympy block matrices of symbolic size n = N - 1):
    with L = [[L11, l12], [l21, l22]] and zero row sums (l12 = -L11 1, l22 = -l21 1),
    T = [[I, -1], [0, 1]] and T^-1 = [[I, 1], [0, 1]],

        T L T^-1 = [[L11 - 1 l21, 0], [l21, 0]],   L11 - 1 l21 = L-bar (l_ij - l_Nj),

    so det(sI - L) = s det(sI - L-bar) for every N, spanning tree or not.

    Returns
    -------
    Case
        holds when sympy reduces the two off blocks to the zero matrix, T T^-1 to I and the
        top-left block to L11 - 1 l21.
    """
    import sympy as sp

    n = sp.Symbol("n", integer=True, positive=True)
    L11, l21 = sp.MatrixSymbol("L11", n, n), sp.MatrixSymbol("l21", 1, n)
    one, eye, zero = sp.OneMatrix(n, 1), sp.Identity(n), sp.ZeroMatrix(1, n)
    L = sp.BlockMatrix([[L11, -L11 * one], [l21, -l21 * one]])
    T = sp.BlockMatrix([[eye, -one], [zero, sp.Identity(1)]])
    T_inv = sp.BlockMatrix([[eye, one], [zero, sp.Identity(1)]])
    product = sp.block_collapse(T * T_inv)
    M = sp.block_collapse(T * L * T_inv)
    checks = {
        "T T^-1 = I": all(sp.expand(product.blocks[i, j]) == (
            sp.Identity(n) if (i, j) == (0, 0) else sp.Identity(1) if (i, j) == (1, 1)
            else sp.ZeroMatrix(*product.blocks[i, j].shape)) for i in range(2) for j in range(2)),
        "top right 0": sp.expand(M.blocks[0, 1]) == sp.ZeroMatrix(n, 1),
        "bottom right 0": sp.expand(M.blocks[1, 1]) == sp.ZeroMatrix(1, 1),
        "top left L-bar": sp.expand(M.blocks[0, 0] - (L11 - one * l21)) == sp.ZeroMatrix(n, n),
    }
    ok = all(checks.values())
    return Case(None, None, None, None, None, Verdict.HOLDS if ok else Verdict.VIOLATED,
                extra={"part": "identity", "N": "every N >= 2 (block matrices of symbolic "
                       "size)", "checks": checks,
                       "reason": "T L T^-1 = [[L-bar, 0], [l21, 0]] for every N (sympy block "
                                 "algebra, symbolic size)" if ok else
                                 f"the block identity fails: {checks}"})


def identity_part(min_n, max_n, charpoly_max_n):
    """Part 1: the symbolic identities for the complete digraph, N = min_n..max_n.

    Returns
    -------
    cases : list of Case
    summary : dict
    """
    start = time.perf_counter()
    hits = _identity_memo.cache_info().hits
    checks = []
    for N in range(min_n, max_n + 1):
        progress.note(f"lemma1: symbolic identity, N = {N}")
        checks.append(_identity_memo(N, N <= charpoly_max_n))
    reused = _identity_memo.cache_info().hits - hits
    cases = [_identity_case(check) for check in checks]
    with_charpoly = [c for c in checks if c.charpoly is not None]
    summary = {
        "N": [min_n, max_n], "holds": sum(c.holds for c in checks), "checked": len(checks),
        "charpoly_N": [with_charpoly[0].N, with_charpoly[-1].N] if with_charpoly else None,
        "charpoly_holds": sum(bool(c.charpoly) for c in with_charpoly),
        "note": IDENTITY_NOTE, "reused_in_process": reused,
        "seconds": time.perf_counter() - start,
        "seconds_by_N": {c.N: round(c.seconds_similarity + c.seconds_charpoly, TIMING_DIGITS)
                         for c in checks},
    }
    return cases, summary


@functools.lru_cache(maxsize=None)
def _identity_memo(N, charpoly):
    """:func:`verify.numerics.laplacian_exact.identity_check`, once per process (it is pure).

    A command line run, or a test session calling the command several times, proves each
    identity once; the recorded seconds are those of the proof.
    """
    return lx.identity_check(N, charpoly=charpoly)


def _identity_case(check):
    """One case per N of part 1."""
    failed = [name for name in ("similarity", "inverse", "bottom_left", "maps", "charpoly")
              if getattr(check, name) is False]
    verdict = Verdict.VIOLATED if failed else Verdict.HOLDS
    reason = (f"polynomial identities fail: {', '.join(failed)}" if failed else
              "T L T^-1 = [[Lbar, 0], [l_N, 0]], T T^-1 = I, Lbar = Pi L [I 0]', "
              "L [I 0]' Pi = L" + (", det(sI-L) = s det(sI-Lbar)" if check.charpoly else "")
              + " as polynomial identities")
    return Case(f"complete digraph on {check.N} nodes, symbolic weights", None, None, None,
                None, verdict, extra={"part": "identity", "reason": reason,
                                      "identity": check.to_dict()})


# ============================================================================ part 2


def sweep_part(max_n, directory=None):
    """Part 2: the matrix-tree check on every labelled digraph on 2..max_n nodes (cached).

    Returns
    -------
    cases : list of Case
    summary : dict
    """
    start = time.perf_counter()
    records, cache = lc.sweep_cached(max_n, directory)
    cases = [_sweep_case(record) for record in records]
    total = {key: sum(r[key] for r in records)
             for key in ("graphs", "with_tree", "without_tree", "agree",
                         "det_zero_without_tree", "trees_total")}
    summary = {
        "per_N": {r["N"]: {k: v for k, v in r.items() if k != "N"} for r in records},
        **total, "cache": cache, "orientation": ORIENTATION_NOTE,
        "negative_control": {"graphs_without_tree": total["without_tree"],
                             "det_zero": total["det_zero_without_tree"],
                             "note": NEGATIVE_NOTE},
        "seconds": time.perf_counter() - start,
    }
    return cases, summary


def _sweep_case(record):
    """One case per N of part 2: violated only on a tree with det(L-bar) = 0 identically."""
    N, graphs = record["N"], record["graphs"]
    fine = (record["agree"] == graphs and record["trees_match"] == graphs
            and record["sympy_match"] == graphs)
    if record["tree_det_zero"]:
        verdict = Verdict.VIOLATED
        reason = (f"{record['tree_det_zero']} digraph(s) with a directed spanning tree have "
                  f"det(L-bar) = 0 identically (first bitmasks {record['disagreements']})")
    elif not fine:
        verdict = Verdict.INCONCLUSIVE
        reason = (f"independent computations disagree: agree {record['agree']}, trees match "
                  f"{record['trees_match']}, sympy match {record['sympy_match']} of {graphs} "
                  f"(first bitmasks {record['disagreements']})")
    else:
        verdict = Verdict.HOLDS
        reason = (f"{graphs} digraphs: det(L-bar) has positive coefficients exactly on the "
                  f"{record['with_tree']} with a directed spanning tree (graph.py and an "
                  f"independent search agree); monomials = spanning trees "
                  f"({record['trees_total']} in all), coefficients 1; "
                  f"det(L-bar) = 0 on the {record['without_tree']} without one")
    counts = {k: v for k, v in record.items() if k not in ("N", "disagreements")}
    return Case(f"all labelled digraphs on {N} nodes", None, None, None, None, verdict,
                extra={"part": "matrix_tree", "reason": reason, "counts": counts})


# ============================================================================ part 3


def ladder_graphs(ladder, seed):
    """The seeded random digraphs ``random:N:seed`` (each has a directed spanning tree)."""
    return [builtin_graph(f"random:{N}:{seed}") for N in ladder]


def _toolkit_deviation(graph, L, Lbar, factor):
    """How far ``verify.systems.graph``'s float L and L-bar are from the exact ones (rounded).

    The toolkit sums each row in float, so its entries carry up to about N roundings of
    the row's absolute sum; the bound is ``factor N eps`` times the largest absolute row sum.
    """
    deviation = max(float(np.abs(graph.laplacian() - L).max()),
                    float(np.abs(graph.reduced_laplacian() - Lbar).max()))
    bound = factor * graph.N * EPS * float(np.abs(L).sum(axis=1).max())
    return deviation, bound


def numeric_case(graph, tol, origin, reducer=lx.paper_reduction):
    """Part 3 on one graph: exact similarity and det(L-bar), then the float comparison.

    Parameters
    ----------
    graph : verify.systems.graph.Graph
    tol : verify.core.tolerances.Tolerances
    origin : str
        ``"selection"`` or ``"random ladder"``.
    reducer : callable, optional
        The candidate L-bar from the rows of L (the paper's definition; tests pass wrong
        ones to see them rejected).

    Returns
    -------
    Case
        lhs = the eigenvalue mismatch, rhs = its bound (None when not applicable or when
        the exact part already decided).
    """
    exact = lx.exact_similarity(graph, reducer=reducer)
    extra = {"part": "numerical", "origin": origin, "N": graph.N, "exact": exact.to_dict()}
    case = Case(graph.name, None, None, None, None, Verdict.INCONCLUSIVE, extra=extra)
    if not graph.has_spanning_tree():
        case.verdict = Verdict.NOT_APPLICABLE
        expected = ("as expected, " if exact.det_nonzero is False
                    else "unexpectedly for a graph without one, ")
        extra["reason"] = ("hypothesis cond.spanning_tree fails: " + graph.spanning_tree_reason()
                           + f"; {expected}det(L-bar) {_det_text(exact)}")
        return case
    if not exact.similarity:
        case.verdict = Verdict.VIOLATED
        extra["reason"] = f"exact similarity fails: {exact.failure}"
        return case
    if exact.det_nonzero is not True:
        case.verdict = (Verdict.VIOLATED if exact.det_nonzero is False
                        else Verdict.INCONCLUSIVE)
        extra["reason"] = f"det(L-bar) {_det_text(exact)}: 0 is an eigenvalue of L-bar"
        return case
    _float_part(case, graph, exact, tol)
    return case


@functools.lru_cache(maxsize=None)
def _numeric_memo(graph, tol, origin):
    """:func:`numeric_case` once per process and (graph, tolerances); callers copy it.

    Graphs hash by name, size and exact weights, tolerances are frozen: the case is a pure
    function of the key.
    """
    return numeric_case(graph, tol, origin)


def _det_text(exact):
    """det(L-bar) status in words."""
    if exact.det_nonzero is True:
        return f"!= 0 ({exact.det_proof})"
    if exact.det_nonzero is False:
        return f"= 0 ({exact.det_proof})"
    return f"undecided ({exact.det_proof})"


def _float_part(case, graph, exact, tol):
    """Fill lhs, rhs and the verdict from the floating-point comparison."""
    rows, scale = lx.exact_laplacian(graph)
    L = lf.rounded(rows, scale, graph.N)
    Lbar = lf.rounded(exact.candidate, scale, graph.N - 1)
    spectral = lf.spectral_comparison(L, Lbar, tol.definiteness_factor)
    deviation, dev_bound = _toolkit_deviation(graph, L, Lbar, tol.definiteness_factor)
    case.lhs, case.rhs = spectral.mismatch, spectral.bound
    case.extra.update(spectral=spectral.to_dict(), toolkit_deviation=deviation,
                      toolkit_deviation_bound=dev_bound)
    exact_text = (f"exact: T L T^-1 = [[Lbar, 0], [*, 0]] ({exact.method}), det(L-bar) "
                  f"{_det_text(exact)}")
    if deviation > dev_bound:
        case.verdict = Verdict.INCONCLUSIVE
        case.extra["reason"] = (f"{exact_text}; but verify.systems.graph's L or L-bar departs "
                                f"from the exact one by {deviation:.3g} > {dev_bound:.3g}")
    elif not spectral.within:
        case.verdict = Verdict.INCONCLUSIVE
        case.extra["reason"] = (f"{exact_text}; but the computed spectra differ by "
                                f"{spectral.mismatch:.3g} > bound {spectral.bound:.3g}")
    else:
        case.verdict = Verdict.HOLDS
        case.extra["reason"] = (f"{exact_text}; computed spectra agree to "
                                f"{spectral.mismatch:.3g} <= {spectral.bound:.3g} "
                                f"({spectral.bound_kind['L']}/{spectral.bound_kind['Lbar']})")


def numeric_part(selection_graphs, ladder, seed, tol):
    """Part 3 on the selection's graphs and the random ladder (names deduplicated).

    Returns
    -------
    cases : list of Case
    summary : dict
    """
    start = time.perf_counter()
    cases, seen, timings = [], set(), {}
    tagged = [(g, "selection") for g in selection_graphs]
    tagged += [(g, "random ladder") for g in ladder_graphs(ladder, seed)]
    for graph, origin in tagged:
        if graph.name in seen:
            continue
        seen.add(graph.name)
        begin, hits = time.perf_counter(), _numeric_memo.cache_info().hits
        case = copy.deepcopy(_numeric_memo(graph, tol, origin))
        seconds = time.perf_counter() - begin
        case.extra["reused_in_process"] = _numeric_memo.cache_info().hits > hits
        cases.append(case)
        float_seconds = case.extra.get("spectral", {}).get("seconds", 0.0)
        timings[graph.name] = {"total": round(seconds, TIMING_DIGITS),
                               "exact": round(case.extra["exact"]["seconds"], TIMING_DIGITS),
                               "float": round(float_seconds, TIMING_DIGITS)}
    applicable = [c for c in cases if c.verdict is not Verdict.NOT_APPLICABLE]
    summary = {
        "graphs": len(cases),
        "selection_graphs": sum(c.extra["origin"] == "selection" for c in cases),
        "random_graphs": sum(c.extra["origin"] == "random ladder" for c in cases),
        "not_applicable": len(cases) - len(applicable),
        "exact_holds": sum(c.extra["exact"]["similarity"]
                           and c.extra["exact"]["det_nonzero"] is True for c in applicable),
        "float_within_bound": sum(c.extra.get("spectral", {}).get("within", False)
                                  for c in applicable),
        "largest_N": max((c.extra["N"] for c in cases), default=None),
        "float_method": FLOAT_NOTE, "seconds_by_graph": timings,
        "seconds": time.perf_counter() - start,
    }
    return cases, summary


# ============================================================================ the claims


def spectrum_result(ws, params):
    """Run the three parts and combine them into the Result of ``lemma1.spectrum``."""
    start = time.perf_counter()
    id_cases, id_sum = identity_part(params.identity_min_n, params.identity_max_n,
                                     params.charpoly_max_n)
    id_cases = [general_identity()] + id_cases
    mt_cases, mt_sum = sweep_part(params.sweep_max_n, params.cache_directory)
    nu_cases, nu_sum = numeric_part(ws.graphs, params.random_ladder, params.random_seed,
                                    ws.tol)
    details = {"identity": id_sum, "matrix_tree": mt_sum, "numerical": nu_sum,
               "parameters": _parameters_dict(params),
               "seconds": {"identity": id_sum["seconds"], "matrix_tree": mt_sum["seconds"],
                           "numerical": nu_sum["seconds"],
                           "total": time.perf_counter() - start}}
    result = claims.summarize_cases(
        claims.REGISTRY[SPECTRUM_ID], id_cases + mt_cases + nu_cases, Rigor.SYMBOLIC,
        method=_method_text(), coverage=_coverage_text(params, mt_sum, nu_sum),
        tol=ws.tol, holds_reason=_holds_text(params, mt_sum, nu_sum), details=details)
    result.tolerance.update(eigvec_condition_max=lf.EIGVEC_CONDITION_MAX,
                            bek_factor=lf.BEK_FACTOR, det_primes=list(lx.DET_PRIMES))
    # Every N: the similarity in block form (proved here), and det(L-bar) != 0 with a spanning
    # tree by the directed matrix-tree theorem (cited; checked here on every digraph on
    # 2..4 nodes); on the selection's graphs both are proved exactly.
    result.proof_scope = claims.STATEMENT
    result.details["rests_on_cited"] = (
        "for every N: det(L-bar) = sum_r det L^(r), one positive monomial per directed "
        "spanning tree (directed matrix-tree theorem: Tutte 1948, Chaiken 1982), checked "
        f"exhaustively on the {mt_sum['graphs']:,} digraphs on 2..{params.sweep_max_n} nodes")
    return result


def _parameters_dict(params):
    """The parameters as JSON-ready values."""
    out = asdict(params)
    out["random_ladder"] = list(params.random_ladder)
    if params.cache_directory is not None:
        out["cache_directory"] = str(params.cache_directory)
    return out


def _method_text():
    return ("exact: the similarity T L T^-1 = [[L-bar, 0], [*, 0]] for every N in sympy block "
            "algebra of symbolic size; sympy polynomial identities over ZZ[a_ij] (T L T^-1 block "
            "triangular, "
            "Pi L [I 0]', L [I 0]' Pi, charpoly); integer-polynomial det(L-bar) of every "
            "digraph on <= 4 nodes against brute-force spanning trees, graph.py and an "
            "independent reachability search, and against sympy; per graph, T L T^-1 in "
            "integer arithmetic (python-flint fmpz_mat, weights scaled by a power of two) and "
            "det(L-bar) != 0 modulo a prime. floating point (cross-check only): LAPACK "
            "eigenvalues of L and L-bar matched within a Bauer-Fike / Bhatia-Elsner-Krause "
            "bound")


def _coverage_text(params, mt_sum, nu_sum):
    return (f"every N: the similarity in block form (symbolic) and det(L-bar) != 0 by the "
            f"directed matrix-tree theorem (cited); identity N={params.identity_min_n}.."
            f"{params.identity_max_n} symbolic (charpoly N={params.identity_min_n}.."
            f"{params.charpoly_max_n}); all "
            f"{mt_sum['graphs']:,} labelled digraphs on 2..{params.sweep_max_n} nodes; exact "
            f"similarity on {nu_sum['selection_graphs']} selection graph(s) + "
            f"{nu_sum['random_graphs']} random digraphs up to N={nu_sum['largest_N']}")


def _holds_text(params, mt_sum, nu_sum):
    applicable = nu_sum["graphs"] - nu_sum["not_applicable"]
    skipped = (f" ({nu_sum['not_applicable']} graph(s) without a spanning tree not applicable)"
               if nu_sum["not_applicable"] else "")
    return (f"the similarity proved for every N (block algebra of symbolic size), the identity "
            f"over ZZ[a_ij] for N={params.identity_min_n}..{params.identity_max_n}; "
            f"det(L-bar) > 0 "
            f"exactly on the {mt_sum['with_tree']:,} "
            f"of {mt_sum['graphs']:,} digraphs on 2..{params.sweep_max_n} nodes with a spanning "
            f"tree (0 on the other {mt_sum['without_tree']:,}); exact similarity and "
            f"det(L-bar) != 0 on all {applicable} applicable graph(s){skipped}, float spectra "
            "within their bounds")


#: ``lemma1.spectrum`` results per workspace and parameters, so that a second call (e.g.
#: ``lemma1`` checked outside a run) reads the same Result instead of recomputing it.
_RESULTS = weakref.WeakKeyDictionary()


@claims.claim(SPECTRUM_ID, ref=REF, statement=SPECTRUM_STATEMENT, uses=SPECTRUM_USES)
def lemma1_spectrum(ws):
    """The check of ``lemma1.spectrum`` with the module's parameters (memoized per ws)."""
    params = default_parameters()
    memo = _RESULTS.setdefault(ws, {})
    if params not in memo:
        memo[params] = spectrum_result(ws, params)
    return memo[params]


@claims.claim(STATEMENT_ID, ref=REF,
              statement="Lemma 1 (LbarL) holds: every step of its proof holds.",
              uses=(SPECTRUM_ID,))
def lemma1_statement(ws):
    """Statement level: holds only when ``lemma1.spectrum`` holds, else copies its verdict.

    The step's Result is the one the run recorded (``ws.results``, after the run's gating on
    what the step uses) when there is one, else the memoized check.
    """
    recorded = getattr(ws, "results", None) or {}
    step = recorded.get(SPECTRUM_ID) or lemma1_spectrum(ws)
    if step.verdict is Verdict.HOLDS:
        reason = f"its step {SPECTRUM_ID} holds: {step.reason}"
    else:
        reason = f"{SPECTRUM_ID} is {step.verdict.value}, so is the lemma: {step.reason}"
    case = Case(None, None, None, None, None, step.verdict,
                extra={"step": SPECTRUM_ID, "reason": step.reason})
    return claims.Result(claims.REGISTRY[STATEMENT_ID], step.verdict, step.rigor, reason,
                         coverage=step.coverage,
                         method=f"statement level: holds only when {SPECTRUM_ID} holds",
                         margin=step.margin, tolerance=dict(step.tolerance), cases=[case],
                         witness=step.witness, proof_scope=step.proof_scope,
                         details={"steps": {SPECTRUM_ID: step.verdict.value}})
