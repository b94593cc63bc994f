"""Tests of verify.systems.graph: matrices, spanning trees, built-ins, loaders, bad input."""

import json
import math
import re
import tempfile
import time
from pathlib import Path

import networkx as nx
import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linear_sum_assignment

from verify.core.errors import InputError
from verify.systems.graph_families import BUILTIN_GRAPH_NAMES, builtin_graph
from verify.systems.graph import Graph
from verify.systems.graph_io import load_graph

SMALL = ["paper-N3", "paper-N20", "path:4", "ring:5", "star:4", "complete:4", "random:7:3",
         "nospan:6:1", "random:2:0", "nospan:2:0"]


def toml_text(d):
    """Write to_dict() output as TOML (the standard library reads TOML, never writes it)."""
    edges = ", ".join("[" + ", ".join(repr(x) for x in e) + "]" for e in d["edges"])
    return f'name = {json.dumps(d["name"])}\nN = {d["N"]}\nedges = [{edges}]\n'


def raises_input(fn, *args, field=None, match=None):
    """Assert fn(*args) raises InputError; check the field (prefix) and message text."""
    with pytest.raises(InputError) as info:
        fn(*args)
    if field is not None:
        assert info.value.field.startswith(field), str(info.value)
    if match is not None:
        assert match in str(info.value), str(info.value)
    assert "\n" not in str(info.value)
    return info.value


# ----------------------------------------------------------------------------- matrices


@pytest.mark.parametrize("spec", SMALL)
def test_laplacian_rows_sum_to_zero(spec):
    g = builtin_graph(spec)
    L = g.laplacian()
    assert np.allclose(L.sum(axis=1), 0, atol=1e-12)
    assert np.allclose(L, np.diag(g.adjacency().sum(axis=1)) - g.adjacency())
    assert np.allclose(g.laplacian(sparse=True).toarray(), L)


@pytest.mark.parametrize("spec", SMALL)
def test_reduced_laplacian_definition_and_identities(spec):
    g = builtin_graph(spec)
    L, Lbar, Pi, N = g.laplacian(), g.reduced_laplacian(), g.pi(), g.N
    loop = np.zeros((N - 1, N - 1))
    for i in range(N - 1):
        for j in range(N - 1):
            loop[i, j] = L[i, j] - L[N - 1, j]
    assert Lbar.shape == (N - 1, N - 1)
    assert np.array_equal(Lbar, loop)
    assert Pi.shape == (N - 1, N)
    assert np.array_equal(Pi, np.hstack([np.eye(N - 1), -np.ones((N - 1, 1))]))
    embed = np.vstack([np.eye(N - 1), np.zeros((1, N - 1))])
    assert np.allclose(Lbar, Pi @ L @ embed)
    assert np.allclose(Pi @ L, Lbar @ Pi)
    assert np.allclose(g.reduced_laplacian(sparse=True).toarray(), Lbar)
    assert np.array_equal(g.pi(sparse=True).toarray(), Pi)


def assert_same_multiset(a, b, tol):
    """Eigenvalue multisets equal up to tol, matched optimally (complex safe)."""
    assert len(a) == len(b)
    rows, cols = linear_sum_assignment(np.abs(a[:, None] - b[None, :]))
    assert np.max(np.abs(a[rows] - b[cols])) < tol


@pytest.mark.parametrize("spec", ["ring:5", "star:4", "complete:5", "random:6:2",
                                  "random:9:5", "paper-N3", "nospan:5:3"])
def test_spectrum_of_reduced_laplacian(spec):
    g = builtin_graph(spec)
    eig_L = np.linalg.eigvals(g.laplacian())
    eig_Lbar = np.linalg.eigvals(g.reduced_laplacian())
    assert_same_multiset(eig_L, np.r_[0.0, eig_Lbar], tol=1e-6)
    if g.has_spanning_tree():  # then 0 is simple and Lbar holds the nonzero eigenvalues
        nonzero = eig_L[np.argsort(np.abs(eig_L))[1:]]
        assert np.min(np.abs(eig_Lbar)) > 1e-6
        assert_same_multiset(nonzero, eig_Lbar, tol=1e-6)


