"""Validation of graph input: numbers, node counts, edge lists and weight matrices.

Every number, edge entry and weight matrix that reaches a :class:`verify.systems.graph.Graph`, from
its constructors or from the file readers of :mod:`verify.systems.graph_io`, goes through the
helpers here: they return validated arrays (0-based edge coordinates, the canonical
read-only CSR weights a Graph stores) or raise :class:`~verify.core.errors.InputError` naming the
field and what was expected. The Graph class, the built-in graphs and
:func:`~verify.systems.graph.load_graph` are in :mod:`verify.systems.graph`; the TOML/JSON/CSV
readers in
:mod:`verify.systems.graph_io`.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable, Mapping, Sequence

import numpy as np
import scipy.sparse as sp

from verify.core.errors import InputError
from verify.systems.model_range import ENTRY_MAX, ENTRY_MIN

__all__ = ["MAX_NODES", "WEIGHT_MAX", "WEIGHT_MIN"]

#: Largest number of nodes accepted anywhere (keeps a typo from exhausting memory).
MAX_NODES = 1_000_000

_WEIGHT = "a weight that is a finite real number >= 0"
#: The range of a nonzero weight: the model entries' (verify.systems.model_range). L-bar's
#: entries, times rho, stand beside A, BB'P and the unit weights in the loop matrices and the
#: Riccati-based gains: beyond 1/eps a row sum (the Laplacian's diagonal) no longer holds the
#: unit weights at all, and below 1e-150 the products in the Gramians underflow.
WEIGHT_MAX, WEIGHT_MIN = ENTRY_MAX, ENTRY_MIN


def _weight_range_error(value):
    """What is wrong with a finite weight >= 0 out of range, or None."""
    if value > WEIGHT_MAX:
        return (f"expected a weight of at most {WEIGHT_MAX:.4g} = 1/eps of float64, got "
                f"{value:g} (beyond it L-bar's row sums lose the unit weights; rescale the "
                "weights, and rho with them)")
    if 0 < value < WEIGHT_MIN:
        return (f"expected a nonzero weight of at least {WEIGHT_MIN:g}, got {value:g} (its "
                "products in the Gramians underflow float64; give 0 for no edge, or rescale)")
    return None


def _weight(value, field):
    """Validate one weight: a finite real >= 0, nonzero ones in [WEIGHT_MIN, WEIGHT_MAX]."""
    weight = _number(value, field, _WEIGHT, lo=0)
    problem = _weight_range_error(weight)
    if problem:
        raise InputError(field, problem)
    return weight


def _show(value, limit=60):
    """Return a short one-line ``repr`` of ``value`` for error messages.

    Parameters
    ----------
    value : object
        Anything, including deeply nested or huge containers.
    limit : int, optional
        Longest text returned; longer representations are cut and end in ``...``.

    Returns
    -------
    str
    """
    try:
        text = repr(value)
    except (RecursionError, ValueError, TypeError):
        text = f"<{type(value).__name__}>"
    text = " ".join(text.split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _number(value, field, expected, *, integer=False, lo=None, hi=None, got=None):
    """Validate one number: the single check every numeric input goes through.

    Parameters
    ----------
    value : object
        The candidate. ``bool`` (Python or numpy) is never a number here. With ``integer``
        only ``int`` and numpy integers pass (not ``2.0``); otherwise any finite real
        (``int``, ``float``, numpy reals, ``fractions.Fraction``).
    field : str
        Field named in the error.
    expected : str
        What was expected, completing "expected ...".
    integer : bool, optional
        Require an integer.
    lo, hi : float, optional
        Inclusive bounds.
    got : object, optional
        What to show as "got" (default: ``value``), e.g. the whole edge entry.

    Returns
    -------
    int or float
        ``int`` when ``integer``, else ``float``.

    Raises
    ------
    InputError
        ``field: expected <expected>, got <got>``.
    """
    shown = value if got is None else got

    def fail():
        return InputError(field, f"expected {expected}, got {_show(shown)}")

    if isinstance(value, (bool, np.bool_)):
        raise fail()
    if integer:
        if not isinstance(value, (int, np.integer)):
            raise fail()
        number = int(value)
    else:
        if not isinstance(value, numbers.Real):
            raise fail()
        try:
            number = float(value)
        except (OverflowError, ValueError, TypeError):
            raise fail() from None
        if not math.isfinite(number):
            raise fail()
    if (lo is not None and number < lo) or (hi is not None and number > hi):
        raise fail()
    return number


def _node_count(value, field="N"):
    """Validate a node count: an integer in 2..MAX_NODES."""
    return _number(value, field, f"an integer N in 2..{MAX_NODES}", integer=True, lo=2,
                   hi=MAX_NODES)


def _is_sequence(value):
    """True for lists, tuples, numpy arrays and other sequences that are not text."""
    if isinstance(value, np.ndarray):
        return value.ndim >= 1
    return isinstance(value, Sequence) and not isinstance(value, (str, bytes, bytearray))


def _edge(entry, N, field):
    """Validate one edge entry ``(i, j)`` or ``(i, j, w)``; return 0-based ``(i, j, w)``."""
    form = f"[i, j] or [i, j, weight] with integer node ids in 1..{N}"
    if not _is_sequence(entry) or len(entry) not in (2, 3):
        raise InputError(field, f"expected {form}, got {_show(entry)}")
    i, j = (_number(v, field, form, integer=True, lo=1, hi=N, got=entry) for v in entry[:2])
    if i == j:
        raise InputError(field, f"expected i != j (no self-loops), got {_show(entry)}")
    weight = _weight(entry[2], field) if len(entry) == 3 else 1.0
    return i - 1, j - 1, weight


def _edge_arrays(N, edges, field_of):
    """Validate an edge list; return 0-based row, column and weight arrays (zeros dropped).

    Parameters
    ----------
    N : int
        Number of nodes (already validated).
    edges : iterable
        Entries ``(i, j)`` or ``(i, j, weight)``, 1-based.
    field_of : callable
        ``field_of(k)`` names entry ``k`` (0-based position) in errors.

    Returns
    -------
    rows, cols : numpy.ndarray of int
    weights : numpy.ndarray of float

    Raises
    ------
    InputError
        On a malformed entry, a self-loop, or an edge (i, j) given twice.
    """
    if isinstance(edges, (str, bytes, bytearray, Mapping)) or not isinstance(edges, Iterable):
        raise InputError("edges", "expected a list of [i, j] or [i, j, weight] entries, "
                                  f"got {_show(edges)}")
    seen = {}
    rows, cols, weights = [], [], []
    for k, entry in enumerate(edges):
        i, j, w = _edge(entry, N, field_of(k))
        if (i, j) in seen:
            raise InputError(field_of(k), f"expected each edge (i, j) at most once, got "
                             f"({i + 1}, {j + 1}) again (first at {field_of(seen[i, j])})")
        seen[i, j] = k
        if w > 0:
            rows.append(i)
            cols.append(j)
            weights.append(w)
    return np.array(rows, dtype=np.int64), np.array(cols, dtype=np.int64), np.array(weights)


def _bad_entry(matrix, mask):
    """Raise the InputError for the first ``True`` of ``mask`` (an entry of ``matrix``)."""
    r, c = (int(x) for x in np.argwhere(mask)[0])
    if r == c:
        raise InputError("adjacency", f"expected a zero diagonal (a_ii = 0), got "
                         f"{_show(matrix[r, c].item())} at row {r + 1}, column {c + 1}")
    raise InputError("adjacency", f"expected entry (row {r + 1}, column {c + 1}) to be a "
                     f"finite real number >= 0, got {_show(matrix[r, c].item())}")


def _square(N_rows, N_cols):
    """Check the shape of an adjacency matrix."""
    if N_rows != N_cols or not 2 <= N_rows <= MAX_NODES:
        raise InputError("adjacency", f"expected a square N x N matrix with N in "
                         f"2..{MAX_NODES}, got shape {N_rows} x {N_cols}")


def _rows_to_array(rows):
    """Convert a list of rows of numbers to a float array, validating every entry."""
    if not rows or not all(_is_sequence(row) for row in rows):
        raise InputError("adjacency", "expected a square N x N matrix (a list of N rows of "
                         f"N numbers), got {_show(rows)}")
    for r, row in enumerate(rows):
        if len(row) != len(rows):
            raise InputError("adjacency", f"expected a square N x N matrix with N = "
                             f"{len(rows)}, got {len(row)} entries in row {r + 1}")
    _square(len(rows), len(rows))
    out = np.empty((len(rows), len(rows)))
    for r, row in enumerate(rows):
        if set(map(type, row)) <= {int, float}:
            try:
                out[r] = np.array(row, dtype=float)
                continue
            except OverflowError:
                pass
        for c, value in enumerate(row):
            out[r, c] = _number(value, "adjacency", f"entry (row {r + 1}, column {c + 1}) "
                                "to be a finite real number >= 0", lo=0)
    return out


def _dense_weights(matrix):
    """Validate a dense matrix (numpy array or nested rows); return a new csr_array."""
    if isinstance(matrix, np.ndarray) and matrix.ndim != 2:
        raise InputError("adjacency", f"expected a square N x N matrix, got an array of "
                         f"shape {matrix.shape}")
    if isinstance(matrix, np.ndarray) and matrix.dtype.kind in "iuf":
        _square(*matrix.shape)
        dense = np.asarray(matrix, dtype=float)
    elif isinstance(matrix, np.ndarray) and matrix.dtype.kind != "O":
        raise InputError("adjacency", "expected a matrix of finite real numbers >= 0, got "
                         f"an array of dtype {matrix.dtype}")
    elif _is_sequence(matrix):
        dense = _rows_to_array(list(matrix))
    else:
        raise InputError("adjacency", f"expected a square N x N matrix, got {_show(matrix)}")
    bad = ~np.isfinite(dense) | (dense < 0)
    if bad.any():
        _bad_entry(dense, bad)
    if np.diagonal(dense).any():
        _bad_entry(dense, np.diag(np.diagonal(dense) != 0))
    return sp.csr_array(dense)


def _sparse_weights(matrix):
    """Validate a scipy sparse matrix; return a new canonical csr_array (float64)."""
    if matrix.ndim != 2:
        raise InputError("adjacency", f"expected a square N x N matrix, got shape "
                         f"{matrix.shape}")
    _square(*matrix.shape)
    if matrix.dtype.kind not in "iuf":
        raise InputError("adjacency", "expected a matrix of finite real numbers >= 0, got "
                         f"a sparse matrix of dtype {matrix.dtype}")
    csr = sp.csr_array(matrix, dtype=np.float64, copy=True)
    csr.sum_duplicates()
    bad = ~np.isfinite(csr.data) | (csr.data < 0)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        r = int(np.searchsorted(csr.indptr, k, side="right")) - 1
        raise InputError("adjacency", f"expected entry (row {r + 1}, column "
                         f"{int(csr.indices[k]) + 1}) to be a finite real number >= 0, got "
                         f"{float(csr.data[k])!r}")
    diagonal = csr.diagonal()
    if diagonal.any():
        r = int(np.flatnonzero(diagonal)[0])
        raise InputError("adjacency", f"expected a zero diagonal (a_ii = 0), got "
                         f"{float(diagonal[r])!r} at row {r + 1}, column {r + 1}")
    return csr


def _canonical(weights):
    """Return validated, canonical, read-only CSR weights from any matrix-like input."""
    csr = _sparse_weights(weights) if sp.issparse(weights) else _dense_weights(weights)
    csr.eliminate_zeros()
    csr.sort_indices()
    out_of_range = (csr.data > WEIGHT_MAX) | (csr.data < WEIGHT_MIN)
    if out_of_range.any():
        k = int(np.flatnonzero(out_of_range)[0])
        r = int(np.searchsorted(csr.indptr, k, side="right")) - 1
        raise InputError("adjacency", f"entry (row {r + 1}, column {int(csr.indices[k]) + 1}): "
                         + _weight_range_error(float(csr.data[k])))
    with np.errstate(over="ignore"):
        row_sums = np.asarray(csr.sum(axis=1)).ravel()
    if not np.isfinite(row_sums).all():
        r = int(np.flatnonzero(~np.isfinite(row_sums))[0])
        raise InputError("weights", f"expected weights whose row sums (the Laplacian "
                         f"diagonal) are finite, got an overflow in row {r + 1}")
    for array in (csr.data, csr.indices, csr.indptr):
        array.flags.writeable = False
    return csr


def _coo(N, rows, cols, weights):
    """Sparse N x N matrix from 0-based coordinates (no validation here)."""
    return sp.coo_array((np.asarray(weights, dtype=float), (rows, cols)), shape=(N, N))
