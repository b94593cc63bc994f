"""Communication graphs: weights a_ij >= 0, Laplacian L, reduced Laplacian L-bar, Pi.

Conventions (as in the paper): ``a_ij > 0`` is the weight of the edge from node ``j`` to node
``i`` ("agent i hears j"), ``a_ii = 0``, nodes are numbered 1..N in every public interface,
and ``L = D - A_adj`` with ``D = diag(row sums)``. The reduced Laplacian is
``Lbar_ij = l_ij - l_Nj`` (i, j = 1..N-1) and ``Pi = [I_{N-1}, -1]``, so that
``Pi L = Lbar Pi`` and ``Lbar = Pi L [I; 0]``.

Weights are stored as a canonical ``scipy.sparse.csr_array`` (sorted indices, no stored
zeros, read-only buffers), so memory is O(N + edges); dense matrices are built only when a
method is asked for one (``sparse=False``, the default).

Graphs come from edge lists (:meth:`Graph.from_edges`), matrices
(:meth:`Graph.from_adjacency`), dictionaries as found in TOML/JSON files
(:meth:`Graph.from_dict`), networkx (:meth:`Graph.from_networkx`), the built-in names and
families (:func:`~verify.systems.graph_families.builtin_graph`) and files
(:func:`~verify.systems.graph_io.load_graph`). Every bad input raises
:class:`~verify.core.errors.InputError` naming the field and what was expected.

This module holds the :class:`Graph` class; the built-in graphs and families are in
:mod:`verify.systems.graph_families`, the files and :func:`~verify.systems.graph_io.load_graph`
in :mod:`verify.systems.graph_io`, the validation of numbers, edge lists and weight matrices
in :mod:`verify.systems.graph_validation`.
"""

from __future__ import annotations

import dataclasses
import hashlib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph

from verify.core.errors import InputError
from verify.systems.graph_validation import (
    MAX_NODES,
    _canonical,
    _coo,
    _edge_arrays,
    _node_count,
    _show,
    _weight,
)

__all__ = ["MAX_NODES", "Graph"]

_DICT_KEYS = ("name", "N", "edges", "adjacency", "labels")


# ----------------------------------------------------------------------------- messages


def _format_nodes(nodes, limit=8):
    """Format 1-based nodes as ``{1,2,3}``, shortened as ``{1,2,...,99} (40 nodes)``."""
    nodes = list(nodes)
    if len(nodes) <= limit:
        return "{" + ",".join(map(str, nodes)) + "}"
    shown = ",".join(map(str, nodes[: limit - 1]))
    return "{" + f"{shown},...,{nodes[-1]}" + "}" + f" ({len(nodes)} nodes)"


def _join(items, limit=4):
    """Join texts as ``a and b`` or ``a, b and c``, shortened after ``limit`` items."""
    items = list(items)
    if len(items) > limit:
        return ", ".join(items[: limit - 1]) + f", ... ({len(items)} in all)"
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


# ----------------------------------------------------------------------------- the Graph


