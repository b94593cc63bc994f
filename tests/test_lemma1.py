"""Tests of Lemma 1 (LbarL): verify.numerics.laplacian_exact and the claims
lemma1.*.

Small parameters throughout (identity N <= 4, sweep N <= 3 plus a sample of N = 4, graphs up
to N = 100); the default parameters of ``verify run`` are exercised by the command itself.
"""

import json
from fractions import Fraction

import flint
import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from networkx.algorithms.tree.branchings import ArborescenceIterator

from proofs import lemma1
from verify import claims
from verify.numerics import laplacian_exact as lx
from verify.numerics import laplacian_float as lf
from verify.numerics import laplacian_cache as lc
from verify.numerics import laplacian_sweep as ls
from verify.claims import Verdict
from verify.systems.graph import Graph
from verify.systems.graph_families import builtin_graph
from verify.systems.model import builtin_model
from verify.core.tolerances import DEFAULT
from verify.claims.workspace import Selection, Workspace, default_cases

#: Labelled digraphs on N nodes with a directed spanning tree (a "source"), OEIS A003028.
DIGRAPHS_WITH_SOURCE = {2: 3, 3: 51, 4: 3614}
SMALL_IDENTITY_N = (2, 3, 4)
SAMPLE_N4 = 150
SAMPLE_SEED = 7
SMALL_LADDER = (10, 50, 100)
LADDER_SEED = 1
TWO_SOURCES = Graph.from_edges(4, [(3, 1), (4, 2)], name="two-sources")


# ----------------------------------------------------------------------------- reducers


def first_row_reduction(rows, n):
    """A wrong L-bar: l_ij - l_1j instead of l_ij - l_Nj."""
    return [{j: v for j in range(n)
             if (v := rows[i].get(j, 0) - rows[0].get(j, 0)) != 0} for i in range(n)]


def grounded_reduction(rows, n):
    """A wrong L-bar: the -l_Nj term dropped (the grounded Laplacian L11)."""
    return [{j: v for j, v in rows[i].items() if j < n} for i in range(n)]


WRONG_REDUCERS = [first_row_reduction, grounded_reduction]


def networkx_arborescences(flow):
    """Number of spanning arborescences by networkx (it raises when there is none)."""
    try:
        return sum(1 for _ in ArborescenceIterator(flow))
    except nx.NetworkXException:
        return 0


def present_edges(graph):
    """0-based (i, j) pairs with a_ij > 0."""
    return [(i - 1, j - 1) for i, j, _ in graph.edges()]


# ----------------------------------------------------------------------------- part 1


@pytest.mark.parametrize("N", SMALL_IDENTITY_N)
def test_identity_holds_symbolically(N):
    check = lx.identity_check(N, charpoly=True)
    assert check.similarity and check.inverse and check.bottom_left and check.maps
    assert check.charpoly is True and check.holds
    assert check.generators == N * (N - 1)


@pytest.mark.parametrize("reducer", WRONG_REDUCERS)
@pytest.mark.parametrize("N", SMALL_IDENTITY_N)
def test_identity_rejects_a_wrong_lbar(N, reducer):
    check = lx.identity_check(N, charpoly=True, reducer=reducer)
    assert not check.similarity and not check.maps and check.charpoly is False
    assert not check.holds
    assert check.inverse and check.bottom_left  # these do not involve the candidate


# ----------------------------------------------------------------------------- part 2


@pytest.mark.parametrize("N", [2, 3])
def test_full_sweep_counts(N):
    record = ls.sweep_digraphs(N)
    total = 1 << (N * (N - 1))
    assert record["complete"] and record["graphs"] == total
    assert record["with_tree"] == DIGRAPHS_WITH_SOURCE[N]
    assert record["without_tree"] == total - DIGRAPHS_WITH_SOURCE[N]
    for key in ("agree", "graph_py_agrees_reach", "trees_match", "sympy_match"):
        assert record[key] == total, key
    assert record["det_zero_without_tree"] == record["without_tree"]
    assert record["tree_det_zero"] == record["tree_det_not_positive"] == 0
    # Each of the N^(N-1) rooted trees of the complete digraph (Cayley) lies in every
    # digraph that contains its N - 1 edges: 2^(N(N-1) - (N-1)) of them.
    assert record["trees_total"] == N ** (N - 1) * 2 ** (N * (N - 1) - (N - 1))
    assert record["disagreements"] == []


def test_sampled_sweep_of_four_nodes():
    record = ls.sweep_digraphs(4, sample=SAMPLE_N4, seed=SAMPLE_SEED)
    assert not record["complete"]
    assert SAMPLE_N4 <= record["graphs"] <= SAMPLE_N4 + 2
    assert record["agree"] == record["trees_match"] == record["sympy_match"] == record["graphs"]
    assert record["tree_det_zero"] == 0 and record["disagreements"] == []


