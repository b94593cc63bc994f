import numpy as np
import pytest

import proofs  # noqa: F401 -- the paper's claims register with verify.claims


def make_model(A, B, C=None, E=None, name="test"):
    """A light stand-in for AgentModel where a test needs an odd model quickly."""
    from verify.systems.model import AgentModel

    A = np.atleast_2d(np.asarray(A, float))
    B = np.asarray(B, float).reshape(A.shape[0], -1)
    C = np.eye(A.shape[0]) if C is None else np.atleast_2d(np.asarray(C, float))
    E = B if E is None else np.asarray(E, float).reshape(A.shape[0], -1)
    return AgentModel.from_matrices(A, B, C, E, name=name)


@pytest.fixture(scope="session", autouse=True)
def one_blas_thread():
    """The tests run as the command does: one BLAS thread (see verify.core.threads)."""
    from verify.core.threads import limited_blas

    with limited_blas():
        yield


@pytest.fixture
def no_work(monkeypatch):
    """Fail the test if any work starts (for checks that must refuse before it: an output
    path, a usage error): the selection is not even built."""
    from verify import api, cli

    def boom(*a, **k):
        raise AssertionError("computation started before the input was checked")

    monkeypatch.setattr(cli, "selection_from", boom)
    monkeypatch.setattr(cli.claims, "run_claims", boom)
    monkeypatch.setattr(api, "run", boom)
    monkeypatch.setattr("verify.sweep.run_sweep", boom)


@pytest.fixture
def no_claims(monkeypatch):
    """Fail the test if a claim, a norm, a design or a sweep task is computed (the selection
    may be built: it is where most flags are parsed)."""
    def boom(*a, **k):
        raise AssertionError("computation started on bad input")

    for target in ("verify.claims.run_claims", "verify.claims.records.norms_record",
                   "verify.design.design", "verify.sweep.run_sweep"):
        monkeypatch.setattr(target, boom)


@pytest.fixture
def paper():
    from verify.systems.model import builtin_model
    return builtin_model("paper")


@pytest.fixture
def rng():
    return np.random.default_rng(20261215)


def random_stable(rng, n, m, p, shift=0.3):
    """A random Hurwitz realization (eigenvalues moved left of -shift)."""
    A = rng.standard_normal((n, n))
    A -= (max(np.linalg.eigvals(A).real) + shift + rng.uniform(0, 1)) * np.eye(n)
    return A, rng.standard_normal((n, m)), rng.standard_normal((p, n))