def test_edges_sorted_and_weights():
    g = Graph.from_edges(4, [(3, 1, 2.5), (2, 1), (4, 3, 0), (1, 4, 1)])
    assert g.edges() == [(1, 4, 1.0), (2, 1, 1.0), (3, 1, 2.5)]
    assert g.num_edges == 3 and g.N == 4
    A = g.adjacency()
    assert A[2, 0] == 2.5 and A[3, 2] == 0 and A[1, 0] == 1
    assert sp.issparse(g.adjacency(sparse=True))
    assert g == Graph.from_adjacency(A, name="custom")
    assert hash(g) == hash(Graph.from_adjacency(A))
    assert repr(g) == "Graph('custom', N=4, edges=3)"


def test_graph_is_immutable():
    g = builtin_graph("path:3")
    with pytest.raises(AttributeError):
        g.name = "x"
    with pytest.raises(ValueError):
        g.weights.data[0] = 5.0
    A = g.adjacency(sparse=True)
    A.data[0] = 7.0  # a copy
    assert g.edges()[0][2] == 1.0


# ----------------------------------------------------------------------------- spanning tree


@pytest.mark.parametrize("spec, roots", [
    ("path:5", [1]), ("ring:4", [1, 2, 3, 4]), ("star:6", [1]),
    ("complete:3", [1, 2, 3]), ("paper-N3", [1]), ("paper-N20", [1, 2, 3, 4, 5, 6]),
])
def test_spanning_tree_and_roots(spec, roots):
    g = builtin_graph(spec)
    assert g.has_spanning_tree()
    assert g.roots() == roots
    assert g.unreached_nodes() == []
    assert "has a directed spanning tree" in g.spanning_tree_reason()


def test_paper_graphs():
    n3 = builtin_graph("paper-N3")
    assert n3.edges() == [(2, 1, 1.0), (3, 2, 1.0)]
    n20 = builtin_graph("paper-N20")
    assert n20.N == 20 and n20.num_edges == 22
    A = n20.adjacency()
    for i, j in [(1, 6), (13, 20), (15, 6), (20, 18), (10, 9)]:
        assert A[i - 1, j - 1] == 1
    assert set(np.unique(A)) == {0.0, 1.0}


def test_two_sources():
    g = Graph.from_edges(4, [(2, 1), (4, 3)])  # 1 -> 2, 3 -> 4
    assert not g.has_spanning_tree()
    assert g.roots() == []
    assert g.source_components() == [[1], [3]]
    assert g.unreached_nodes() == [3, 4]
    reason = g.spanning_tree_reason()
    assert "2 source components {1} and {3}" in reason
    assert "nodes {3,4} are not reached from root 1" in reason


def test_one_node_unreachable():
    g = Graph.from_edges(4, [(2, 1), (3, 2), (4, 3), (3, 4)])
    assert g.has_spanning_tree() and g.roots() == [1]  # 1 -> 2 -> 3 <-> 4
    g = Graph.from_edges(4, [(2, 1), (3, 2), (1, 3)])  # node 4 isolated
    assert not g.has_spanning_tree()
    assert g.source_components() == [[1, 2, 3], [4]]
    assert g.unreached_nodes() == [4]
    assert "nodes {4} are not reached from root 1" in g.spanning_tree_reason()


def test_reaching_follows_j_to_i():
    # a_12 = 1: agent 1 hears 2, so 2 reaches 1 and 2 is the root.
    g = Graph.from_edges(2, [(1, 2)])
    assert g.roots() == [2]
    assert Graph.from_edges(3, [(1, 3), (2, 3)]).roots() == [3]


def test_no_edges():
    g = Graph.from_edges(3, [])
    assert not g.has_spanning_tree() and g.num_edges == 0
    assert g.source_components() == [[1], [2], [3]]
    assert "3 source components {1}, {2} and {3}" in g.spanning_tree_reason()


# ----------------------------------------------------------------------------- built-ins


def test_family_shapes():
    assert builtin_graph("path:4").edges() == [(2, 1, 1.0), (3, 2, 1.0), (4, 3, 1.0)]
    assert builtin_graph("ring:3").edges() == [(1, 3, 1.0), (2, 1, 1.0), (3, 2, 1.0)]
    assert builtin_graph("ring:2").edges() == [(1, 2, 1.0), (2, 1, 1.0)]
    assert builtin_graph("star:3").edges() == [(2, 1, 1.0), (3, 1, 1.0)]
    assert builtin_graph("complete:3").num_edges == 6
    assert np.array_equal(builtin_graph("complete:4").adjacency(), 1 - np.eye(4))
    assert builtin_graph("path:5").name == "path:5"
    assert len(BUILTIN_GRAPH_NAMES) == 8