def test_det_of_paper_graph_by_hand():
    # paper-N3: a21 = a32 = 1; Lbar = [[0, a32], [-a21, a21 + a32]], det = a21 a32.
    graph = builtin_graph("paper-N3")
    pairs = ls._pairs(3)
    det = ls.lbar_det_poly(3, present_edges(graph))
    assert det == {tuple(sorted((pairs.index((1, 0)), pairs.index((2, 1))))): 1}


def test_tree_orientation_star_and_path():
    # star:4 (everybody hears node 1) has exactly one spanning tree: root 1, all edges 1 -> i.
    pairs = ls._pairs(4)
    star = ls.spanning_trees(4, present_edges(builtin_graph("star:4")))
    assert star == {tuple(sorted(pairs.index((i, 0)) for i in (1, 2, 3)))}
    ring = ls.spanning_trees(4, present_edges(builtin_graph("ring:4")))
    assert len(ring) == 4  # one per root: drop the edge into the root


@pytest.mark.parametrize("mask", [0, 1, 77, 1234, 2047, 3000, 4095])
def test_trees_against_networkx_arborescences(mask):
    """Third way of counting trees: networkx on the information-flow digraph (j -> i)."""
    pairs = ls._pairs(4)
    present = [p for k, p in enumerate(pairs) if mask >> k & 1]
    flow = nx.DiGraph([(j, i) for i, j in present])
    flow.add_nodes_from(range(4))
    count = networkx_arborescences(flow)
    assert count == len(ls.spanning_trees(4, present)) == len(ls.lbar_det_poly(4, present))
    assert ls.reaches_all(4, present) == (count > 0)


@pytest.mark.parametrize("spec", ["random:4:3", "complete:4", "ring:4"])
def test_det_poly_evaluates_to_the_exact_determinant(spec):
    """det(L-bar) two ways: the polynomial at the weights vs flint's integer determinant."""
    graph = builtin_graph(spec)
    pairs = ls._pairs(graph.N)
    weights = {pairs.index((i - 1, j - 1)): Fraction(w) for i, j, w in graph.edges()}
    det = ls.lbar_det_poly(graph.N, present_edges(graph))
    value = sum(c * np.prod([weights[k] for k in mono], dtype=object)
                for mono, c in det.items())
    rows, scale = lx.exact_laplacian(graph)
    exact = flint.fmpz_mat(lx._dense(lx.paper_reduction(rows, graph.N - 1), graph.N - 1)).det()
    assert Fraction(int(exact), scale ** (graph.N - 1)) == value > 0


# ----------------------------------------------------------------------------- negative (i)


@pytest.mark.parametrize("graph", [builtin_graph("nospan:5:1"), TWO_SOURCES],
                         ids=["nospan:5:1", "two-sources"])
def test_without_spanning_tree_zero_is_an_eigenvalue_of_lbar(graph):
    assert not graph.has_spanning_tree()
    assert ls.lbar_det_poly(graph.N, present_edges(graph)) == {}
    check = lx.exact_similarity(graph)
    assert check.similarity  # the identity holds regardless ...
    assert check.det_nonzero is False  # ... but det(L-bar) = 0 exactly
    rows, scale = lx.exact_laplacian(graph)
    L = lf.rounded(rows, scale, graph.N)
    Lbar = lf.rounded(check.candidate, scale, graph.N - 1)
    spectral = lf.spectral_comparison(L, Lbar, DEFAULT.definiteness_factor)
    assert spectral.smallest_lbar_eig <= spectral.bound_Lbar  # 0 in spec(L-bar), in float
    case = lemma1.numeric_case(graph, DEFAULT, "selection")
    assert case.verdict is Verdict.NOT_APPLICABLE
    assert graph.spanning_tree_reason() in case.extra["reason"]
    assert "cond.spanning_tree" in case.extra["reason"]


# ----------------------------------------------------------------------------- negative (ii)


@pytest.mark.parametrize("reducer", WRONG_REDUCERS)
@pytest.mark.parametrize("spec", ["paper-N20", "random:30:1"])
def test_wrong_lbar_is_detected_exactly(spec, reducer):
    graph = builtin_graph(spec)
    for dense_max in (lx.EXACT_DENSE_MAX_N, 2):  # dense products and the blockwise form
        check = lx.exact_similarity(graph, reducer=reducer, dense_max_n=dense_max)
        assert not check.similarity and "top-left" in check.failure
    case = lemma1.numeric_case(graph, DEFAULT, "selection", reducer=reducer)
    assert case.verdict is Verdict.VIOLATED


