"""The floating-point view of Lemma 1: computed eig(L) against eig(L-bar) plus {0}, bounded.

Beside the exact checks of :mod:`verify.numerics.laplacian_exact`, :func:`spectral_comparison`
matches the computed eigenvalues of L with those of L-bar plus one zero and compares the
mismatch with a stated perturbation bound (:func:`eigenvalue_bound`: Bauer-Fike when the
computed eigenvectors are well conditioned, else Bhatia-Elsner-Krause); :func:`rounded`
turns the exact integer rows of :func:`verify.numerics.laplacian_exact.exact_laplacian` into the
correctly rounded float64 matrices it compares. The identity, the matrix-tree sweep and the
exact per-graph similarity are in :mod:`verify.numerics.laplacian_exact`, which re-exports these
names.

References
----------
.. [1] F. L. Bauer, C. T. Fike, "Norms and exclusion theorems", Numer. Math. 2 (1960)
   137-141.
.. [2] R. Bhatia, L. Elsner, G. Krause, "Bounds for the variation of the roots of a
   polynomial and the eigenvalues of a matrix", Linear Algebra Appl. 142 (1990) 195-209.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass

import numpy as np

from verify.core.tolerances import EPS

__all__ = ["BEK_FACTOR", "EIGVEC_CONDITION_MAX", "SpectralCheck", "eigenvalue_bound",
           "rounded", "spectral_comparison"]

#: A computed eigenvector matrix this well conditioned is used for the Bauer-Fike bound.
EIGVEC_CONDITION_MAX = 1e8
#: Bhatia-Elsner-Krause constant: d <= BEK_FACTOR * 2^(-1/n) (||A||+||B||)^(1-1/n) ||E||^(1/n).
BEK_FACTOR = 4.0


@dataclass
class SpectralCheck:
    """Computed eig(L) against computed eig(L-bar) plus {0}, with a perturbation bound.

    Attributes
    ----------
    mismatch : float
        Largest |difference| of the matched pairs (linear_sum_assignment on |difference|):
        an upper bound on the optimal matching distance.
    bound : float
        ``bound_L + bound_Lbar``: how far each computed spectrum may lie from the exact one.
    bound_kind : dict
        ``{"L": "bauer-fike"|"bhatia-elsner-krause", "Lbar": ...}``.
    condition : dict
        Condition numbers of the computed eigenvector matrices.
    backward_error : dict
        The absolute backward error ``||E||`` assumed for each eigensolve.
    smallest_lbar_eig : float
        min |eig(L-bar)| (far from 0 when a spanning tree exists).
    seconds : float
    """

    mismatch: float
    bound: float
    bound_L: float
    bound_Lbar: float
    bound_kind: dict
    condition: dict
    backward_error: dict
    smallest_lbar_eig: float
    seconds: float = 0.0

    @property
    def within(self):
        """bool: the computed spectra agree within the bound."""
        return self.mismatch <= self.bound

    def to_dict(self):
        return asdict(self) | {"within": self.within}


def eigenvalue_bound(A, values, vectors, factor):
    """How far the computed eigenvalues of A may be from the exact ones (matching distance).

    The computed eigenvalues are the exact ones of ``A + E`` with
    ``||E||_2 <= e = (factor n + 1) eps ||A||_F`` (backward stability of the QR algorithm,
    ``factor n eps`` a generous multiple, plus one rounding of each entry of A). Two bounds:

    * Bauer-Fike [1]_: every eigenvalue of ``A + tE`` (0 <= t <= 1) lies within
      ``r = kappa(V) e`` of an eigenvalue of A; by continuity in t each connected union of
      such discs holds as many eigenvalues of A as of A + E, so the matching distance is at
      most ``(2n - 1) r``. ``kappa(V)`` is taken from the *computed* eigenvectors, a
      first-order estimate of the exact one; used only when it is below
      :data:`EIGVEC_CONDITION_MAX`.
    * Bhatia-Elsner-Krause [2]_, valid for every A (defective too, where eigenvalues scatter
      like ``e^(1/k)``, k the largest Jordan block; the worst case k = n is taken):
      ``d <= 4 2^(-1/n) (||A|| + ||A + E||)^(1 - 1/n) e^(1/n)``.

    ``||A||_2`` is replaced by the larger ``||A||_F`` (both bounds grow with it). LAPACK
    balances A first (a diagonal similarity, same eigenvalues); the backward error is then
    relative to the balanced matrix, which this model does not track: the bound is the
    standard first-order one, a cross-check beside the exact proof, not a certificate.

    Parameters
    ----------
    A : numpy.ndarray
        The matrix as stored (the correctly rounded exact matrix).
    values, vectors : numpy.ndarray
        Its computed eigenvalues and (unit) eigenvectors.
    factor : float
        The backward-error multiple (``Tolerances.definiteness_factor``).

    Returns
    -------
    bound : float
    kind : str
    kappa : float
    error : float
        The assumed ``||E||_2``.
    """
    n = A.shape[0]
    norm = float(np.linalg.norm(A, "fro"))
    error = (factor * n + 1) * EPS * norm
    with np.errstate(all="ignore"):
        kappa = float(np.linalg.cond(vectors)) if n > 1 else 1.0
    bek = BEK_FACTOR * 2.0 ** (-1.0 / n) * (2 * norm + error) ** (1 - 1.0 / n) \
        * error ** (1.0 / n)
    if math.isfinite(kappa) and kappa <= EIGVEC_CONDITION_MAX:
        bauer_fike = (2 * n - 1) * kappa * error
        if bauer_fike <= bek:
            return bauer_fike, "bauer-fike", kappa, error
    return bek, "bhatia-elsner-krause", kappa, error


def spectral_comparison(L, Lbar, factor):
    """Compare computed eig(L) with computed eig(L-bar) plus {0} within a stated bound.

    Parameters
    ----------
    L : numpy.ndarray
        N x N, the correctly rounded exact Laplacian.
    Lbar : numpy.ndarray
        (N-1) x (N-1), the candidate L-bar, correctly rounded.
    factor : float
        Backward-error multiple (see :func:`eigenvalue_bound`).

    Returns
    -------
    SpectralCheck
        If exactly ``spec(L) = spec(Lbar) + {0}``, then ``mismatch <= bound`` (the optimal
        matching distance is a metric: the two computed spectra are within
        ``bound_L + bound_Lbar`` of each other).
    """
    from scipy.optimize import linear_sum_assignment

    start = time.perf_counter()
    vals_L, vecs_L = np.linalg.eig(L)
    vals_B, vecs_B = np.linalg.eig(Lbar)
    b_L, kind_L, kappa_L, e_L = eigenvalue_bound(L, vals_L, vecs_L, factor)
    b_B, kind_B, kappa_B, e_B = eigenvalue_bound(Lbar, vals_B, vecs_B, factor)
    target = np.append(vals_B, 0.0)
    cost = np.abs(vals_L[:, None] - target[None, :])
    rows, cols = linear_sum_assignment(cost)
    return SpectralCheck(
        mismatch=float(cost[rows, cols].max()), bound=b_L + b_B, bound_L=b_L, bound_Lbar=b_B,
        bound_kind={"L": kind_L, "Lbar": kind_B}, condition={"L": kappa_L, "Lbar": kappa_B},
        backward_error={"L": e_L, "Lbar": e_B},
        smallest_lbar_eig=float(np.abs(vals_B).min()), seconds=time.perf_counter() - start)


def rounded(rows, scale, n_cols):
    """Integer sparse rows divided by ``scale``, each entry correctly rounded to float64."""
    out = np.zeros((len(rows), n_cols))
    for i, row in enumerate(rows):
        for j, v in row.items():
            out[i, j] = v / scale  # int / int is correctly rounded in Python
    return out