def test_random_deterministic_and_weights():
    a, b = builtin_graph("random:30:7"), builtin_graph("random:30:7")
    assert a.edges() == b.edges() and a == b
    assert a.edges() != builtin_graph("random:30:8").edges()
    weights = np.array([w for _, _, w in a.edges()])
    assert weights.min() >= 0.5 and weights.max() <= 2.0
    n = builtin_graph("nospan:30:7")
    assert n.edges() == builtin_graph("nospan:30:7").edges()


def test_random_has_spanning_tree_nospan_has_none():
    for N in range(2, 41):
        for seed in range(21):
            assert builtin_graph(f"random:{N}:{seed}").has_spanning_tree(), (N, seed)
            g = builtin_graph(f"nospan:{N}:{seed}")
            assert not g.has_spanning_tree(), (N, seed)
            assert g.unreached_nodes() and len(g.source_components()) >= 2


def test_large_random_graph():
    start = time.perf_counter()
    g = builtin_graph("random:5000:1")
    Lbar = g.reduced_laplacian(sparse=True)
    assert g.has_spanning_tree()
    assert time.perf_counter() - start < 2.0
    assert sp.issparse(Lbar) and Lbar.shape == (4999, 4999)
    assert Lbar.nnz < 200_000 and g.num_edges < 40_000
    x = np.random.default_rng(0).standard_normal(5000)
    lhs = g.pi(sparse=True) @ (g.laplacian(sparse=True) @ x)
    assert np.allclose(lhs, Lbar @ (g.pi(sparse=True) @ x))


# ----------------------------------------------------------------------------- loaders


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize("spec", ["paper-N20", "random:12:4", "nospan:8:2"])
def test_json_and_toml_round_trip(tmp_path, spec):
    g = builtin_graph(spec)
    d = g.to_dict()
    assert json.loads(json.dumps(d)) == d
    for suffix, text in [(".json", json.dumps(d)), (".toml", toml_text(d))]:
        loaded = load_graph(write(tmp_path, "g" + suffix, text))
        assert loaded.edges() == g.edges() and loaded.N == g.N and loaded.name == spec
    assert Graph.from_dict(d) == g


def test_name_defaults_to_file_stem(tmp_path):
    g = load_graph(write(tmp_path, "mine.toml", "N = 3\nedges = [[2, 1], [3, 2, 0.5]]\n"))
    assert g.name == "mine" and g.edges() == [(2, 1, 1.0), (3, 2, 0.5)]
    assert load_graph(Path(tmp_path / "mine.toml")) == g


def test_adjacency_form(tmp_path):
    adjacency = [[0, 0, 0], [1, 0, 0], [0, 2.5, 0]]
    g = load_graph(write(tmp_path, "a.json", json.dumps({"adjacency": adjacency})))
    assert g.edges() == [(2, 1, 1.0), (3, 2, 2.5)]
    t = load_graph(write(tmp_path, "a.toml", f"name = 'x'\nN = 3\nadjacency = {adjacency}\n"))
    assert t.edges() == g.edges() and t.name == "x"
    assert Graph.from_dict({"adjacency": adjacency}, name="y").name == "y"
    assert Graph.from_adjacency(sp.csr_matrix(np.array(adjacency))).edges() == g.edges()


def test_csv_variants(tmp_path):
    expect = [(2, 1, 1.0), (3, 2, 0.5), (4, 3, 1.0)]
    plain = load_graph(write(tmp_path, "p.csv", "2,1\n3,2,0.5\n4,3\n"))
    assert plain.edges() == expect and plain.N == 4 and plain.name == "p"
    text = "# a comment\ni,j,weight\n\n2,1,1\n# another\n3, 2, 0.5\n4,3,1\n"
    assert load_graph(write(tmp_path, "h.csv", text)).edges() == expect
    sized = load_graph(write(tmp_path, "n.csv", "# N = 7\n2,1\n3,2,0.5\n4,3\n"))
    assert sized.N == 7 and sized.edges() == expect
    assert load_graph(write(tmp_path, "e.csv", "# N = 3\n")).num_edges == 0
    g = builtin_graph("random:9:2")
    lines = [f"# N = {g.N}", "i,j,weight"] + [f"{i},{j},{w!r}" for i, j, w in g.edges()]
    assert load_graph(write(tmp_path, "r.csv", "\n".join(lines))).edges() == g.edges()


