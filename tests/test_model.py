"""Tests of verify.systems.model: the agent model, its built-ins, file loading and
python-control."""

import copy
import io
import json
import math
import pickle
import struct
import subprocess
import sys
from pathlib import Path

import control
import numpy as np
import pytest
import scipy.io
import scipy.linalg
import scipy.sparse
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from verify.core.errors import InputError
from verify.systems.model import (BUILTIN_MODEL_NAMES, MODEL_FILE_SUFFIXES, AgentModel,
                                  builtin_model)
from verify.systems.model_io import load_model
import verify
from verify.systems.model_range import ENTRY_MAX, ENTRY_MIN

DATA = Path(__file__).parent / "data" / "models"
PAPER = dict(A=[[0, 1, 0], [0, 0, 1], [0, 0, 0]], B=[[0], [0], [1]], C=[[1, 0, 0]],
             E=[[0], [0], [1]])
SMALL = dict(A=[[0, 1], [0, 0]], B=[[0], [1]], C=[[1, 0]], E=[[0], [1]])
FUZZ = settings(max_examples=200, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


def raises_for(field, *args, call=AgentModel.from_dict, match=None):
    """Assert that call(*args) raises InputError whose field is `field`; return the error."""
    with pytest.raises(InputError) as info:
        call(*args)
    assert info.value.field == field
    assert str(info.value).startswith(f"{field}: ")
    if match is not None:
        assert match in str(info.value), str(info.value)
    return info.value


def assert_same_matrices(a, b):
    for key in "ABCE":
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key))


# --------------------------------------------------------------------------- system theory


def pbh_rank_ok(A, M, axis):
    """PBH test at every eigenvalue of A with Re >= 0: rank [A - sI, M] (or stacked) = n."""
    n = A.shape[0]
    for s in np.linalg.eigvals(A):
        if s.real >= -1e-9:
            block = np.hstack([A - s * np.eye(n), M]) if axis == 1 else np.vstack(
                [A - s * np.eye(n), M])
            if np.linalg.matrix_rank(block, tol=1e-9) < n:
                return False
    return True


def rosenbrock(A, B, C):
    """Pencil (M, N) with M - sN = [[A - sI, B], [C, 0]]."""
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    M = np.block([[A, B], [C, np.zeros((p, m))]])
    N = np.block([[np.eye(n), np.zeros((n, m))], [np.zeros((p, n + m))]])
    return M, N


def invariant_zeros(A, B, C):
    """Finite generalized eigenvalues of the (square) Rosenbrock pencil."""
    M, N = rosenbrock(A, B, C)
    alpha, beta = scipy.linalg.eigvals(M, N, homogeneous_eigvals=True)
    finite = np.abs(beta) > 1e-9 * np.maximum(np.abs(alpha), 1.0)
    return alpha[finite] / beta[finite]


def normal_rank(A, B, C, seed=0):
    """Rank of the Rosenbrock matrix at a random complex point (its normal rank, a.s.)."""
    rng = np.random.default_rng(seed)
    M, N = rosenbrock(A, B, C)
    s = complex(*rng.normal(size=2))
    return np.linalg.matrix_rank(M - s * N)


# --------------------------------------------------------------------------- built-ins


def test_paper_model_exact():
    model = builtin_model("paper")
    assert model.name == "paper"
    for key, value in PAPER.items():
        np.testing.assert_array_equal(getattr(model, key), np.array(value, dtype=float))
    assert (model.n, model.m, model.p, model.w) == (3, 1, 1, 1)


@pytest.mark.parametrize("name, shape", [("paper", (3, 1, 1, 1)),
                                         ("double-integrator", (2, 1, 1, 1)),
                                         ("mimo4", (4, 2, 2, 2)), ("oscillator", (2, 1, 1, 1))])
def test_builtin_shapes(name, shape):
    model = builtin_model(name)
    assert model.name == name
    assert (model.n, model.m, model.p, model.w) == shape
    assert model.A.shape == (model.n, model.n) and model.B.shape == (model.n, model.m)
    assert model.C.shape == (model.p, model.n) and model.E.shape == (model.n, model.w)
    for key in "ABCE":
        assert getattr(model, key).dtype == np.float64


def test_builtin_names_listed():
    assert BUILTIN_MODEL_NAMES == ("paper", "double-integrator", "mimo4", "oscillator")


def test_other_builtins_exact():
    di, osc = builtin_model("double-integrator"), builtin_model("oscillator")
    np.testing.assert_array_equal(di.A, [[0, 1], [0, 0]])
    np.testing.assert_array_equal(osc.A, [[0, 1], [-1, 0]])
    for model in (di, osc):
        np.testing.assert_array_equal(model.B, [[0], [1]])
        np.testing.assert_array_equal(model.E, [[0], [1]])
        np.testing.assert_array_equal(model.C, [[1, 0]])
    np.testing.assert_allclose(sorted(np.linalg.eigvals(osc.A).imag), [-1, 1])


