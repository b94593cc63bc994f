"""Reference problems of the LMI cross-checks: systems with closed-form H2 and H-infinity norms.

Each :class:`ReferenceProblem` is a stable system (A, B, C) with ||G||_H2^2 and ||G||_inf
derived by hand (the derivation is recorded with it): scalar first-order lags, a diagonal
MIMO system and lightly and moderately damped second-order systems.
:func:`reference_problems` lists them; the tests replay them through every solver function
of :mod:`verify.numerics.lmi` (which re-exports both names) and through
:mod:`verify.numerics.norms`.
"""

from dataclasses import dataclass

import numpy as np

__all__ = ["ReferenceProblem", "reference_problems"]


@dataclass(frozen=True)
class ReferenceProblem:
    """A system with closed-form ||G||_H2^2 and ||G||_inf."""

    name: str
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    h2_squared: float
    hinf: float
    derivation: str


def _scalar(a):
    return ReferenceProblem(
        f"scalar 1/(s+{a:g})", np.array([[-a]]), np.array([[1.0]]), np.array([[1.0]]),
        1 / (2 * a), 1 / a,
        "G = 1/(s+a): H2^2 = int_0^inf e^{-2at} dt = 1/(2a); |G(jw)| peaks at w = 0: 1/a")


def _diagonal(a, b, c):
    a, b, c = (np.asarray(v, float) for v in (a, b, c))
    return ReferenceProblem(
        "diagonal MIMO", -np.diag(a), np.diag(b), np.diag(c),
        float(np.sum(b ** 2 * c ** 2 / (2 * a))), float(np.max(np.abs(b * c) / a)),
        "G = diag(c_i b_i / (s + a_i)): H2^2 = sum_i b_i^2 c_i^2 / (2 a_i); "
        "sigma_max(G(jw)) = max_i |b_i c_i| / |jw + a_i|, largest at w = 0")


def _second_order(zeta, wn):
    A = np.array([[0.0, 1.0], [-wn ** 2, -2 * zeta * wn]])
    return ReferenceProblem(
        f"second order zeta={zeta:g} wn={wn:g}", A, np.array([[0.0], [wn ** 2]]),
        np.array([[1.0, 0.0]]), wn / (4 * zeta), 1 / (2 * zeta * np.sqrt(1 - zeta ** 2)),
        "G = wn^2 / (s^2 + 2 zeta wn s + wn^2) (DC gain 1). With u = w^2 / wn^2, "
        "|G|^-2 = (1 - u)^2 + 4 zeta^2 u, minimal at u = 1 - 2 zeta^2 (zeta < 1/sqrt 2) where "
        "it is 4 zeta^2 (1 - zeta^2): Hinf = 1 / (2 zeta sqrt(1 - zeta^2)). "
        "H2^2 of 1/(s^2 + a1 s + a0) is 1/(2 a0 a1), so H2^2 = wn^4 / (2 wn^2 2 zeta wn) "
        "= wn / (4 zeta)")


def reference_problems():
    """Systems with known optima, replayed through every solver function by the tests.

    Returns
    -------
    list of ReferenceProblem
    """
    return [_scalar(2.0),
            _scalar(0.125),
            _diagonal([1.0, 2.0, 5.0], [1.0, 0.5, 2.0], [2.0, 1.0, 0.25]),
            _second_order(0.05, 1.0),
            _second_order(0.2, 3.0)]