def test_load_graph_builtin_names():
    assert load_graph("paper-N3") == builtin_graph("paper-N3")
    assert load_graph("random:6:1") == builtin_graph("random:6:1")


def test_networkx_round_trip():
    g = builtin_graph("random:10:3")
    G = g.to_networkx()
    assert isinstance(G, nx.DiGraph) and set(G.nodes) == set(range(1, 11))
    for i, j, w in g.edges():
        assert G.edges[j, i]["weight"] == w  # DiGraph edge (j, i) <-> a_ij
    back = Graph.from_networkx(G)
    assert back.edges() == g.edges() and back.name == g.name


def test_networkx_labels():
    G = nx.DiGraph()
    G.add_edge("b", "a", weight=2.0)  # a hears b: a_{a b}
    G.add_edge("a", "c")
    g = Graph.from_networkx(G, name="letters")
    assert g.labels == ("a", "b", "c") and g.name == "letters"
    assert g.edges() == [(1, 2, 2.0), (3, 1, 1.0)]
    assert g.roots() == [2]
    H = g.to_networkx()
    assert set(H.edges) == set(G.edges) and H.edges["b", "a"]["weight"] == 2.0
    mixed = nx.DiGraph([(1, "x"), ("x", (2, 3))])  # unsortable: insertion order
    m = Graph.from_networkx(mixed)
    assert m.labels == (1, "x", (2, 3)) and m.edges() == [(2, 1, 1.0), (3, 2, 1.0)]
    assert Graph.from_networkx(nx.Graph([(1, 2)])).edges() == [(1, 2, 1.0), (2, 1, 1.0)]
    assert Graph.from_networkx(G, weight=None).edges()[0] == (1, 2, 1.0)


# ----------------------------------------------------------------------------- bad input


@pytest.mark.parametrize("edge, text", [
    ((1, 2, -1.0), "finite real number >= 0"),
    ((1, 2, math.nan), "got nan"),
    ((1, 2, math.inf), "got inf"),
    ((1, 2, "1"), "got '1'"),
    ((1, 2, True), "got True"),
    ((True, 2), "integer node ids in 1..3"),
    ((1.0, 2), "integer node ids"),
    ((2, 2), "no self-loops"),
    ((0, 2), "in 1..3, got (0, 2)"),
    ((1, 4), "in 1..3, got (1, 4)"),
    ((1,), "[i, j] or [i, j, weight]"),
    ((1, 2, 3, 4), "[i, j] or [i, j, weight]"),
    ("12", "[i, j] or [i, j, weight]"),
])
def test_bad_edges(edge, text):
    raises_input(Graph.from_edges, 3, [(3, 1), edge], field="edges[1]", match=text)


def test_duplicate_edge_and_edges_type():
    raises_input(Graph.from_edges, 3, [(2, 1), (3, 2), (2, 1, 4.0)], field="edges[2]",
                 match="at most once")
    raises_input(Graph.from_edges, 3, 5, field="edges")
    raises_input(Graph.from_edges, 3, {"a": 1}, field="edges")


@pytest.mark.parametrize("N", [1, 0, -3, 2.5, 3.0, "3", True, None, 10**9])
def test_bad_N(N):
    raises_input(Graph.from_edges, N, [], field="N", match="integer")