@pytest.mark.parametrize("name", BUILTIN_MODEL_NAMES)
def test_builtin_satisfies_paper_conditions(name):
    model = builtin_model(name)
    A, B, C, E = model.A, model.B, model.C, model.E
    assert pbh_rank_ok(A, B, axis=1), "(A, B) not stabilizable"
    assert pbh_rank_ok(A, C, axis=0), "(C, A) not detectable"
    assert np.all(np.linalg.eigvals(A).real <= 1e-12), "eig(A) not in the closed LHP"
    rank_B = np.linalg.matrix_rank(B)
    assert rank_B == model.m and np.linalg.matrix_rank(np.hstack([B, E])) == rank_B
    X = np.linalg.pinv(B) @ E
    np.testing.assert_allclose(B @ X, E, atol=1e-12)  # im E in im B
    assert model.p == model.w  # square (A, E, C): the Rosenbrock pencil is square
    assert np.all(invariant_zeros(A, E, C).real < 0), "(A, E, C) not minimum phase"
    assert normal_rank(A, E, C) == model.n + model.w, "(A, E, C) not left invertible"


def test_mimo4_has_its_documented_zero_and_eigenvalues():
    model = builtin_model("mimo4")
    zeros = invariant_zeros(model.A, model.B, model.C)
    np.testing.assert_allclose(zeros, [-1.0], atol=1e-9)
    eig = np.sort_complex(np.linalg.eigvals(model.A))
    np.testing.assert_allclose(eig, [-1j, 0, 0, 1j], atol=1e-7)
    ctrb = np.hstack([np.linalg.matrix_power(model.A, k) @ model.B for k in range(4)])
    obsv = np.vstack([model.C @ np.linalg.matrix_power(model.A, k) for k in range(4)])
    assert np.linalg.matrix_rank(ctrb) == 4 and np.linalg.matrix_rank(obsv) == 4


def test_rosenbrock_helpers_detect_bad_models():
    # the helpers must be able to fail: a non-minimum-phase and a non-left-invertible system
    A, B = np.array([[0.0, 1], [0, 0]]), np.array([[0.0], [1]])
    assert np.allclose(invariant_zeros(A, B, np.array([[-1.0, 1]])), [1.0])
    assert normal_rank(A, B, np.zeros((1, 2))) < 3


def test_unknown_builtin():
    error = raises_for("model", "x", call=builtin_model)
    assert "unknown model 'x'" in str(error)
    for name in BUILTIN_MODEL_NAMES:
        assert name in str(error)
    raises_for("model", 3, call=builtin_model)
    raises_for("model", "nope", call=load_model, match="unknown model 'nope'")
    raises_for("model", "", call=load_model)


# --------------------------------------------------------------------------- the dataclass


def test_arrays_are_read_only_copies():
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    model = AgentModel.from_matrices(A, SMALL["B"], E=SMALL["E"])
    A[0, 1] = 5.0
    assert model.A[0, 1] == 1.0
    for key in "ABCE":
        with pytest.raises(ValueError):
            getattr(model, key)[0, 0] = 1.0
    with pytest.raises(AttributeError):
        model.name = "other"


def test_direct_construction_validates():
    model = AgentModel("m", **SMALL)
    assert model == AgentModel.from_dict(dict(SMALL, name="m"))
    raises_for("model.C", "m", SMALL["A"], SMALL["B"], [[1, 0, 0]], SMALL["E"],
               call=AgentModel)
    raises_for("model.name", "", SMALL["A"], SMALL["B"], SMALL["C"], SMALL["E"],
               call=AgentModel)


def test_pickle_and_copy_keep_arrays_read_only():
    model = builtin_model("mimo4")
    for clone in (pickle.loads(pickle.dumps(model)), copy.deepcopy(model), copy.copy(model)):
        assert clone == model
        assert not any(getattr(clone, key).flags.writeable for key in "ABCE")


def test_equality_and_hash():
    a = builtin_model("paper")
    b = AgentModel.from_matrices(**PAPER, name="paper")
    assert a == b and hash(a) == hash(b)
    c = AgentModel.from_matrices(**dict(PAPER, A=[[-0.0, 1, 0], [0, 0, 1], [0, 0, 0]]),
                                 name="paper")
    assert a == c and hash(a) == hash(c)
    assert a != builtin_model("double-integrator") and a != "paper"
    assert AgentModel.from_matrices(**PAPER, name="other") != a
    assert len({a, b, c}) == 1


