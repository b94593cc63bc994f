"""The agent model of the paper, validated: x' = A x + B u + E w, y = C x.

An :class:`AgentModel` holds the four real matrices of one agent of the homogeneous network,
each a read-only ``float64`` array:

====  =======  ===========================================
name  shape    meaning
====  =======  ===========================================
A     (n, n)   state matrix
B     (n, m)   control input u (m inputs)
C     (p, n)   measured output y = C x (p outputs)
E     (n, w)   disturbance input w (w disturbance channels)
====  =======  ===========================================

Models come from four places, all through one validation helper, so every bad input is refused
with an :class:`~verify.core.errors.InputError` naming the field and what was expected:

* the built-ins (:func:`builtin_model`, :data:`BUILTIN_MODEL_NAMES`), among them the paper's
  own example ``paper``;
* matrices or a mapping (:meth:`AgentModel.from_matrices`, :meth:`AgentModel.from_dict`);
* files (:func:`~verify.systems.model_io.load_model`): TOML or JSON with keys ``name``, ``A``,
``B``, ``C``, ``E``
  (``C`` optional, meaning C = I), or ``.npz`` / MATLAB ``.mat`` archives holding arrays
  ``A``, ``B``, ``C`` (optional), ``E``;
* python-control (:meth:`AgentModel.from_statespace`, :meth:`AgentModel.to_statespace`).

The readers of the four file formats (and the hardening of the MATLAB reader) and
:func:`~verify.systems.model_io.load_model`, which resolves a name or a file, are in
:mod:`verify.systems.model_io`.
"""

from __future__ import annotations

import math
import numbers
import reprlib
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from verify.core.errors import InputError
from verify.systems.model_range import check_range

__all__ = [
    "AgentModel",
    "BUILTIN_MODEL_NAMES",
    "MODEL_FILE_SUFFIXES",
    "builtin_model",
]

#: File suffixes :func:`verify.systems.model_io.load_model` reads, in the order of the
#documentation.
MODEL_FILE_SUFFIXES = (".toml", ".json", ".npz", ".mat")

# No agent model needs more bytes than this, in a file or in one decompressed array; the limit
# bounds the memory a hostile or corrupt file can claim. The readers of verify.systems.model_io
# look it up here at each call (as verify.systems.model._MAX_BYTES), so it is set in one place.
_MAX_BYTES = 1 << 26

_MATRIX_KEYS = ("A", "B", "C", "E")
_ALL_KEYS = ("name",) + _MATRIX_KEYS
_REQUIRED_KEYS = ("A", "B", "E")
_MATRIX_EXAMPLE = "expected a 2-D matrix (nested lists), e.g. [[0], [1]]"

_short_repr = reprlib.Repr()
_short_repr.maxstring = 40
_short_repr.maxother = 40
_short_repr.maxlist = 4
_short_repr.maxtuple = 4
_short_repr.maxdict = 4
_short_repr.maxlevel = 2


def _brief(value: Any) -> str:
    """Return a short ``repr`` of ``value`` (never raising), for error messages."""
    try:
        return _short_repr.repr(value)
    except Exception:  # e.g. an int too long to print, or a broken __repr__
        return f"<{type(value).__name__}>"


def _clip(text: str, limit: int = 160) -> str:
    """Return ``text`` cut to ``limit`` characters, for quoting a library's error message."""
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _show(value: Any) -> str:
    """Return a short ``repr`` of ``value`` with its type, for error messages."""
    return f"{_brief(value)} ({type(value).__name__})"


# --------------------------------------------------------------------------- validation


def _field(origin: str | None, key: str | None = None) -> str:
    """Name the field of an error: ``model.A``, or ``model file m.toml: A`` for a file.

    Parameters
    ----------
    origin : str or None
        The file the model was read from, or None for a model given in Python.
    key : str or None
        The key (``name``, ``A``, ...), or None for the model as a whole.
    """
    if origin is None:
        return "model" if key is None else f"model.{key}"
    where = f"model file {origin}"
    return where if key is None else f"{where}: {key}"


def _entry(value: Any, field: str, i: int, j: int) -> float:
    """Return one matrix entry as a finite float, or raise InputError naming its position."""
    def refuse(shown: str) -> InputError:
        return InputError(field, f"expected finite real numbers, got {shown} "
                          f"at row {i + 1}, column {j + 1}")

    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise refuse(_show(value))
    try:
        number = float(value)
    except (OverflowError, ValueError, TypeError):
        raise refuse(_show(value)) from None
    if not math.isfinite(number):
        raise refuse(repr(number))
    return number