@pytest.mark.parametrize("matrix, text", [
    ([[0, 1], [1, 0], [0, 0]], "square"),
    ([[0, 1, 0], [1, 0]], "square"),
    (np.zeros((2, 3)), "square"),
    (np.zeros(4), "square"),
    ([[0]], "square"),
    ([[0, 1], [1, 2]], "zero diagonal (a_ii = 0), got 2.0 at row 2, column 2"),
    (np.array([[0, 1.0], [-1, 0]]), "row 2, column 1"),
    ([[0, math.nan], [1, 0]], "row 1, column 2"),
    ([[0, "x"], [1, 0]], "row 1, column 2"),
    ([[0, True], [1, 0]], "row 1, column 2"),
    (np.zeros((2, 2), dtype=bool), "dtype bool"),
    (sp.csr_matrix(np.array([[1.0, 0], [0, 0]])), "zero diagonal"),
    (sp.csr_matrix(np.array([[0, 0], [-2.0, 0]])), "row 2, column 1"),
    ("adj", "square"),
])
def test_bad_adjacency(matrix, text):
    raises_input(Graph.from_adjacency, matrix, field="adjacency", match=text)


@pytest.mark.parametrize("data, field", [
    ([1, 2], "graph"),
    ({"N": 3}, "edges"),
    ({"edges": []}, "N"),
    ({"N": 3, "edges": [], "extra": 1}, "graph"),
    ({"N": 3, "edges": [], "adjacency": [[0, 1], [0, 0]]}, "graph"),
    ({"N": 3, "adjacency": [[0, 1], [0, 0]]}, "N"),
    ({"N": 3, "edges": [], "name": 4}, "name"),
    ({"N": 3, "edges": [[1, 2, None]]}, "edges[0]"),
])
def test_bad_dict(data, field):
    raises_input(Graph.from_dict, data, field=field)


def test_missing_file_and_unsupported():
    raises_input(load_graph, "/nonexistent/g.toml", field="graph", match="no such file")
    raises_input(load_graph, 42, field="graph")
    with tempfile.NamedTemporaryFile(suffix=".txt") as f:
        raises_input(load_graph, f.name, field="graph", match="unsupported")


@pytest.mark.parametrize("name, text, field, match", [
    ("m.toml", "N = 3\nedges = [[1, 2]\n", "graph file", "malformed TOML"),
    ("m.json", '{"N": 3, "edges": [[1, 2]}', "graph file", "malformed JSON at line 1"),
    ("m.json", "[1, 2]", "graph file", "expected a table/object"),
    ("m.json", '{"N": 5, "edges": [[1, 2], [2, 3], [3, 4], [0, 2]]}',
     "graph file", "edges[3]: expected [i, j] or [i, j, weight] with integer node ids in "
                   "1..5, got [0, 2]"),
    ("m.toml", "N = 3\nedges = [[2, 1, -1.0]]\n", "graph file", "edges[0]"),
    ("m.csv", "2,1\n3,x\n", "graph file", "line 2"),
    ("m.csv", "i,j\n2,1\nfoo,bar\n", "graph file", "line 3"),
    ("m.csv", "2,1\n2,1,0.5\n", "graph file", "line 2: expected each edge"),
    ("m.csv", "# N = 3\n2,1\n5,1\n", "graph file", "line 3"),
    ("m.csv", "# N = x\n2,1\n", "graph file", "line 1"),
    ("m.csv", "2,1,nan\n", "graph file", "got nan"),
    ("m.csv", "2,1,2,3\n", "graph file", "line 1"),
    ("m.csv", "", "graph file", "at least one line"),
    ("m.csv", "1,1\n", "graph file", "N"),
])
def test_malformed_files(tmp_path, name, text, field, match):
    err = raises_input(load_graph, write(tmp_path, name, text), field=field, match=match)
    assert name in err.field


def test_non_utf8_file(tmp_path):
    path = tmp_path / "b.csv"
    path.write_bytes(b"2,1\n\xff\xfe\n")
    raises_input(load_graph, str(path), field="graph file", match="UTF-8")


@pytest.mark.parametrize("spec", ["path:", "path:x", "path:1", "random:5", "path:3:4",
                                  "ring:0", "star:-2", "complete:2.5", "nospan:4",
                                  "random:4:x", "random:1:3", "nospan:3:1:2", "complete:9999"])
def test_malformed_family(spec):
    family = spec.split(":")[0]
    err = raises_input(builtin_graph, spec, field="graph", match=f"expected '{family}:N")
    assert repr(spec) in str(err)
    raises_input(load_graph, spec, field="graph")