@pytest.mark.parametrize("reducer", WRONG_REDUCERS)
def test_wrong_lbar_is_detected_in_float(reducer):
    """On a diagonalizable L the float bound is tight enough to see a wrong L-bar.

    (On paper-N20, whose L has long Jordan chains, the worst-case bound is of the size of
    ||L||: the float comparison there cannot tell, and only the exact check decides.)
    """
    graph = builtin_graph("random:30:1")
    rows, scale = lx.exact_laplacian(graph)
    L = lf.rounded(rows, scale, graph.N)
    wrong = lf.rounded(reducer(rows, graph.N - 1), scale, graph.N - 1)
    spectral = lf.spectral_comparison(L, wrong, DEFAULT.definiteness_factor)
    assert not spectral.within


def test_dense_and_blockwise_agree_on_the_right_lbar():
    graph = builtin_graph("random:60:3")
    dense = lx.exact_similarity(graph)
    blockwise = lx.exact_similarity(graph, dense_max_n=2)
    assert (dense.method, blockwise.method) == ("dense fmpz_mat", "blockwise")
    assert dense.similarity and blockwise.similarity
    assert dense.det_nonzero is blockwise.det_nonzero is True


def test_det_primes_are_prime():
    assert all(flint.fmpz(p).is_prime() for p in lx.DET_PRIMES)


# ----------------------------------------------------------------------------- part 3


def test_numeric_part_up_to_one_hundred():
    graphs = [builtin_graph("paper-N3"), builtin_graph("paper-N20"), builtin_graph("path:12")]
    cases, summary = lemma1.numeric_part(graphs, SMALL_LADDER, LADDER_SEED, DEFAULT)
    assert [c.verdict for c in cases] == [Verdict.HOLDS] * (len(graphs) + len(SMALL_LADDER))
    assert all(c.lhs <= c.rhs for c in cases)
    assert summary["exact_holds"] == summary["float_within_bound"] == len(cases)
    assert summary["largest_N"] == max(SMALL_LADDER)
    kinds = {c.graph: c.extra["spectral"]["bound_kind"]["Lbar"] for c in cases}
    assert kinds["path:12"] == "bhatia-elsner-krause"  # one Jordan block: kappa(V) huge
    assert kinds[f"random:{SMALL_LADDER[-1]}:{LADDER_SEED}"] == "bauer-fike"


def test_exact_lbar_equals_the_toolkit_lbar_on_integer_weights():
    graph = builtin_graph("paper-N20")
    rows, scale = lx.exact_laplacian(graph)
    assert scale == 1
    exact = lf.rounded(lx.paper_reduction(rows, graph.N - 1), scale, graph.N - 1)
    assert np.array_equal(exact, graph.reduced_laplacian())


def test_float_comparison_matches_exact_eigenvalues_of_a_jordan_block():
    """path:N: L-bar is one Jordan block at 1, the float eigenvalues scatter like eps^(1/n)."""
    graph = builtin_graph("path:8")
    rows, scale = lx.exact_laplacian(graph)
    Lbar = lf.rounded(lx.paper_reduction(rows, graph.N - 1), scale, graph.N - 1)
    values, vectors = np.linalg.eig(Lbar)
    bound, kind, _, _ = lf.eigenvalue_bound(Lbar, values, vectors, DEFAULT.definiteness_factor)
    assert kind == "bhatia-elsner-krause"
    assert np.abs(values - 1.0).max() <= bound  # the exact spectrum is {1} (n times)


@settings(max_examples=40, deadline=None)
@given(st.integers(2, 6).flatmap(lambda N: st.tuples(
    st.just(N), st.lists(st.tuples(st.integers(1, N), st.integers(1, N),
                                   st.floats(0.1, 10.0)), max_size=3 * N))))
def test_exact_check_on_random_weighted_digraphs(data):
    N, raw = data
    edges = {(i, j): w for i, j, w in raw if i != j}
    graph = Graph.from_edges(N, [(i, j, w) for (i, j), w in edges.items()], name="hyp")
    check = lx.exact_similarity(graph)
    assert check.similarity
    assert check.det_nonzero is graph.has_spanning_tree()


# ----------------------------------------------------------------------------- the cache


def test_cache_hit_and_corrupt_file(tmp_path):
    first, info = lc.sweep_cached(3, tmp_path)
    assert info["hit"] == {2: False, 3: False}
    path = tmp_path / info["path"].rsplit("/", 1)[-1]
    assert path.exists()
    again, info = lc.sweep_cached(3, tmp_path)
    assert info["hit"] == {2: True, 3: True} and again == first
    path.write_text("{not json", encoding="utf-8")
    redone, info = lc.sweep_cached(3, tmp_path)
    assert info["hit"] == {2: False, 3: False} and "ignored" in info["note"]
    assert [r["with_tree"] for r in redone] == [r["with_tree"] for r in first]
    data = json.loads(path.read_text(encoding="utf-8"))  # rewritten, valid again
    data["sweeps"]["3"]["graphs"] = 65  # a tampered record is not trusted
    path.write_text(json.dumps(data), encoding="utf-8")
    _, info = lc.sweep_cached(3, tmp_path)
    assert info["hit"] == {2: True, 3: False} and "N=3" in info["note"]