def _rows_of(value: Any, field: str) -> list[list[Any]]:
    """Split a nested-list matrix into its rows, refusing anything that is not 2-D."""
    if not isinstance(value, (list, tuple)):
        raise InputError(field, f"{_MATRIX_EXAMPLE}, got {_show(value)}")
    rows = []
    for i, row in enumerate(value):
        if isinstance(row, np.ndarray) and row.ndim == 1:
            row = row.tolist()
        if not isinstance(row, (list, tuple)):
            if not any(isinstance(r, (list, tuple, np.ndarray)) for r in value):
                raise InputError(field, f"{_MATRIX_EXAMPLE}, got a 1-D list of length "
                                 f"{len(value)}")
            raise InputError(field, f"{_MATRIX_EXAMPLE}, but row {i + 1} is {_show(row)}")
        rows.append(list(row))
    return rows


def _from_nested(value: Any, field: str) -> np.ndarray:
    """Turn nested lists (or an object array) into a float64 matrix, entry by entry."""
    rows = _rows_of(value, field)
    if not rows or not rows[0]:
        shape = f"{len(rows)}x{len(rows[0])}" if rows else "[]"
        raise InputError(field, f"expected a non-empty 2-D matrix (at least 1x1), got {shape}")
    width = len(rows[0])
    for i, row in enumerate(rows):
        if len(row) != width:
            raise InputError(
                field, f"expected rows of equal length (ragged): row 1 has {width} entries, "
                f"row {i + 1} has {len(row)}")
    return np.array([[_entry(x, field, i, j) for j, x in enumerate(row)]
                     for i, row in enumerate(rows)], dtype=np.float64)


def _from_ndarray(value: np.ndarray, field: str) -> np.ndarray:
    """Turn a numpy array into a float64 matrix, refusing non-real dtypes and non-2-D shapes."""
    if value.ndim != 2:
        raise InputError(field, f"{_MATRIX_EXAMPLE}, got an array of shape {value.shape}")
    if value.dtype.kind == "O":
        return _from_nested(value.tolist(), field)
    if value.dtype.kind not in "iuf":
        raise InputError(field, "expected finite real numbers, got an array of dtype "
                         f"{value.dtype}")
    if value.size == 0:
        raise InputError(field, "expected a non-empty 2-D matrix (at least 1x1), "
                         f"got {value.shape[0]}x{value.shape[1]}")
    with np.errstate(over="ignore"):
        matrix = value.astype(np.float64)
    bad = np.argwhere(~np.isfinite(matrix))
    if bad.size:
        i, j = bad[0]
        raise InputError(field, f"expected finite real numbers, got {float(matrix[i, j])!r} "
                         f"at row {i + 1}, column {j + 1}")
    return matrix


def _matrix(value: Any, field: str) -> np.ndarray:
    """Validate one matrix: a non-empty 2-D array of finite real numbers.

    Parameters
    ----------
    value : array_like
        Nested lists or tuples of real numbers, or a 2-D numpy array of a real dtype. Booleans,
        strings, None, complex numbers, NaN and inf are refused, and so are ragged rows, empty
        matrices and anything that is not 2-D (a 1-D list is never read as a column).
    field : str
        Field name for the error message.

    Returns
    -------
    numpy.ndarray
        A fresh, read-only float64 copy (negative zeros made positive).

    Raises
    ------
    InputError
        If ``value`` is not such a matrix.
    """
    if isinstance(value, np.ndarray):
        matrix = _from_ndarray(value, field)
    else:
        matrix = _from_nested(value, field)
    matrix = matrix + 0.0  # a fresh copy, and -0.0 becomes 0.0 (so equal models hash equally)
    matrix.flags.writeable = False
    return matrix


def _name(value: Any, field: str) -> str:
    """Validate a model name: a non-empty string."""
    if not isinstance(value, str) or not value.strip():
        raise InputError(field, f"expected a non-empty string, got {_show(value)}")
    return value


def _shapes(A: np.ndarray, B: np.ndarray, C: np.ndarray, E: np.ndarray,
            origin: str | None) -> None:
    """Check that A is square and that B, C, E agree with it."""
    n, cols = A.shape
    if n != cols:
        raise InputError(_field(origin, "A"), f"expected a square matrix, got {n}x{cols}")
    size = f"(A is {n}x{n})"
    for key, matrix, axis, what in (("B", B, 0, "rows"), ("C", C, 1, "columns"),
                                    ("E", E, 0, "rows")):
        if matrix.shape[axis] != n:
            raise InputError(_field(origin, key),
                             f"expected {n} {what} {size}, got {matrix.shape[axis]}")