@pytest.mark.parametrize("spec", ["xyz", "foo:3", "paper", "Path:3", ""])
def test_unknown_name(spec):
    raises_input(load_graph, spec, field="graph", match=f"unknown graph {spec!r} (expected "
                 "a built-in name paper-N3, paper-N20, a family path:N")


def test_networkx_bad_input():
    raises_input(Graph.from_networkx, [(1, 2)], field="networkx")
    raises_input(Graph.from_networkx, nx.DiGraph([(1, 1), (1, 2)]), field="networkx edge")
    G = nx.DiGraph()
    G.add_edge(1, 2, weight=-1)
    raises_input(Graph.from_networkx, G, field="networkx edge (1, 2)")
    M = nx.MultiDiGraph([(1, 2), (1, 2)])
    raises_input(Graph.from_networkx, M, field="networkx edge", match="parallel")
    single = nx.DiGraph()
    single.add_node(1)
    raises_input(Graph.from_networkx, single, field="networkx")


# ----------------------------------------------------------------------------- fuzz

json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-5, 10) | st.integers()
    | st.floats(allow_nan=True, allow_infinity=True) | st.text(max_size=5),
    lambda children: st.lists(children, max_size=5)
    | st.dictionaries(st.text(max_size=5), children, max_size=4),
    max_leaves=20,
)
small_ints = st.integers(-1, 6)
edge_like = st.lists(small_ints | st.floats(-1, 3) | json_values, min_size=0, max_size=4)
graphish = st.fixed_dictionaries(
    {},
    optional={
        "N": small_ints | json_values,
        "edges": st.lists(edge_like, max_size=6) | json_values,
        "adjacency": st.lists(st.lists(small_ints | st.floats(), max_size=4), max_size=4)
        | json_values,
        "name": st.text(max_size=5) | json_values,
    },
)
weight = st.integers(-1, 3) | st.floats(-1, 3) | st.floats() | json_values
plausible_edge = st.lists(st.integers(0, 7), min_size=2, max_size=2) | st.tuples(
    st.integers(0, 7), st.integers(0, 7), weight).map(list)
square = st.integers(2, 4).flatmap(lambda n: st.lists(
    st.lists(st.integers(0, 2) | st.floats(0, 3) | weight, min_size=n, max_size=n),
    min_size=n, max_size=n))
plausible = st.fixed_dictionaries(
    {"N": st.integers(1, 7)},
    optional={"edges": st.lists(plausible_edge, max_size=6, unique_by=lambda e: tuple(e[:2])),
              "adjacency": square, "name": st.text(max_size=5)},
)
valid = st.integers(2, 6).flatmap(lambda n: st.fixed_dictionaries(
    {"N": st.just(n),
     "edges": st.lists(st.tuples(st.integers(1, n), st.integers(1, n), st.floats(0, 3))
                       .filter(lambda e: e[0] != e[1]).map(list),
                       max_size=8, unique_by=lambda e: tuple(e[:2]))},
    optional={"name": st.text(max_size=5)}))
dict_data = json_values | graphish | plausible | valid | valid


@settings(max_examples=200, deadline=None)
@given(dict_data)
def test_fuzz_from_dict(data):
    try:
        g = Graph.from_dict(data)
    except InputError:
        return
    assert isinstance(g, Graph) and g.N >= 2
    assert Graph.from_dict(g.to_dict()) == g


def mutate(text, cut, junk):
    return (text[:cut] + junk + text[cut:]).encode()


file_bytes = st.one_of(
    st.binary(max_size=200),
    st.builds(lambda d: json.dumps(d).encode(), dict_data),
    st.builds(lambda d: toml_text({"name": "t", "edges": [], **d}).encode(),
              st.fixed_dictionaries({"N": st.integers(1, 7),
                                     "edges": st.lists(plausible_edge, max_size=6)})),
    st.builds(mutate, st.builds(json.dumps, dict_data), st.integers(0, 40),
              st.text(max_size=3)),
    st.builds(lambda rows: "\n".join(",".join(map(str, r)) for r in rows).encode(),
              st.lists(plausible_edge, max_size=6)),
    st.builds(lambda rows: "\n".join(",".join(map(str, r)) for r in rows).encode(),
              st.lists(st.lists(small_ints | st.text(",#N= 1x", max_size=3), max_size=4),
                       max_size=6)),
    st.text(alphabet="N=[]{}, \n#0123abc.\"'-", max_size=80).map(str.encode),
)


