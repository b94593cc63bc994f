"""H-infinity of the structured sync-error loops: a lower bound by frequency evaluation.

sigma_max(G(j w)) <= ||G||_Hinf at every w, so the largest value found over a set of
frequencies is a lower bound (up to the rounding of evaluating it). G(j w) = C (j w I - A)^-1 B
is evaluated through the cascade in Schur coordinates (``verify.structured.kron``), type by type
from the last: an uncoupled type is a back-substitution with its agent Schur factor, the coupled
one a quasi-triangular solve with j w - s_pp - gamma T per agent Schur index (no dense
Hessenberg reduction of the k N-state matrix). The unitary Schur bases leave sigma_max
unchanged (to their own rounding, about 1e-14 relative).

The frequencies: 0, a logarithmic grid, then golden-section refinement around the best grid
point. An upper bound needs a certificate for all w (the Hamiltonian's imaginary axis test or a
bounded-real LMI), which this module does not have at scale: ``verify.numerics.norms.hinf_norm``
gives one on the dense realization, where it is affordable (N <= ``DENSE_MAX_N``).
"""

from dataclasses import dataclass

import numpy as np

from verify.structured.kron_solve import left_solve

__all__ = ["HinfLower", "frequency_gain", "hinf_lower_bound", "GRID"]

#: The logarithmic frequency grid (rad/s) before refinement.
GRID = np.logspace(-3, 3, 31)
#: Golden-section steps around the best grid point.
REFINE_STEPS = 14


@dataclass(frozen=True)
class HinfLower:
    """A lower bound on ||T_{w x-bar}||_Hinf and where it was attained."""

    lower: float
    peak_frequency: float
    evaluations: int

    def summary(self):
        return {"lower": self.lower, "upper": None, "peak_frequency": self.peak_frequency,
                "evaluations": self.evaluations,
                "method": "frequency evaluation through the Kronecker structure (lower "
                          "bound only)"}


def _type_response(kl, sf, s, rhs, omega):
    """(j w I - A~_ss)^-1 rhs for one type, rhs shaped (n_s, k, columns)."""
    S, gamma, T = sf.S[s], kl.gamma[s], sf.T
    out = np.empty_like(rhs)
    for p in reversed(range(S.shape[0])):
        r = rhs[p].copy()
        for pp in range(p + 1, S.shape[0]):
            if S[p, pp] != 0:
                r += S[p, pp] * out[pp]
        shift = 1j * omega - S[p, p]
        out[p] = r / shift if gamma == 0 else left_solve(-gamma * T, shift, r)
    return out


def frequency_gain(kl, sf, omega):
    """sigma_max(T_{w x-bar}(j omega)) of the cascade ``kl`` in Schur coordinates ``sf``."""
    X = {}
    for s in reversed(range(kl.types)):
        # B~_s = G_s kron H_s: input column (node j, channel i) -> [p, a] = H[p, i] G[a, j]
        G, H = sf.G[s], sf.H[s]
        rhs = (H[:, None, None, :] * G[None, :, :, None]).reshape(
            H.shape[0], G.shape[0], -1).astype(complex)
        for (a, b), F in sf.F.items():
            if a == s:
                rhs += np.tensordot(F, X[b], axes=(1, 0))
        X[s] = _type_response(kl, sf, s, rhs, omega)
    Y = X[0].reshape(-1, X[0].shape[-1])
    small = Y if Y.shape[0] <= Y.shape[1] else Y.conj().T
    return float(np.sqrt(max(np.linalg.eigvalsh(small @ small.conj().T)[-1], 0.0)))


def hinf_lower_bound(kl, sf, grid=GRID, refine=REFINE_STEPS):
    """The largest sigma_max found: 0 and ``grid``, then golden-section refinement in log w.

    Returns
    -------
    HinfLower
    """
    values = {0.0: frequency_gain(kl, sf, 0.0)}
    for w in grid:
        values[float(w)] = frequency_gain(kl, sf, float(w))
    best = max(values, key=values.get)
    if best > 0:
        i = int(np.searchsorted(grid, best))
        lo = np.log(grid[max(i - 1, 0)])
        hi = np.log(grid[min(i + 1, len(grid) - 1)])
        ratio = (np.sqrt(5) - 1) / 2
        for _ in range(refine):
            a, b = hi - ratio * (hi - lo), lo + ratio * (hi - lo)
            fa = values.setdefault(float(np.exp(a)), frequency_gain(kl, sf, float(np.exp(a))))
            fb = values.setdefault(float(np.exp(b)), frequency_gain(kl, sf, float(np.exp(b))))
            lo, hi = (lo, b) if fa >= fb else (a, hi)
        best = max(values, key=values.get)
    return HinfLower(float(values[best]), float(best), len(values))