def test_from_matrices_defaults_and_types():
    model = AgentModel.from_matrices(np.array([[0, 1], [0, 0]]), ((0,), (1,)),
                                     E=[[np.float32(0)], [np.int64(1)]])
    assert model.name == "custom"
    np.testing.assert_array_equal(model.C, np.eye(2))
    assert model.p == 2 and model.C.dtype == np.float64
    raises_for("model.E", SMALL["A"], SMALL["B"], call=AgentModel.from_matrices)
    raises_for("model.name", SMALL["A"], SMALL["B"], None, SMALL["E"], 7,
               call=AgentModel.from_matrices)


def test_to_dict_is_json_ready_and_round_trips():
    for name in BUILTIN_MODEL_NAMES:
        model = builtin_model(name)
        data = model.to_dict()
        assert set(data) == {"name", "A", "B", "C", "E"}
        assert all(type(x) is float for key in "ABCE" for row in data[key] for x in row)
        assert AgentModel.from_dict(json.loads(json.dumps(data))) == model


def test_with_full_state():
    model = builtin_model("paper")
    full = model.with_full_state()
    np.testing.assert_array_equal(full.C, np.eye(3))
    assert full.name == model.name and full.p == 3
    for key in "ABE":
        np.testing.assert_array_equal(getattr(full, key), getattr(model, key))
    assert full.with_full_state() == full


def test_from_dict_name_default_and_override():
    assert AgentModel.from_dict(SMALL).name == "custom"
    assert AgentModel.from_dict(SMALL, name="given").name == "given"
    assert AgentModel.from_dict(dict(SMALL, name="inside"), name="given").name == "inside"
    no_c = {k: v for k, v in SMALL.items() if k != "C"}
    np.testing.assert_array_equal(AgentModel.from_dict(no_c).C, np.eye(2))


def test_numpy_array_inputs():
    model = AgentModel.from_dict({k: np.array(v, dtype=np.int8) for k, v in SMALL.items()})
    assert_same_matrices(model, AgentModel.from_dict(SMALL))
    objects = np.empty((1, 1), dtype=object)
    objects[0, 0] = 2
    assert AgentModel.from_dict(dict(A=objects, B=[[1]], E=[[1]])).A[0, 0] == 2.0
    objects[0, 0] = "2"
    raises_for("model.A", dict(A=objects, B=[[1]], E=[[1]]))
    rows_as_arrays = [np.array([0.0, 1.0]), np.array([0.0, 0.0])]
    assert AgentModel.from_dict(dict(SMALL, A=rows_as_arrays)).A[0, 1] == 1.0


# --------------------------------------------------------------------------- bad input


BAD_MATRICES = [
    # (key, value, words the message must contain)
    ("A", [[0, 1, 0], [0, 0, 1]], "square"),
    ("A", [[0, 1], [0, 0], [1, 1]], "square"),
    ("B", [[0], [0]], "expected 3 rows (A is 3x3), got 2"),
    ("B", [[0], [0], [1], [1]], "expected 3 rows"),
    ("C", [[1, 0]], "expected 3 columns (A is 3x3), got 2"),
    ("E", [[0], [1]], "expected 3 rows"),
    ("A", [[0, 1, 0], [0, math.nan, 1], [0, 0, 0]], "nan at row 2, column 2"),
    ("B", [[0], [math.inf], [1]], "inf at row 2, column 1"),
    ("C", [[-math.inf, 0, 0]], "-inf"),
    ("E", [[0], ["1"], [1]], "'1' (str) at row 2, column 1"),
    ("A", [[0, 1, 0], [0, 0, True], [0, 0, 0]], "True (bool)"),
    ("B", [[0], [None], [1]], "None (NoneType)"),
    ("C", [[1j, 0, 0]], "complex"),
    ("E", [[0], [0], [1 + 0j]], "complex"),
    ("A", [[0, 1, 0], [0, 0], [0, 0, 0]], "ragged"),
    ("B", [], "non-empty"),
    ("B", [[], [], []], "non-empty"),
    ("E", np.zeros((3, 0)), "non-empty"),
    ("B", [0, 0, 1], "expected a 2-D matrix (nested lists), e.g. [[0], [1]]"),
    ("E", np.array([0.0, 0.0, 1.0]), "2-D matrix"),
    ("A", np.zeros((3, 3, 1)), "2-D matrix"),
    ("B", [[0], 0, [1]], "row 2"),
    ("A", 5, "2-D matrix"),
    ("A", None, "2-D matrix"),
    ("A", "[[0]]", "2-D matrix"),
    ("C", {"a": 1}, "2-D matrix"),
    ("A", [[[0], [1], [0]], [0, 0, 1], [0, 0, 0]], "row 1, column 1"),
    ("A", np.array([[True, False, False]] * 3), "bool"),
    ("B", np.array([[1j], [0], [0]]), "complex"),
    ("B", np.array([["a"], ["b"], ["c"]]), "dtype"),
    ("E", np.array([[0.0], [np.nan], [1.0]]), "nan at row 2, column 1"),
    ("A", [[10 ** 400, 0, 0], [0, 0, 1], [0, 0, 0]], "finite"),
    ("A", [[0, 1, 0], [0, 0, 1], [0, 0, 10 ** 5000]], "finite"),
]