@dataclass(frozen=True, eq=False, repr=False)
class Graph:
    """A weighted directed communication graph on nodes 1..N.

    Parameters
    ----------
    name : str
        Name shown in reports (a built-in keeps its spec, e.g. ``"path:5"``).
    weights : matrix-like
        The N x N weights, entry (i, j) holding a_ij (0-based in the matrix): a scipy
        sparse matrix, a numpy array or nested rows. Validated (square, N >= 2, finite,
        >= 0, zero diagonal) and stored as a canonical read-only ``csr_array``.
    labels : tuple, optional
        Original node labels (label of node k is ``labels[k - 1]``), recorded by
        :meth:`from_networkx` and used by :meth:`to_networkx`; not part of equality.

    Notes
    -----
    Equality and hashing use ``name``, ``N`` and the exact weights. :attr:`key` is a
    fingerprint of the content alone (``N`` and the weighted edges, not the name): caches
    of computations on a graph are keyed by it, so two graphs that share a name never share
    a result, and one graph under two names is computed once.

    A weight of 0 means no edge: it is dropped when the graph is built (from edges, a
    matrix, a file or networkx), so the Laplacian, :meth:`edges` and the spanning-tree
    decision see only the positive weights.
    """

    name: str
    weights: sp.csr_array
    labels: tuple | None = None

    def __post_init__(self):
        if not isinstance(self.name, str):
            raise InputError("name", f"expected a string, got {_show(self.name)}")
        object.__setattr__(self, "weights", _canonical(self.weights))
        if self.labels is not None:
            if not isinstance(self.labels, Iterable) or isinstance(self.labels, str):
                raise InputError("labels", f"expected a tuple of {self.N} node labels, got "
                                 f"{_show(self.labels)}")
            labels = tuple(self.labels)
            if len(labels) != self.N:
                raise InputError("labels", f"expected {self.N} node labels, got {len(labels)}")
            object.__setattr__(self, "labels", labels)

    # ---------------------------------------------------------------- constructors

    @classmethod
    def from_edges(cls, N, edges, name="custom"):
        """Build a graph from 1-based edges.

        Parameters
        ----------
        N : int
            Number of nodes, an integer in 2..MAX_NODES (``bool`` and ``2.0`` are refused).
        edges : iterable
            Entries ``(i, j)`` or ``(i, j, weight)``: a_ij = weight (default 1), the edge
            from j to i. Node ids are integers in 1..N; weights finite reals >= 0; an edge
            of weight 0 is dropped; a self-loop or an edge (i, j) given twice is refused.
        name : str, optional
            Graph name.

        Returns
        -------
        Graph

        Raises
        ------
        InputError
            Field ``N`` or ``edges[k]`` (k the 0-based position of the entry).
        """
        N = _node_count(N)
        rows, cols, weights = _edge_arrays(N, edges, lambda k: f"edges[{k}]")
        return cls(name, _coo(N, rows, cols, weights))

    @classmethod
    def from_adjacency(cls, matrix, name="custom"):
        """Build a graph from its weight matrix, row i holding a_ij.

        Parameters
        ----------
        matrix : array_like or scipy sparse matrix
            Square N x N (N >= 2), finite, nonnegative, zero diagonal.
        name : str, optional
            Graph name.

        Returns
        -------
        Graph

        Raises
        ------
        InputError
            Field ``adjacency``, naming the row and column of an offending entry.
        """
        return cls(name, matrix)

    @classmethod
    def from_dict(cls, data, name=None):
        """Build a graph from a mapping as read from a TOML or JSON file.

        Parameters
        ----------
        data : Mapping
            Keys ``N`` and ``edges`` (a list of ``[i, j]`` or ``[i, j, weight]``), or
            ``adjacency`` (nested rows, row i holding a_ij; ``N`` may accompany it and must
            then match), and optionally ``name`` and ``labels`` (N distinct names of the
            agents 1..N, as :meth:`to_dict` writes a networkx graph's nodes). Other keys are
            refused.
        name : str, optional
            Name used when ``data`` has no ``name`` (default ``"custom"``).

        Returns
        -------
        Graph

        Raises
        ------
        InputError
            Field ``graph`` (wrong shape or keys), ``name``, ``N``, ``edges``,
            ``edges[k]`` or ``adjacency``.
        """
        if not isinstance(data, Mapping):
            raise InputError("graph", "expected a table/object with keys N and edges, or "
                             f"adjacency (and optionally name), got {_show(data)}")
        unknown = [key for key in data if key not in _DICT_KEYS]
        if unknown:
            raise InputError("graph", f"expected only the keys name, N, edges, adjacency, "
                             f"labels, got unknown key {_show(unknown[0])}")
        graph = cls._from_dict(data, name)
        if "labels" not in data:
            return graph
        labels = data["labels"]
        if (not isinstance(labels, (list, tuple)) or len(labels) != graph.N
                or len({str(x) for x in labels}) != graph.N):
            raise InputError("labels", f"expected {graph.N} distinct names of the agents 1.."
                             f"{graph.N}, got {_show(labels)}")
        return cls(graph.name, graph.weights, labels=tuple(str(x) for x in labels))

    @classmethod
    def _from_dict(cls, data, name):
        name = data.get("name", "custom" if name is None else name)
        if "adjacency" in data:
            if "edges" in data:
                raise InputError("graph", "expected either edges or adjacency, got both")
            graph = cls.from_adjacency(data["adjacency"], name=name)
            if "N" in data and _node_count(data["N"]) != graph.N:
                raise InputError("N", f"expected {graph.N} (the size of adjacency), got "
                                 f"{_show(data['N'])}")
            return graph
        if "N" not in data or "edges" not in data:
            missing = "N" if "N" not in data else "edges"
            raise InputError(missing, "expected the keys N and edges (or adjacency), "
                             f"{missing} is missing")
        return cls.from_edges(data["N"], data["edges"], name=name)

    @classmethod
    def from_networkx(cls, G, name=None, weight="weight"):
        """Build a graph from a networkx graph: a DiGraph edge (j, i) means a_ij.

        Parameters
        ----------
        G : networkx.Graph
            A DiGraph (an undirected Graph gives a_ij = a_ji for each edge; a multigraph
            with parallel edges is refused). Nodes may be any hashables: they are
            numbered 1..N in sorted order if sortable, else in insertion order, and the
            labels are recorded in :attr:`labels`.
        name : str, optional
            Graph name (default ``G.graph["name"]`` if set, else ``"networkx"``).
        weight : str or None, optional
            Edge attribute holding the weight (missing: 1); ``None`` gives every edge
            weight 1.

        Returns
        -------
        Graph

        Raises
        ------
        InputError
            Field ``networkx`` or ``networkx edge (u, v)``.
        """
        import networkx as nx

        if not isinstance(G, nx.Graph):
            raise InputError("networkx", f"expected a networkx graph, got {_show(G)}")
        labels = list(G.nodes)
        try:
            labels = sorted(labels)
        except TypeError:
            pass
        N = _node_count(len(labels), field="networkx")
        index = {label: k for k, label in enumerate(labels)}
        arcs = list(G.edges(data=True))
        if not G.is_directed():
            arcs += [(v, u, d) for u, v, d in arcs if u != v]
        seen = set()
        rows, cols, weights = [], [], []
        for u, v, attrs in arcs:
            where = f"networkx edge ({_show(u, 30)}, {_show(v, 30)})"
            if u == v:
                raise InputError(where, "expected no self-loops")
            if (u, v) in seen:
                raise InputError(where, "expected at most one edge from u to v (parallel "
                                 "edges are refused)")
            seen.add((u, v))
            w = 1.0 if weight is None else _weight(attrs.get(weight, 1), where)
            rows.append(index[v])
            cols.append(index[u])
            weights.append(w)
        if name is None:
            name = G.graph.get("name") or "networkx"
        return cls(name, _coo(N, rows, cols, weights), labels=tuple(labels))

    # ---------------------------------------------------------------- identity

    @cached_property
    def key(self):
        """str: Content fingerprint: SHA-256 (hex) of ``N`` and the sorted weighted edges.

        Independent of :attr:`name` and :attr:`labels`; equal for two graphs exactly when
        they have the same N and the same edges (i, j) with bit-identical weights a_ij > 0.
        Use it, not the name, to key caches of computations on a graph.
        """
        w = self.weights
        digest = hashlib.sha256(f"verify.graph/1;N={self.N};".encode())
        for array, dtype in ((w.indptr, "<i8"), (w.indices, "<i8"), (w.data, "<f8")):
            digest.update(np.ascontiguousarray(array, dtype=dtype).tobytes())
            digest.update(b";")
        return digest.hexdigest()

    def renamed(self, name):
        """Return the same graph (weights, labels) under another name.

        Parameters
        ----------
        name : str

        Returns
        -------
        Graph
        """
        return dataclasses.replace(self, name=name)

    # ---------------------------------------------------------------- basic views

    @property
    def N(self):
        """int: Number of nodes."""
        return self.weights.shape[0]

    @property
    def num_edges(self):
        """int: Number of edges (entries a_ij > 0)."""
        return int(self.weights.nnz)

    def edges(self):
        """Return the edges as sorted 1-based ``(i, j, w)`` with ``w = a_ij > 0``.

        Returns
        -------
        list of tuple(int, int, float)
        """
        coo = self.weights.tocoo()
        return sorted((int(i) + 1, int(j) + 1, float(w))
                      for i, j, w in zip(coo.row, coo.col, coo.data))

    def adjacency(self, sparse=False):
        """Return the weight matrix A_adj (entry (i, j) = a_ij; a copy).

        Parameters
        ----------
        sparse : bool, optional
            Return a ``scipy.sparse.csr_array`` instead of a dense ndarray.

        Returns
        -------
        numpy.ndarray or scipy.sparse.csr_array
            Shape (N, N).
        """
        return self.weights.copy() if sparse else self.weights.toarray()

    def laplacian(self, sparse=False):
        """Return L = D - A_adj, D = diag(row sums); every row of L sums to zero.

        Parameters
        ----------
        sparse : bool, optional
            Return a ``csr_array`` instead of a dense ndarray.

        Returns
        -------
        numpy.ndarray or scipy.sparse.csr_array
            Shape (N, N).
        """
        degree = sp.diags_array(np.asarray(self.weights.sum(axis=1)).ravel())
        lap = sp.csr_array(degree - self.weights)
        lap.eliminate_zeros()
        lap.sort_indices()
        return lap if sparse else lap.toarray()

    def reduced_laplacian(self, sparse=False):
        """Return L-bar with Lbar_ij = l_ij - l_Nj, i, j = 1..N-1.

        Equivalently ``Lbar = Pi L [I; 0]``, and ``Pi L = Lbar Pi``. Sparse storage has
        the nonzeros of L plus (N - 1) per in-neighbour of node N.

        Parameters
        ----------
        sparse : bool, optional
            Return a ``csr_array`` instead of a dense ndarray.

        Returns
        -------
        numpy.ndarray or scipy.sparse.csr_array
            Shape (N - 1, N - 1).
        """
        lap = self.laplacian(sparse=True)
        n = self.N - 1
        last = lap[[n], :n]
        ones = sp.csr_array(np.ones((n, 1)))
        reduced = sp.csr_array(lap[:n, :n] - ones @ last)
        reduced.eliminate_zeros()
        reduced.sort_indices()
        return reduced if sparse else reduced.toarray()

    def pi(self, sparse=False):
        """Return Pi = [I_{N-1}, -1], of shape (N - 1, N): row i maps x to x_i - x_N.

        Parameters
        ----------
        sparse : bool, optional
            Return a ``csr_array`` instead of a dense ndarray.

        Returns
        -------
        numpy.ndarray or scipy.sparse.csr_array
        """
        n = self.N - 1
        column = sp.csr_array(-np.ones((n, 1)))
        mat = sp.csr_array(sp.hstack([sp.eye_array(n), column], format="csr"))
        return mat if sparse else mat.toarray()

    # ---------------------------------------------------------------- spanning tree

    @cached_property
    def _sources(self):
        """Source components of the condensation, each a sorted tuple of 0-based nodes.

        Sorted by their smallest node. Information flows j -> i along a_ij > 0, i.e.
        along the edges of the transposed weight matrix.
        """
        flow = self.weights.T.tocsr()
        count, label = csgraph.connected_components(flow, directed=True, connection="strong")
        coo = self.weights.tocoo()
        fed = np.zeros(count, dtype=bool)
        fed[label[coo.row[label[coo.row] != label[coo.col]]]] = True
        nodes = np.flatnonzero(~fed[label])
        nodes = nodes[np.argsort(label[nodes], kind="stable")]
        groups = np.split(nodes, np.flatnonzero(np.diff(label[nodes])) + 1)
        return tuple(sorted(tuple(int(k) for k in g) for g in groups))

    def source_components(self):
        """Return the source strongly connected components (nothing flows into them).

        Returns
        -------
        list of list of int
            1-based nodes, each component sorted, components sorted by their first node.
            A directed spanning tree exists iff there is exactly one.
        """
        return [[node + 1 for node in comp] for comp in self._sources]

    def has_spanning_tree(self):
        """Return whether the graph contains a directed spanning tree.

        Returns
        -------
        bool
            True iff the condensation has exactly one source component.
        """
        return len(self._sources) == 1

    def roots(self):
        """Return the nodes from which every node is reachable along edges j -> i.

        Returns
        -------
        list of int
            Sorted 1-based nodes: the unique source component when a spanning tree exists,
            else the empty list.
        """
        return self.source_components()[0] if self.has_spanning_tree() else []

    def unreached_nodes(self):
        """Return a witness of the missing spanning tree.

        Returns
        -------
        list of int
            The sorted 1-based nodes not reachable from the smallest node of the first
            source component (the one holding the smallest node id among source
            components); empty when a spanning tree exists.
        """
        if self.has_spanning_tree():
            return []
        root = self._sources[0][0]
        reached = csgraph.breadth_first_order(self.weights.T.tocsr(), root, directed=True,
                                              return_predecessors=False)
        mask = np.ones(self.N, dtype=bool)
        mask[reached] = False
        return [int(k) + 1 for k in np.flatnonzero(mask)]

    def spanning_tree_reason(self):
        """Explain in one line why the graph has, or has not, a directed spanning tree.

        Returns
        -------
        str
        """
        if self.has_spanning_tree():
            return ("has a directed spanning tree: every node is reached from the roots "
                    f"{_format_nodes(self.roots())}")
        sources = self.source_components()
        unreached = self.unreached_nodes()
        return (f"no directed spanning tree: {len(sources)} source components "
                f"{_join(_format_nodes(s) for s in sources)}; nodes "
                f"{_format_nodes(unreached)} are not reached from root {sources[0][0]}")

    # ---------------------------------------------------------------- conversions

    def to_networkx(self):
        """Return a ``networkx.DiGraph`` with an edge (j, i, weight=a_ij) per a_ij > 0.

        Nodes are the recorded :attr:`labels` if any, else the integers 1..N; the graph
        name is in ``G.graph["name"]``.

        Returns
        -------
        networkx.DiGraph
        """
        import networkx as nx

        labels = self.labels if self.labels is not None else tuple(range(1, self.N + 1))
        G = nx.DiGraph(name=self.name)
        G.add_nodes_from(labels)
        G.add_weighted_edges_from((labels[j - 1], labels[i - 1], w) for i, j, w in self.edges())
        return G

    def to_dict(self):
        """Return ``{"name", "N", "edges": [[i, j, w], ...]}``, ready for JSON or TOML.

        Integral weights are written as ``int``, others as ``float``.

        Returns
        -------
        dict
        """
        def plain(w):
            return int(w) if w.is_integer() and abs(w) < 2**53 else w

        out = {"name": self.name, "N": self.N,
               "edges": [[i, j, plain(w)] for i, j, w in self.edges()]}
        if self.labels is not None:  # a networkx graph's nodes: agent k is labels[k - 1]
            out["labels"] = [str(label) for label in self.labels]
        return out

    # ---------------------------------------------------------------- dunders

    def _key(self):
        w = self.weights
        index = (a.astype(np.int64, copy=False).tobytes() for a in (w.indptr, w.indices))
        return (self.name, self.N, *index, w.data.tobytes())

    def __eq__(self, other):
        if not isinstance(other, Graph):
            return NotImplemented
        return self._key() == other._key()

    def __hash__(self):
        return hash(self._key())

    def __repr__(self):
        return f"Graph({self.name!r}, N={self.N}, edges={self.num_edges})"