@settings(max_examples=200, deadline=None)
@given(file_bytes, st.sampled_from([".json", ".toml", ".csv"]))
def test_fuzz_load_graph_files(content, suffix):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"fuzz{suffix}"
        path.write_bytes(content)
        try:
            g = load_graph(str(path))
        except InputError as err:
            assert "\n" not in str(err)
            return
        assert isinstance(g, Graph) and isinstance(g.name, str) and g.N >= 2


@settings(max_examples=100, deadline=None)
@given(st.text(max_size=20))
def test_fuzz_builtin_names(spec):
    try:
        g = builtin_graph(spec)
    except InputError:
        return
    assert g.name == spec


# ----------------------------------------------------------------------------- identity, CSV


def test_key_is_the_content_not_the_name():
    a = Graph.from_edges(3, [(2, 1), (3, 2, 0.5)])
    assert a.key == Graph.from_edges(3, [(3, 2, 0.5), (2, 1, 1.0)], name="other").key
    assert a.key == Graph.from_adjacency([[0, 0, 0], [1, 0, 0], [0, 0.5, 0]]).key
    assert a.key == a.renamed("x").key and a.renamed("x").name == "x"
    assert a.renamed("x").edges() == a.edges() and a.renamed("x") != a
    assert a.key != Graph.from_edges(3, [(2, 1), (3, 2, 0.5 + 1e-16 * 4)]).key
    assert a.key != Graph.from_edges(3, [(2, 1), (3, 1, 0.5)]).key
    assert a.key != Graph.from_edges(4, [(2, 1), (3, 2, 0.5)]).key
    assert a.key == Graph.from_edges(3, [(2, 1), (3, 2, 0.5), (1, 3, 0)]).key  # 0: no edge
    assert isinstance(a.key, str) and len(a.key) == 64
    assert builtin_graph("path:3").key == builtin_graph("paper-N3").key


def test_workspace_caches_by_content_not_name():
    """Two from_edges graphs with the default name used to share one H2 norm."""
    from verify.systems.model import builtin_model
    from verify.claims.workspace import Selection, Workspace, default_cases

    path3 = Graph.from_edges(3, [(2, 1), (3, 2)])
    star3 = Graph.from_edges(3, [(2, 1), (3, 1)])
    assert path3.name == star3.name == "custom"
    model = builtin_model("paper")

    def ws(*graphs):
        return Workspace(Selection(model, list(graphs), default_cases([4.0])))

    both = ws(path3, star3)
    h_path, h_star = both.h2("full", path3, 4.0).value, both.h2("full", star3, 4.0).value
    assert h_path == ws(path3).h2("full", path3, 4.0).value
    assert h_star == ws(star3).h2("full", star3, 4.0).value
    assert h_path != h_star
    assert both.W2(path3) is not both.W2(star3)
    same = Graph.from_edges(3, [(2, 1), (3, 2)], name="again")
    assert both.h2("full", same, 4.0) is both.h2("full", path3, 4.0)


def test_zero_weights_never_make_a_spanning_tree(tmp_path):
    g = Graph.from_edges(3, [(2, 1, 1.0), (3, 2, 0.0)])
    assert not g.has_spanning_tree() and g.unreached_nodes() == [3]
    dense = np.array([[0, 0, 0], [1.0, 0, 0], [0, 0, 0]])
    explicit = sp.csr_array((np.array([1.0, 0.0]), (np.array([1, 2]), np.array([0, 1]))),
                            shape=(3, 3))
    assert explicit.nnz == 2
    for h in (Graph.from_adjacency(explicit), Graph.from_adjacency(dense),
              load_graph(write(tmp_path, "z.csv", "2,1\n3,2,0\n")),
              load_graph(write(tmp_path, "z.toml", "N = 3\nedges = [[2, 1], [3, 2, 0]]\n"))):
        assert h.key == g.key and not h.has_spanning_tree() and h.num_edges == 1
    assert "{3} are not reached" in g.spanning_tree_reason()