@pytest.mark.parametrize("key, value, words", BAD_MATRICES)
def test_bad_matrix_refused(key, value, words):
    raises_for(f"model.{key}", dict(PAPER, **{key: value}), match=words)


def _as_json(key, value):
    """The PAPER model with `key` replaced by `value`, as JSON text (None if not JSON-able)."""
    value = value.tolist() if isinstance(value, np.ndarray) else value
    try:
        return json.dumps(dict(PAPER, **{key: value}))
    except (ValueError, TypeError):  # complex numbers, ints too long to print
        return None


@pytest.mark.parametrize("key, text", [(key, _as_json(key, value))
                                       for key, value, _ in BAD_MATRICES
                                       if _as_json(key, value) is not None])
def test_bad_matrix_refused_in_file_names_the_file(tmp_path, key, text):
    path = tmp_path / "m.json"
    path.write_text(text)
    with pytest.raises(InputError) as info:
        load_model(str(path))
    assert info.value.field == f"model file {path}: {key}", str(info.value)


def test_example_message_format():
    error = raises_for("model.B", dict(PAPER, B=[[0], [1]]))
    assert str(error) == "model.B: expected 3 rows (A is 3x3), got 2"


@pytest.mark.parametrize("name", ["", "   ", 3, None, ["a"], True])
def test_bad_name(name):
    raises_for("model.name", dict(PAPER, name=name), match="non-empty string")


def test_unknown_key():
    error = raises_for("model", dict(PAPER, F=[[1]]))
    assert str(error) == "model: unknown key 'F' (expected name, A, B, C, E)"
    raises_for("model", dict(PAPER, **{"a": 1}), match="unknown key 'a'")
    raises_for("model", {**PAPER, 1: 2}, match="unknown key 1")


@pytest.mark.parametrize("key", ["A", "B", "E"])
def test_missing_required_key(key):
    data = {k: v for k, v in PAPER.items() if k != key}
    raises_for(f"model.{key}", data, match="required")


@pytest.mark.parametrize("data", [None, [], [[0]], "paper", 3, (PAPER,)])
def test_not_a_mapping(data):
    raises_for("model", data, match="expected a table")


# --------------------------------------------------------------------------- files


def write_model(path, data):
    """Write `data` (a to_dict()-like mapping) in the format named by path's suffix."""
    suffix = path.suffix
    if suffix == ".toml":
        path.write_text(tomli_w.dumps(data))
    elif suffix == ".json":
        path.write_text(json.dumps(data))
    elif suffix == ".npz":
        np.savez(path, **{k: np.asarray(v) for k, v in data.items()})
    else:
        scipy.io.savemat(path, data)
    return str(path)


@pytest.mark.parametrize("suffix", MODEL_FILE_SUFFIXES)
@pytest.mark.parametrize("name", BUILTIN_MODEL_NAMES)
def test_file_round_trip(tmp_path, suffix, name):
    model = builtin_model(name)
    loaded = load_model(write_model(tmp_path / f"saved{suffix}", model.to_dict()))
    assert loaded == model


@pytest.mark.parametrize("suffix", MODEL_FILE_SUFFIXES)
def test_file_without_c_and_name(tmp_path, suffix):
    data = {k: v for k, v in builtin_model("paper").to_dict().items() if k in "ABE"}
    loaded = load_model(write_model(tmp_path / f"agent-7{suffix}", data))
    assert loaded.name == "agent-7"
    np.testing.assert_array_equal(loaded.C, np.eye(3))
    np.testing.assert_array_equal(loaded.B, [[0], [0], [1]])


def test_random_model_file_round_trip(tmp_path):
    rng = np.random.default_rng(1)
    model = AgentModel.from_matrices(rng.normal(size=(5, 5)), rng.normal(size=(5, 2)),
                                     rng.normal(size=(3, 5)), rng.normal(size=(5, 4)), "rnd")
    for suffix in MODEL_FILE_SUFFIXES:
        assert load_model(write_model(tmp_path / f"r{suffix}", model.to_dict())) == model