def _validated(name: Any, A: Any, B: Any, C: Any, E: Any,
               origin: str | None = None) -> tuple[Any, ...]:
    """The one validation helper every constructor goes through.

    Parameters
    ----------
    name : str
        Model name.
    A, B, C, E : array_like
        The matrices; ``C`` may be None, meaning C = I_n.
    origin : str or None
        The file the data came from (it prefixes the field names), or None.

    Returns
    -------
    tuple
        ``(name, A, B, C, E)`` with read-only float64 matrices.

    Raises
    ------
    InputError
        Naming the first field that is wrong and what was expected.
    """
    name = _name(name, _field(origin, "name"))
    A = _matrix(A, _field(origin, "A"))
    B = _matrix(B, _field(origin, "B"))
    if C is None:
        C = np.eye(A.shape[0])
    C = _matrix(C, _field(origin, "C"))
    E = _matrix(E, _field(origin, "E"))
    _shapes(A, B, C, E, origin)
    for key, matrix in zip("ABCE", (A, B, C, E)):
        check_range(matrix, _field(origin, key))  # what float64 carries (model_range)
    return name, A, B, C, E


def _from_mapping(data: Any, default_name: str, origin: str | None) -> AgentModel:
    """Build a model from a mapping with keys name (optional), A, B, C (optional), E."""
    if not isinstance(data, Mapping):
        raise InputError(_field(origin), "expected a table/object with keys "
                         f"{', '.join(_ALL_KEYS)}, got {_show(data)}")
    for key in data:
        if key not in _ALL_KEYS:
            raise InputError(_field(origin), f"unknown key {_brief(key)} "
                             f"(expected {', '.join(_ALL_KEYS)})")
    for key in _REQUIRED_KEYS:
        if key not in data:
            raise InputError(_field(origin, key), "required key missing (expected a 2-D "
                             "matrix as nested lists)")
    fields = _validated(data.get("name", default_name), data["A"], data["B"],
                        data.get("C"), data["E"], origin)
    return AgentModel(*fields)


# --------------------------------------------------------------------------- the model