@pytest.mark.parametrize("text, shown, hint", [
    ("1;2\n2;3\n", "1;2", "';'"),
    ("2;1;0.5\n", "2;1;0.5", "';'"),
    ("i;j;weight\n2;1\n", "i;j;weight", "';'"),
    ("2\t1\n", "2\\t1", "a tab"),
    ("2 1\n", "2 1", "spaces"),
])
def test_csv_other_separators_are_refused_at_line_1(tmp_path, text, shown, hint):
    err = raises_input(load_graph, write(tmp_path, "s.csv", text), field="graph file",
                       match="line 1")
    assert str(err).startswith(f"graph file {tmp_path / 's.csv'}: line 1: expected "
                               "'i,j[,weight]'")
    assert shown in str(err) and f"not {hint}" in str(err)


@pytest.mark.parametrize("header", ["i,j,weight", "i,j", "source,target", "from, to, w",
                                    '"i","j","weight"', "a_i,a_j,w1"])
def test_csv_clear_headers_are_skipped(tmp_path, header):
    g = load_graph(write(tmp_path, "h.csv", f"{header}\n2,1\n3,2,0.5\n"))
    assert g.edges() == [(2, 1, 1.0), (3, 2, 0.5)]


@pytest.mark.parametrize("first", ["i,j,weight,extra", "i,2", "x,y;z", "1e3,x", "nan,inf", "-"])
def test_csv_unclear_first_lines_are_data(tmp_path, first):
    raises_input(load_graph, write(tmp_path, "u.csv", f"{first}\n2,1\n"),
                 field="graph file", match="line 1: expected 'i,j[,weight]'")


# ------------------------------------------------------------- weights float64 cannot carry


@pytest.mark.parametrize("weight, words", [
    (1e300, "at most 4.504e+15"), (2.0 ** 53, "at most"), (1e-200, "at least 1e-150")])
def test_weights_out_of_range_are_refused_everywhere(weight, words):
    from verify.systems.graph_validation import WEIGHT_MAX, WEIGHT_MIN

    assert WEIGHT_MIN < 1.0 < WEIGHT_MAX
    builders = [
        lambda: Graph.from_edges(3, [(2, 1, weight), (3, 2)]),
        lambda: Graph("g", np.array([[0, 0, 0], [weight, 0, 0], [0, 1, 0]])),
        lambda: Graph("g", sp.csr_array(np.array([[0, 0, 0], [weight, 0, 0], [0, 1, 0]]))),
    ]
    G = nx.DiGraph()
    G.add_edge(1, 2, weight=weight)
    G.add_edge(2, 3)
    builders.append(lambda: Graph.from_networkx(G))
    for build in builders:
        with pytest.raises(InputError, match=re.escape(words)):
            build()


def test_weights_at_the_range_limits_are_accepted():
    # negative control: the bounds themselves pass, and L-bar holds them exactly
    from verify.systems.graph_validation import WEIGHT_MAX, WEIGHT_MIN

    g = Graph.from_edges(3, [(2, 1, WEIGHT_MAX), (3, 2, WEIGHT_MIN)])
    assert g.weights.max() == WEIGHT_MAX and g.weights.data.min() == WEIGHT_MIN


def test_a_networkx_graphs_node_labels_survive_the_results_document():
    G = nx.DiGraph([("a", "b"), ("b", "c")])
    g = Graph.from_networkx(G)
    d = g.to_dict()
    assert d["labels"] == ["a", "b", "c"]
    back = Graph.from_dict(d)
    assert back.labels == ("a", "b", "c") and back.key == g.key
    # negative controls: labels of the wrong count, or repeated, are refused
    for bad in (["a", "b"], ["a", "a", "b"], "abc"):
        with pytest.raises(InputError) as exc:
            Graph.from_dict({**d, "labels": bad})
        assert exc.value.field == "labels"
    # a graph without labels writes none
    assert "labels" not in Graph.from_edges(3, [(2, 1)]).to_dict()


def test_the_inputs_section_says_which_node_each_agent_is():
    from verify.report import report_inputs

    line = report_inputs._graph_line({"name": "nx", "N": 3, "edges": [[2, 1, 1]],
                                      "labels": ["a", "b", "c"]})
    assert "the agents are the graph's nodes 1 = a, 2 = b, 3 = c" in line
    assert "nodes" not in report_inputs._graph_line({"name": "p", "N": 3, "edges": []})