def test_fixture_files():
    assert load_model(str(DATA / "paper.toml")) == builtin_model("paper")
    loaded = load_model(DATA / "full-state-double-integrator.json")
    expected = AgentModel("full-state-double-integrator", SMALL["A"], SMALL["B"], np.eye(2),
                          SMALL["E"])
    assert loaded == expected


def test_uppercase_suffix(tmp_path):
    spec = write_model(tmp_path / "m.json", builtin_model("paper").to_dict())
    upper = Path(spec).with_name("M.JSON")
    Path(spec).rename(upper)
    assert load_model(str(upper)).name == "paper"


def test_builtin_name_wins_over_same_named_directory(tmp_path, monkeypatch):
    (tmp_path / "paper").mkdir()
    monkeypatch.chdir(tmp_path)
    assert load_model("paper") == builtin_model("paper")


def test_missing_file(tmp_path):
    raises_for("model", "x.toml", call=load_model, match="no such file 'x.toml'")
    for suffix in MODEL_FILE_SUFFIXES:
        raises_for("model", str(tmp_path / f"nope{suffix}"), call=load_model,
                   match="no such file")


def test_directory_and_unsupported_suffix(tmp_path):
    (tmp_path / "d.toml").mkdir()
    raises_for("model", str(tmp_path / "d.toml"), call=load_model, match="not a file")
    other = tmp_path / "m.txt"
    other.write_text("A = [[0]]")
    raises_for("model", str(other), call=load_model, match="unsupported file type '.txt'")
    raises_for("model", 3, call=load_model, match="built-in name or a file path")


CORRUPT = [
    (".toml", b"A = [[0, 1], [0, 0]\nB = ", "valid TOML"),
    (".toml", b"\xff\xfe\x00A = 1", "UTF-8"),
    (".json", b'{"A": [[0, 1], [0, 0]], ', "valid JSON"),
    (".json", b"\xff\xfe\xfd", "JSON"),
    (".json", b"[" * 100000, "JSON"),
    (".npz", b"not a zip archive at all", "valid .npz"),
    (".npz", b"PK\x03\x04garbage", "valid .npz"),
    (".mat", b"definitely not MATLAB", "valid MATLAB .mat"),
    (".mat", b"MATLAB 5.0 MAT-file" + b"\x00" * 200, "valid MATLAB .mat"),
    (".mat", b"", "valid MATLAB .mat"),
    (".npz", b"", "valid .npz"),
]


@pytest.mark.parametrize("suffix, content, words", CORRUPT)
def test_corrupt_file(tmp_path, suffix, content, words):
    path = tmp_path / f"bad{suffix}"
    path.write_bytes(content)
    raises_for(f"model file {path}", str(path), call=load_model, match=words)


@pytest.mark.parametrize("suffix", MODEL_FILE_SUFFIXES)
def test_truncated_file(tmp_path, suffix):
    path = Path(write_model(tmp_path / f"t{suffix}", builtin_model("mimo4").to_dict()))
    raw = path.read_bytes()
    path.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(InputError) as info:
        load_model(str(path))
    assert str(info.value).startswith(f"model file {path}")


def test_file_content_errors_name_the_file(tmp_path):
    path = tmp_path / "m.toml"
    path.write_text(tomli_w.dumps(dict(PAPER, B=[[0], [1]])))
    error = raises_for(f"model file {path}: B", str(path), call=load_model)
    assert str(error) == f"model file {path}: B: expected 3 rows (A is 3x3), got 2"
    path.write_text('A = [[0, nan], [0, 0]]\nB = [[0], [1]]\nE = [[0], [1]]\n')
    raises_for(f"model file {path}: A", str(path), call=load_model, match="nan")
    path.write_text('A = [[0, 1], [0, 0]]\nB = [[0], [1]]\nE = [[0], [1]]\nF = 1\n')
    raises_for(f"model file {path}", str(path), call=load_model, match="unknown key 'F'")
    path.write_text('A = [[0, 1], [0, 0]]\nB = [[0], [1]]\n')
    raises_for(f"model file {path}: E", str(path), call=load_model, match="required")
    path.write_text('name = 5\nA = [[0, 1], [0, 0]]\nB = [[0], [1]]\nE = [[0], [1]]\n')
    raises_for(f"model file {path}: name", str(path), call=load_model)
    path.write_text('A = [[0, 1], [0, 0]]\nB = [[0], [1]]\nE = [[1979-05-27], [1]]\n')
    raises_for(f"model file {path}: E", str(path), call=load_model, match="date")


