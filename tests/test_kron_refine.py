"""Iterative refinement of the structured Gramian (verify.structured.kron_refine), its residual
in extended precision (kron_check.original_residual(extended=True)) and the precision
estimate of the refusal, each against an independent computation and with its negative
control."""

import dataclasses

import mpmath
import numpy as np
import pytest

from verify.claims.workspace import Workspace, default_selection
from verify.core.errors import UntrustworthyError
from verify.numerics import norms
from verify.structured import kron, kron_check, kron_norms, kron_refine
from verify.systems.graph_families import builtin_graph


def _loop(spec, protocol="full", rho=4.0, delta=0.0004):
    g = builtin_graph(spec)
    ws = Workspace(dataclasses.replace(default_selection(), graphs=(g,)))
    P = ws.P().X
    if protocol == "full":
        return kron.kron_loop("full", ws.model.with_full_state(), g, rho, P)
    return kron.kron_loop("partial", ws.model, g, rho, P, delta, ws.Q(rho, delta).X)


def _float_candidate(kl, sf, identity=False):
    return kron_check.to_original(kl, sf, kron.gramian(kl, sf, identity=identity))


def _dense(W, kl):
    """The symmetric dense matrix of the stored upper blocks (type-major, graph-major)."""
    k, dims = kl.size, kl.dims()
    off = np.concatenate([[0], np.cumsum([k * d for d in dims])])
    out = np.zeros((off[-1], off[-1]), object if W[(0, 0)].dtype == object else float)
    for (s, t), Z in W.items():
        for p in range(Z.shape[0]):
            for q in range(Z.shape[1]):
                rows = off[s] + np.arange(k) * dims[s] + p
                cols = off[t] + np.arange(k) * dims[t] + q
                out[np.ix_(rows, cols)] = Z[p, q]
                out[np.ix_(cols, rows)] = np.asarray(Z[p, q]).T
    return out


def test_to_schur_inverts_to_original():
    kl = _loop("random:12:2", "partial")
    sf = kron.schur_form(kl)
    X = kron.gramian(kl, sf)
    back = kron_check.to_schur(kl, sf, kron_check.to_original(kl, sf, dict(X)))
    for key, Z in X.items():
        assert np.abs(back[key] - Z).max() <= 1e-12 * np.abs(Z).max()


def test_kept_residual_blocks_equal_a_dense_exact_residual():
    # the residual blocks against the dense A W + W A^T + B B^T in exact rational arithmetic
    kl = _loop("path:6")
    sf = kron.schur_form(kl)
    W = _float_candidate(kl, sf)
    bound, _, R = kron_check.original_residual(kl, W, extended=True, keep=True)
    A, B, _ = kl.dense()
    mp = mpmath.mp
    with mp.workdps(60):
        Am, Bm, Wm = (mpmath.matrix(M.tolist()) for M in (A, B, _dense(W, kl)))
        exact = Am * Wm + Wm * Am.T + Bm * Bm.T
        exact = np.array(exact.tolist(), dtype=float)
    Rd = _dense(R, kl)
    assert np.abs(Rd - exact).max() <= 1e-3 * np.abs(exact).max()
    # and the bound contains the exact residual's 2-norm
    assert np.linalg.norm(exact, 2) <= bound


def test_extended_residual_sees_a_perturbation_float64_rounding_hides():
    # negative control for the extended residual: a change of W below the float64 residual's
    # rounding floor moves the extended bound, not the float64 one
    kl = _loop("path:30")
    sf = kron.schur_form(kl)
    ref = kron_refine.refine(kl, sf, _float_candidate(kl, sf))
    Wx = {key: Z.copy() for key, Z in ref.W.items()}
    base, _ = kron_check.original_residual(kl, Wx, extended=True)
    kick = 1e3 * base / np.abs(kl.dense()[0]).max()
    Wx[(0, 0)][0, 0][3, 3] += kick
    bumped, _ = kron_check.original_residual(kl, Wx, extended=True)
    assert bumped > 10 * base


def test_refinement_lowers_the_residual_and_keeps_the_best():
    kl = _loop("path:60")
    sf = kron.schur_form(kl)
    W = _float_candidate(kl, sf)
    r64, _ = kron_check.original_residual(kl, W)
    ref = kron_refine.refine(kl, sf, W)
    assert ref.steps >= 1
    assert ref.residual == min(ref.history)
    assert ref.residual < 1e-2 * r64
    assert "extended precision" in ref.describe()


def test_refinement_with_a_useless_correction_keeps_the_float_candidate(monkeypatch):
    # negative control: a correction solve that returns zero cannot lower the residual;
    # refine must stop and hand back the unrefined candidate
    kl = _loop("path:30")
    sf = kron.schur_form(kl)
    W = _float_candidate(kl, sf)
    first, _ = kron_check.original_residual(kl, {k: np.asarray(Z, np.longdouble)
                                                 for k, Z in W.items()}, extended=True)
    real = kron.gramian
    monkeypatch.setattr(kron, "gramian", lambda kl_, sf_, identity=False, rhs=None:
                        {key: 0 * Z for key, Z in real(kl_, sf_, identity, rhs).items()})
    ref = kron_refine.refine(kl, sf, W)
    assert ref.steps == 1 and ref.residual == first
    for key in W:
        assert np.array_equal(np.asarray(ref.W[key], float), W[key])


@pytest.mark.parametrize("spec,protocol,target", [("path:60", "full", 1e-8),
                                                  ("ring:30", "partial", 1e-6)])
def test_refined_h2_contains_the_dense_value(spec, protocol, target):
    kl = _loop(spec, protocol, rho=4.0 if protocol == "full" else 10.0)
    with pytest.raises(UntrustworthyError, match="wider than"):
        kron_norms.structured_h2(kl, max_relative_error=target, refine=False)
    h = kron_norms.structured_h2(kl, max_relative_error=target)
    assert "extended precision" in h.details["refined"]
    assert h.relative_error <= target
    A, B, C = kl.dense()
    d = norms.h2_norm(A, B, C, max_relative_error=1.0)
    assert h.lower <= d.value <= h.upper
    assert abs(h.value - d.value) <= 1e-8 * d.value


def test_refusal_names_the_precision_a_solve_would_need():
    kl = _loop("path:60")
    with pytest.raises(UntrustworthyError) as err:
        kron_norms.structured_h2(kl, max_relative_error=1e-14)
    text = str(err.value)
    assert "refined" in text and "significant digits" in text
    assert "double-double" in text or "quad" in text or "multiprecision" in text


def test_precision_needed_grows_with_the_amplification():
    assert kron_refine.precision_needed(1e-14, 1e-3) == (5, "float64")
    d1, _ = kron_refine.precision_needed(1e-6, 1e-3)
    d2, name = kron_refine.precision_needed(1e3, 1e-3)
    assert d1 < d2 and d2 == 22 and name == "double-double"
    assert kron_refine.precision_needed(1e30, 1e-3)[1].startswith("multiprecision")


def test_refinement_skipped_when_memory_is_short(monkeypatch):
    # too little free memory for the longdouble copies: no refinement, and the refusal says
    # why (rather than a process killed for memory)
    kl = _loop("path:60")
    monkeypatch.setattr(kron_norms, "available_memory", lambda: 10**6)
    with pytest.raises(UntrustworthyError, match="not refined: extended-precision "
                                                 "refinement needs about"):
        kron_norms.structured_h2(kl, max_relative_error=1e-8)
