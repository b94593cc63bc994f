"""Hurwitz decisions by checked Lyapunov certificates, defective matrices included."""

import numpy as np
import pytest

from verify.systems.graph_families import builtin_graph
from verify.numerics.lyapunov import hurwitz_certificate


def test_stable_with_decay_bound():
    A = np.array([[-1.0, 10.0], [0.0, -2.0]])
    cert = hurwitz_certificate(A)
    assert cert.status == "hurwitz"
    assert 0 < cert.decay_bound <= 1.0  # the true abscissa is -1


def test_unstable_counts_modes():
    A = np.diag([1.0, 2.0, -3.0])
    cert = hurwitz_certificate(A)
    assert cert.status == "unstable" and cert.unstable_count == 2


def test_marginal_is_undecided():
    A = np.array([[0.0, 1.0], [-1.0, 0.0]])  # eigenvalues +-i
    assert hurwitz_certificate(A).status == "undecided"
    assert hurwitz_certificate(np.zeros((2, 2))).status == "undecided"


@pytest.mark.parametrize("N", [10, 40])
def test_defective_path_laplacian(N):
    # -L-bar of a directed path is one Jordan block at -1: computed eigenvalues scatter by
    # eps^(1/(N-1)), far more than 1 for N = 40, yet the certificate decides.
    Lbar = np.asarray(builtin_graph(f"path:{N}").reduced_laplacian())
    cert = hurwitz_certificate(-Lbar)
    assert cert.status == "hurwitz"
    assert cert.decay_bound <= 1.0
    # Negative control: shifted right past the axis, every mode is unstable.
    shifted = hurwitz_certificate(-Lbar + 2.0 * np.eye(N - 1))  # the mirror image at +1
    assert shifted.status == "unstable" and shifted.unstable_count == N - 1


def test_nan_is_undecided():
    assert hurwitz_certificate(np.array([[np.nan]])).status == "undecided"