def test_json_specifics(tmp_path):
    path = tmp_path / "m.json"
    path.write_text('{"A": [[NaN]], "B": [[1]], "E": [[1]]}')
    raises_for(f"model file {path}: A", str(path), call=load_model, match="nan")
    path.write_text('{"A": [[Infinity]], "B": [[1]], "E": [[1]]}')
    raises_for(f"model file {path}: A", str(path), call=load_model, match="inf")
    path.write_text('[[0]]')
    raises_for(f"model file {path}", str(path), call=load_model, match="expected a table")


def test_npz_specifics(tmp_path):
    path = tmp_path / "m.npz"
    np.savez(path, A=np.zeros((3, 3)), B=np.array([0.0, 0.0, 1.0]), E=np.zeros((3, 1)))
    raises_for(f"model file {path}: B", str(path), call=load_model, match="2-D matrix")
    np.savez(path, A=np.zeros((1, 1)), B=np.ones((1, 1)), E=np.ones((1, 1)), name="named")
    assert load_model(str(path)).name == "named"
    np.savez(path, A=np.zeros((1, 1)), B=np.ones((1, 1)), E=np.ones((1, 1)),
             extra=np.ones(1))
    raises_for(f"model file {path}", str(path), call=load_model, match="unknown key 'extra'")
    objects = np.empty((1, 1), dtype=object)
    np.savez(path, A=objects, B=np.ones((1, 1)), E=np.ones((1, 1)))  # needs pickle to load
    raises_for(f"model file {path}", str(path), call=load_model, match="valid .npz")
    single = tmp_path / "single.npy"
    np.save(single, np.zeros((2, 2)))
    disguised = tmp_path / "single.npz"
    single.rename(disguised)
    raises_for(f"model file {disguised}", str(disguised), call=load_model,
               match="single .npy array")


def test_mat_specifics(tmp_path):
    path = tmp_path / "m.mat"
    scipy.io.savemat(path, dict(A=np.zeros((2, 2)), B=np.array([[0], [1j]]), E=[[0], [1]]))
    raises_for(f"model file {path}: B", str(path), call=load_model, match="complex")
    scipy.io.savemat(path, dict(A=[[0.0, 1], [0, 0]], B=[[0], [1]], E=[[0], [1]],
                                C=[[True, False]]))
    loaded = load_model(str(path))  # MATLAB logicals come back as uint8
    np.testing.assert_array_equal(loaded.C, [[1, 0]])
    scipy.io.savemat(path, dict(A=scipy.sparse.csc_matrix(np.eye(2)), B=[[0], [1]],
                                E=[[0], [1]]))
    np.testing.assert_array_equal(load_model(str(path)).A, np.eye(2))
    scipy.io.savemat(path, dict(A=[[0.0]], B=[[1.0]], E={"x": 1}))  # a struct
    raises_for(f"model file {path}", str(path), call=load_model, match="unsupported MATLAB class")
    scipy.io.savemat(path, dict(A=[[0.0]], B=[[1.0]], E=np.array([[1.0]], dtype=object)))
    raises_for(f"model file {path}", str(path), call=load_model, match="unsupported MATLAB class")
    scipy.io.savemat(path, dict(A=np.ones((1, 1, 2)), B=[[1.0]], E=[[1.0]]))
    raises_for(f"model file {path}", str(path), call=load_model, match="2-D")
    scipy.io.savemat(path, dict(A=[[0.0]], B=[[1.0]], E=[[1.0]]), format="4")
    assert load_model(str(path)).A.shape == (1, 1)
    scipy.io.savemat(path, dict(A=[[0.0]], B=[[1.0]], E=[[1.0]], name=["ab", "cd"]))
    raises_for(f"model file {path}: name", str(path), call=load_model)


def test_size_limits(tmp_path, monkeypatch):
    import verify.systems.model

    big = tmp_path / "big.json"
    with big.open("wb") as handle:
        handle.truncate(verify.systems.model._MAX_BYTES + 1)  # sparse file: nothing is written
    raises_for(f"model file {big}", str(big), call=load_model, match="at most")
    bomb = tmp_path / "bomb.npz"  # small file, large arrays once decompressed
    np.savez_compressed(bomb, A=np.zeros((60, 60)), B=np.zeros((60, 1)), E=np.zeros((60, 1)))
    limit = bomb.stat().st_size + 1
    assert limit < 60 * 60 * 8
    monkeypatch.setattr(verify.systems.model, "_MAX_BYTES", limit)
    raises_for(f"model file {bomb}", str(bomb), call=load_model, match="larger than")


def _mat_bytes(data, **options):
    buffer = io.BytesIO()
    scipy.io.savemat(buffer, data, **options)
    return buffer.getvalue()