@dataclass(frozen=True)
class AgentModel:
    """One agent of the homogeneous network: x' = A x + B u + E w, y = C x.

    Constructing it directly validates the matrices like every other constructor
    (:meth:`from_matrices`, :meth:`from_dict`, :meth:`from_statespace`, :func:`load_model`)
    and stores read-only float64 copies. Two models are equal when their names and all four
    matrices are exactly equal; models are hashable.

    Parameters
    ----------
    name : str
        A non-empty name, used in reports.
    A : array_like, shape (n, n)
        State matrix.
    B : array_like, shape (n, m)
        Control input matrix.
    C : array_like, shape (p, n), or None
        Output matrix; None means C = I_n (full-state output).
    E : array_like, shape (n, w)
        Disturbance input matrix.

    Raises
    ------
    InputError
        If a matrix is not a non-empty 2-D array of finite reals, or the shapes disagree.
    """

    name: str
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    E: np.ndarray

    def __post_init__(self) -> None:
        fields = _validated(self.name, self.A, self.B, self.C, self.E)
        for key, value in zip(_ALL_KEYS, fields):
            object.__setattr__(self, key, value)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, AgentModel):
            return NotImplemented
        return self.name == other.name and all(
            np.array_equal(getattr(self, k), getattr(other, k)) for k in _MATRIX_KEYS)

    def __hash__(self) -> int:
        return hash((self.name,) + tuple(
            (getattr(self, k).shape, getattr(self, k).tobytes()) for k in _MATRIX_KEYS))

    def __reduce__(self) -> tuple[Any, ...]:
        # pickle and copy go through the constructor, so the copies are validated and read-only
        return (AgentModel, (self.name, self.A, self.B, self.C, self.E))

    @property
    def n(self) -> int:
        """Number of states (A is n x n)."""
        return self.A.shape[0]

    @property
    def m(self) -> int:
        """Number of control inputs u (B is n x m)."""
        return self.B.shape[1]

    @property
    def p(self) -> int:
        """Number of measured outputs y (C is p x n)."""
        return self.C.shape[0]

    @property
    def w(self) -> int:
        """Number of disturbance inputs, the dimension of w as in the paper (E is n x w)."""
        return self.E.shape[1]

    @classmethod
    def from_matrices(cls, A: Any, B: Any, C: Any = None, E: Any = None,
                      name: str = "custom") -> AgentModel:
        """Build a validated model from its matrices.

        Parameters
        ----------
        A, B : array_like
            State and input matrices, (n, n) and (n, m).
        C : array_like, optional
            Output matrix (p, n); omitted, C = I_n (full-state output).
        E : array_like
            Disturbance matrix (n, w). Required (it has no default, as in the file format:
            pass ``E=B`` for the paper's setting); the keyword form only lets ``C`` be skipped.
        name : str, optional
            Model name, ``"custom"`` by default.

        Returns
        -------
        AgentModel

        Raises
        ------
        InputError
            If E is missing or any matrix is invalid (field ``model.A`` ... ``model.E``).
        """
        if E is None:
            raise InputError("model.E", "required (expected a 2-D matrix, e.g. E=B)")
        return cls(*_validated(name, A, B, C, E))

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], name: str | None = None) -> AgentModel:
        """Build a validated model from a mapping, as read from a TOML or JSON model file.

        Parameters
        ----------
        data : mapping
            Keys ``name`` (optional), ``A``, ``B``, ``C`` (optional: C = I), ``E``; the
            matrices as nested lists of numbers (or 2-D arrays). Any other key is refused.
        name : str, optional
            The name to use when ``data`` has no ``name`` key (``"custom"`` if None). A
            ``name`` in ``data`` wins.

        Returns
        -------
        AgentModel

        Raises
        ------
        InputError
            For a non-mapping, an unknown or missing key, or an invalid value.
        """
        return _from_mapping(data, "custom" if name is None else name, None)

    def to_dict(self) -> dict[str, Any]:
        """Return ``{"name", "A", "B", "C", "E"}`` with nested lists of floats (JSON-ready).

        :meth:`from_dict` of the result gives back an equal model.
        """
        return {"name": self.name, **{k: getattr(self, k).tolist() for k in _MATRIX_KEYS}}

    def with_full_state(self) -> AgentModel:
        """Return the same model with C = I_n (and the same name).

        Protocol 1 (full-state coupling) always uses C := I, whatever C the model has.
        """
        return AgentModel(self.name, self.A, self.B, np.eye(self.n), self.E)

    def to_statespace(self) -> Any:
        """Return the model as a continuous-time ``control.StateSpace``.

        The system is ``(A, [B E], C, 0)``: its inputs are u (the first m, labelled
        ``u[i]``) then w (the last w, labelled ``w[j]``); its name is the model's.

        Raises
        ------
        InputError
            If python-control is not installed.
        """
        control = _import_control()
        inputs = [f"u[{i}]" for i in range(self.m)] + [f"w[{j}]" for j in range(self.w)]
        return control.StateSpace(self.A, np.hstack([self.B, self.E]), self.C,
                                  np.zeros((self.p, self.m + self.w)), name=self.name,
                                  inputs=inputs)

    @classmethod
    def from_statespace(cls, sys: Any, m: int | None, name: str | None = None) -> AgentModel:
        """Build a model from a continuous-time ``control.StateSpace`` ``(A, [B E], C, 0)``.

        Parameters
        ----------
        sys : control.StateSpace
            Continuous-time (``dt`` 0 or None) with zero feedthrough D.
        m : int or None
            Number of control inputs: the first m inputs are u, the other ones (at least one)
            are the disturbances w. ``None``: every input is u and the disturbance enters
            where the control does (E = B, as in the paper's example).
        name : str, optional
            Model name; by default the system's name.

        Returns
        -------
        AgentModel

        Raises
        ------
        InputError
            If python-control is missing, ``sys`` is not such a system, ``m`` is out of
            range, or D is not zero.
        """
        control = _import_control()
        if not isinstance(sys, control.StateSpace):
            raise InputError("model", f"expected a control.StateSpace, got {_show(sys)}")
        if sys.isdtime(strict=True):
            raise InputError("model", f"expected a continuous-time system, got dt = {sys.dt!r}")
        inputs = sys.B.shape[1]
        if m is not None and inputs < 2:
            raise InputError("m", f"the system has {inputs} input, which cannot be split into "
                             f"u and w: give m=None (every input is u, and E = B), got "
                             f"{_show(m)}")
        if m is not None and (isinstance(m, bool) or not isinstance(m, numbers.Integral)
                              or not 1 <= m < inputs):
            raise InputError("m", f"expected an integer 1 <= m <= {inputs - 1} (the first m of "
                             f"the {inputs} inputs are u, the rest w), got {_show(m)}")
        D = np.asarray(sys.D, dtype=np.float64)
        if D.size and not np.all(D == 0):
            raise InputError("model.D", "expected a zero feedthrough (y = C x), got "
                             f"max |D_ij| = {float(np.max(np.abs(D))):g}")
        name = name if name is not None else (getattr(sys, "name", None) or "custom")
        B_all = np.asarray(sys.B)
        B, E = (B_all, B_all) if m is None else (B_all[:, :int(m)], B_all[:, int(m):])
        return cls(*_validated(name, np.asarray(sys.A), B, np.asarray(sys.C), E))