def test_cache_dir_follows_xdg(monkeypatch, tmp_path):
    monkeypatch.setenv(lc.CACHE_ENV, str(tmp_path))
    assert lc.cache_dir() == tmp_path / lc.CACHE_SUBDIR


# ----------------------------------------------------------------------------- end to end


@pytest.fixture
def small_run(monkeypatch, tmp_path):
    """Module constants shrunk for speed, the cache in a temporary folder."""
    for name, value in {"IDENTITY_MAX_N": 4, "CHARPOLY_MAX_N": 4, "SWEEP_MAX_N": 3,
                        "RANDOM_LADDER": (10,), "CACHE_DIRECTORY": tmp_path}.items():
        monkeypatch.setattr(lemma1, name, value)
    graphs = [builtin_graph("paper-N3"), builtin_graph("paper-N20")]
    selection = Selection(builtin_model("paper"), graphs, default_cases([4.0], 0.0004))
    return Workspace(selection)


def test_claims_hold_end_to_end_on_the_paper_graphs(small_run):
    results = {r.claim.id: r for r in claims.run_claims(claims.select(["lemma1*"]), small_run)}
    spectrum, statement = results[lemma1.SPECTRUM_ID], results[lemma1.STATEMENT_ID]
    assert spectrum.verdict is Verdict.HOLDS, spectrum.reason
    assert statement.verdict is Verdict.HOLDS and lemma1.SPECTRUM_ID in statement.reason
    assert spectrum.rigor is claims.Rigor.SYMBOLIC
    details = spectrum.details
    assert details["matrix_tree"]["graphs"] == 4 + 64
    assert details["matrix_tree"]["agree"] == 4 + 64
    assert details["matrix_tree"]["negative_control"]["det_zero"] == 1 + 13
    assert details["numerical"]["selection_graphs"] == 2
    assert details["numerical"]["random_graphs"] == 1
    assert "proves little" in details["identity"]["note"]
    assert "all 68 labelled digraphs" in spectrum.coverage
    assert 0 < spectrum.margin <= 1
    json.dumps(spectrum.to_dict())
    json.dumps(statement.to_dict())


def test_spectrum_result_is_shared_and_the_cache_is_hit(small_run):
    first = lemma1.lemma1_spectrum(small_run)
    assert lemma1.lemma1_spectrum(small_run) is first  # memoized per workspace
    other = lemma1.lemma1_spectrum(Workspace(small_run.selection))
    assert all(other.details["matrix_tree"]["cache"]["hit"].values())
    identity = other.details["identity"]
    assert identity["reused_in_process"] == identity["checked"]  # proved once per process
    assert all(c.extra["reused_in_process"] for c in other.cases if c.extra.get("origin"))


def test_statement_copies_a_failing_step(small_run, monkeypatch):
    def failing(ws, params):
        return claims.Result(claims.REGISTRY[lemma1.SPECTRUM_ID], Verdict.VIOLATED,
                             claims.Rigor.SYMBOLIC, "a planted failure")

    monkeypatch.setattr(lemma1, "spectrum_result", failing)
    statement = lemma1.lemma1_statement(small_run)
    assert statement.verdict is Verdict.VIOLATED
    assert lemma1.SPECTRUM_ID in statement.reason and "a planted failure" in statement.reason


def test_selection_graph_without_tree_is_not_applicable(small_run):
    small_run.selection.graphs.append(builtin_graph("nospan:6:2"))
    result = lemma1.lemma1_spectrum(small_run)
    assert result.verdict is Verdict.HOLDS
    case = next(c for c in result.cases if c.graph == "nospan:6:2")
    assert case.verdict is Verdict.NOT_APPLICABLE
    assert result.details["numerical"]["not_applicable"] == 1


def test_statement_follows_the_gated_step_in_a_run(small_run):
    """A failing hypothesis claim gates lemma1.spectrum; lemma1 copies the gated verdict."""
    fake = claims.Claim("cond.spanning_tree", "planted", "planted", (), None)
    object.__setattr__(fake, "check", lambda ws: claims.Result(
        fake, Verdict.INCONCLUSIVE, claims.Rigor.NUMERICAL, "planted"))
    order = [fake, claims.REGISTRY[lemma1.SPECTRUM_ID], claims.REGISTRY[lemma1.STATEMENT_ID]]
    results = {r.claim.id: r for r in claims.run_claims(order, small_run)}
    assert results[lemma1.SPECTRUM_ID].verdict is Verdict.INCONCLUSIVE
    statement = results[lemma1.STATEMENT_ID]
    assert statement.verdict is Verdict.INCONCLUSIVE
    assert lemma1.SPECTRUM_ID in statement.reason