def _patched(raw, old, new):
    assert raw.count(old) >= 1
    return raw.replace(old, new, 1)


def test_mat_files_that_crash_scipy_are_refused(tmp_path):
    # scipy's compiled reader trusts the file: these two files kill the interpreter with a
    # segmentation fault inside scipy.io.loadmat or scipy.sparse. Load them in a child process
    # so that a regression fails this test instead of crashing the test run.
    one = _mat_bytes(dict(A=[[0.0]], B=[[1.0]], E=[[2.0]]))
    unknown_type = _patched(one, struct.pack("<II", 9, 8), struct.pack("<II", 9 + 13 * 256, 8))
    sparse = _mat_bytes(dict(A=scipy.sparse.csc_matrix(np.eye(2)), B=[[0], [1]], E=[[0], [1]]))
    bad_indptr = _patched(sparse, struct.pack("<iii", 0, 1, 2), struct.pack("<iii", 0, 9, 2))
    paths = []
    for i, raw in enumerate((unknown_type, bad_indptr)):
        paths.append(tmp_path / f"crash{i}.mat")
        paths[-1].write_bytes(raw)
    script = (
        "import sys\n"
        "from verify.core.errors import InputError\n"
        "from verify.systems.model_io import load_model\n"
        "for path in sys.argv[1:]:\n"
        "    try:\n"
        "        load_model(path)\n"
        "    except InputError as error:\n"
        "        print(error)\n"
    )
    result = subprocess.run([sys.executable, "-c", script, *map(str, paths)],
                            capture_output=True, text=True, timeout=120,
                            cwd=Path(__file__).parent.parent)
    assert result.returncode == 0, result.stderr[-2000:]
    lines = result.stdout.splitlines()
    assert len(lines) == 2
    assert "unknown type" in lines[0] and "non-decreasing" in lines[1]


# --------------------------------------------------------------------------- python-control


@pytest.mark.parametrize("name", BUILTIN_MODEL_NAMES)
def test_statespace_round_trip(name):
    model = builtin_model(name)
    sys = model.to_statespace()
    assert isinstance(sys, control.StateSpace) and sys.isctime()
    assert sys.ninputs == model.m + model.w and sys.noutputs == model.p
    np.testing.assert_array_equal(sys.B, np.hstack([model.B, model.E]))
    np.testing.assert_array_equal(sys.D, 0)
    assert sys.input_labels[: model.m] == [f"u[{i}]" for i in range(model.m)]
    assert AgentModel.from_statespace(sys, model.m) == model
    assert AgentModel.from_statespace(sys, model.m, name="x").name == "x"


def test_statespace_splits_inputs():
    sys = control.StateSpace([[0.0, 1], [0, 0]], [[0, 1, 2], [1, 3, 4]], [[1, 0]], 0)
    model = AgentModel.from_statespace(sys, 1)
    np.testing.assert_array_equal(model.B, [[0], [1]])
    np.testing.assert_array_equal(model.E, [[1, 2], [3, 4]])
    assert model.name == sys.name
    # without m every input is u and the disturbance enters where the control does (E = B)
    both = AgentModel.from_statespace(sys, None)
    np.testing.assert_array_equal(both.B, [[0, 1, 2], [1, 3, 4]])
    np.testing.assert_array_equal(both.E, both.B)


def test_statespace_refusals():
    good = builtin_model("paper").to_statespace()
    nonzero_d = control.StateSpace(good.A, good.B, good.C, [[0.0, 0.5]])
    raises_for("model.D", nonzero_d, 1, call=AgentModel.from_statespace, match="zero")
    raises_for("model.D", nonzero_d, None, call=AgentModel.from_statespace, match="zero")
    for m in (0, 2, -1, 1.0, True, "1"):
        raises_for("m", good, m, call=AgentModel.from_statespace)
    discrete = control.StateSpace(good.A, good.B, good.C, good.D, 0.1)
    raises_for("model", discrete, 1, call=AgentModel.from_statespace, match="continuous")
    raises_for("model", control.tf([1], [1, 1]), 1, call=AgentModel.from_statespace,
               match="StateSpace")
    raises_for("model", builtin_model("paper"), 1, call=AgentModel.from_statespace)


# --------------------------------------------------------------------------- fuzzing


JSON_LEAVES = (st.none() | st.booleans() | st.integers() | st.floats()
               | st.text(max_size=5) | st.complex_numbers(max_magnitude=10))
JSON_LIKE = st.recursive(JSON_LEAVES, lambda inner: st.lists(inner, max_size=4)
                         | st.dictionaries(st.text(max_size=3), inner, max_size=3),
                         max_leaves=20)