def _import_control() -> Any:
    """Import python-control (an optional dependency), or raise InputError."""
    try:
        import control
    except ImportError:
        raise InputError("model", "python-control is not installed "
                         "(pip install control)") from None
    return control


# --------------------------------------------------------------------------- built-ins


def _paper() -> AgentModel:
    """The paper's numerical example: triple integrator, B = E = e3, C = e1."""
    return AgentModel("paper", [[0, 1, 0], [0, 0, 1], [0, 0, 0]], [[0], [0], [1]],
                      [[1, 0, 0]], [[0], [0], [1]])


def _double_integrator() -> AgentModel:
    """Double integrator, position measured: B = E = e2, C = e1."""
    return AgentModel("double-integrator", [[0, 1], [0, 0]], [[0], [1]], [[1, 0]],
                      [[0], [1]])


def _oscillator() -> AgentModel:
    """Harmonic oscillator (eigenvalues +-i), B = E = e2, C = e1."""
    return AgentModel("oscillator", [[0, 1], [-1, 0]], [[0], [1]], [[1, 0]], [[0], [1]])


def _mimo4() -> AgentModel:
    """Oscillator driven by a double integrator; 2 inputs, 2 outputs, one zero at s = -1."""
    A = [[0, 1, 0, 0], [-1, 0, 1, 0], [0, 0, 0, 1], [0, 0, 0, 0]]
    B = [[0, 0], [1, 0], [0, 0], [0, 1]]
    C = [[1, 0, 0, 0], [0, 0, 1, 1]]
    return AgentModel("mimo4", A, B, C, B)


_BUILTINS = {
    "paper": _paper,
    "double-integrator": _double_integrator,
    "mimo4": _mimo4,
    "oscillator": _oscillator,
}

#: Names accepted by :func:`builtin_model` (and by ``--model``).
BUILTIN_MODEL_NAMES = tuple(_BUILTINS)


def builtin_model(name: str) -> AgentModel:
    """Return a built-in model.

    All satisfy the paper's conditions: (A, B) stabilizable, (C, A) detectable, eig(A) in the
    closed left half plane, im E in im B (E = B), and (A, E, C, 0) left invertible and minimum
    phase.

    ``paper``
        The paper's example: A the 3x3 triple integrator, B = E = e3, C = e1 = [[1, 0, 0]].
    ``double-integrator``
        A = [[0, 1], [0, 0]], B = E = [[0], [1]], C = [[1, 0]].
    ``mimo4``
        4 states, 2 inputs, 2 outputs: a harmonic oscillator (x1, x2) whose velocity is driven
        by u1 and by the position x3 of a double integrator (x3, x4) driven by u2.
        A = [[0, 1, 0, 0], [-1, 0, 1, 0], [0, 0, 0, 1], [0, 0, 0, 0]] (eigenvalues +-i, 0, 0),
        B = E = [[0, 0], [1, 0], [0, 0], [0, 1]], C = [[1, 0, 0, 0], [0, 0, 1, 1]]. Its
        transfer matrix is [[1/(s^2+1), 1/(s^2 (s^2+1))], [0, (s+1)/s^2]]: controllable,
        observable, left invertible, with one invariant zero, at s = -1.
    ``oscillator``
        Harmonic oscillator A = [[0, 1], [-1, 0]] (eigenvalues +-i, on the imaginary axis),
        B = E = [[0], [1]], C = [[1, 0]].

    Parameters
    ----------
    name : str
        One of :data:`BUILTIN_MODEL_NAMES`.

    Returns
    -------
    AgentModel

    Raises
    ------
    InputError
        For an unknown name (field ``model``).
    """
    factory = _BUILTINS.get(name) if isinstance(name, str) else None
    if factory is None:
        raise InputError("model", f"unknown model {_brief(name)} (expected a built-in "
                         f"name {', '.join(BUILTIN_MODEL_NAMES)}, or a file "
                         f"{'/'.join(MODEL_FILE_SUFFIXES)})")
    return factory()


def is_builtin(model: AgentModel, name: str) -> bool:
    """True when ``model`` holds the matrices of the built-in model ``name`` (one of
    :data:`BUILTIN_MODEL_NAMES`) exactly, whatever it is called: ``is_builtin(m, "paper")``
    asks whether m is the paper's example."""
    ref = builtin_model(name)
    return all(getattr(model, k).shape == getattr(ref, k).shape
               and np.array_equal(getattr(model, k), getattr(ref, k)) for k in "ABCE")