NUMBER = st.integers(-3, 3) | st.floats(allow_nan=True, allow_infinity=True)
MATRIXISH = st.lists(st.lists(NUMBER, min_size=1, max_size=3), min_size=1, max_size=3)
KEY = st.sampled_from(["name", "A", "B", "C", "E"]) | st.text(max_size=3)
MODELISH = st.dictionaries(KEY, MATRIXISH | JSON_LIKE, max_size=6)


@FUZZ
@given(JSON_LIKE | MODELISH)
def test_fuzz_from_dict(data):
    try:
        model = AgentModel.from_dict(data)
    except InputError as error:
        assert str(error).startswith(error.field)
    else:
        assert isinstance(model, AgentModel)


# every finite float64 the model accepts: |x| <= 1/eps, and 0 or |x| >= 1e-150
# (verify.systems.model_range; the entries outside are refused, tested below)
FINITE = st.floats(min_value=-ENTRY_MAX, max_value=ENTRY_MAX).map(
    lambda x: 0.0 if abs(x) < ENTRY_MIN else x)
OUT_OF_RANGE = (st.floats(min_value=ENTRY_MAX, exclude_min=True, allow_infinity=False)
                | st.floats(min_value=0.0, max_value=ENTRY_MIN, exclude_min=True,
                            exclude_max=True))


@st.composite
def random_models(draw):
    n, m, p, w = (draw(st.integers(1, 4)) for _ in range(4))
    matrix = lambda r, c: draw(st.lists(st.lists(FINITE, min_size=c, max_size=c),
                                        min_size=r, max_size=r))
    return dict(name=draw(st.text(min_size=1, max_size=5).filter(str.strip)),
                A=matrix(n, n), B=matrix(n, m), C=matrix(p, n), E=matrix(n, w))


@settings(max_examples=100, deadline=None)
@given(random_models())
def test_valid_dicts_round_trip(data):
    model = AgentModel.from_dict(data)
    assert (model.n, model.m, model.p, model.w) == (len(data["A"]), len(data["B"][0]),
                                                    len(data["C"]), len(data["E"][0]))
    assert AgentModel.from_dict(json.loads(json.dumps(model.to_dict()))) == model


@settings(max_examples=100, deadline=None)
@given(random_models(), st.sampled_from("ABCE"), OUT_OF_RANGE, st.booleans())
def test_entries_outside_the_range_are_refused_naming_the_matrix(data, key, size, negative):
    data[key][0][0] = -size if negative else size
    with pytest.raises(InputError) as info:
        AgentModel.from_dict(data)
    assert info.value.field == f"model.{key}" and "row 1, column 1" in str(info.value)


def _valid_bytes(suffix, tmp):
    path = tmp / f"seed{suffix}"
    write_model(path, builtin_model("mimo4").to_dict())
    return path.read_bytes()


@pytest.fixture(scope="module")
def fuzz_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")


@st.composite
def mutated(draw, seed):
    raw = bytearray(seed[: draw(st.integers(0, len(seed)))] if draw(st.booleans()) else seed)
    for _ in range(draw(st.integers(0, 4))):
        if raw:
            raw[draw(st.integers(0, len(raw) - 1))] = draw(st.integers(0, 255))
    return bytes(raw)


@pytest.mark.parametrize("suffix", MODEL_FILE_SUFFIXES)
def test_fuzz_load_model(fuzz_dir, suffix):
    seed = _valid_bytes(suffix, fuzz_dir)
    path = fuzz_dir / f"fuzz{suffix}"

    @settings(FUZZ, max_examples=200)
    @given(st.binary(max_size=200) | mutated(seed))
    def check(content):
        path.write_bytes(content)
        try:
            model = load_model(str(path))
        except InputError as error:
            assert str(error).startswith("model")
        else:
            assert isinstance(model, AgentModel)

    check()


def test_is_builtin_compares_the_matrices_not_the_name():
    from dataclasses import replace

    from verify.systems.model import is_builtin

    paper = builtin_model("paper")
    assert is_builtin(replace(paper, name="mine"), "paper")
    A = paper.A.copy()
    A[0, 2] = 1e-12
    assert not is_builtin(AgentModel("paper", A, paper.B, paper.C, paper.E), "paper")
    assert not is_builtin(builtin_model("double-integrator"), "paper")  # other shapes


def test_a_feedthrough_is_refused_with_a_plain_number():
    with pytest.raises(InputError) as exc:
        verify.load_model(control.ss([[0]], [[1]], [[1]], [[2]]))
    assert exc.value.field == "model.D" and str(exc.value).endswith("max |D_ij| = 2")
    assert "np.float64" not in str(exc.value)
