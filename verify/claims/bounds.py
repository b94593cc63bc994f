"""The paper's constants W2, M (Theorem 1) and W (Theorem 2), and corrected bounds.

W2 = sup_{rho >= 1} rho ||T2^-1||_Hinf with T2 = sI - (I kron A - rho L-bar kron I). With
s = rho sigma and epsilon = 1/rho,
    rho (rho sigma I - I kron A + rho L-bar kron I)^-1 = (sigma I - A_eps)^-1,
    A_eps = epsilon (I kron A) - L-bar kron I,
so W2 = sup_{0 < epsilon <= 1} ||(sI - A_eps)^-1||_Hinf, a function of the graph and A only.
It is computed on a grid of epsilon (with the limit epsilon -> 0, where A_eps = -L-bar kron I),
refined by golden-section search around the largest value, each point an H-infinity interval.
A sup over a continuum is not enclosed by samples: the result is numerical, and states where
it lies; ``verify.certify.certify_w2`` proves an enclosure for every eps in [0, 1].

The paper's bounds (their proofs take ||T3^-1 (Pi kron BX)||_H2 < ||Pi||^2 ||X||^2 ||P^-1||/rho
and ||T3^-1 (I kron B)||_H2 < ||P^-1||/rho):
    M = ||P^-1|| ||Pi|| (||Pi|| ||X||^2 + W2 ||B'P|| ||BX||),
    W = ||P^-1|| ||Pi|| (||Pi|| ||X||^2 + W2 ||B'P|| ||L-bar|| + W2 ||B'P|| ||BX||).
What the Lyapunov inequalities of the proofs give (Lemma: A Th + Th A' + BB' < 0 implies
||C (sI - A)^-1 B||_H2^2 < tr(C Th C')) is a bound on the *squared* norm by the *trace*:
    ||T3^-1 (Pi kron BX)||_H2^2 < (N-1) ||Pi||^2 ||X||^2 tr(P^-1) / rho,
    ||T3^-1 (I kron B)||_H2^2   < (N-1) tr(P^-1) / rho,
so the corrected statements decay like rho^-1/2:
    ||T_{w x-bar}||_H2 < M_c / sqrt(rho),
    M_c = ||Pi|| sqrt((N-1) tr(P^-1)) (||X|| + W2 ||B'P|| ||BX||),
    W_c = ||Pi|| sqrt((N-1) tr(P^-1)) (||X|| + W2 ||B'P|| (||L-bar|| + ||BX||)).
"""

from dataclasses import dataclass

import numpy as np

from verify.numerics import norms
from verify.core.tolerances import DEFAULT

__all__ = ["W2Result", "compute_W2", "constants", "EPSILON_GRID", "GOLDEN_STEPS"]

# log-spaced epsilon = 1/rho in (0, 1], plus the limit epsilon -> 0
EPSILON_GRID = tuple(np.concatenate([[0.0], np.logspace(-6, 0, 25)]))
GOLDEN_STEPS = 24


@dataclass(frozen=True)
class W2Result:
    """W2 of one graph and model: the largest H-infinity interval found and where."""

    lower: float
    upper: float
    epsilon: float
    samples: list

    @property
    def rho(self):
        return np.inf if self.epsilon == 0 else 1 / self.epsilon

    def summary(self):
        return {"lower": self.lower, "upper": self.upper, "epsilon_at_sup": self.epsilon,
                "rho_at_sup": self.rho if np.isfinite(self.rho) else "inf",
                "samples": self.samples}


def _h_eps(A, Lbar, eps, tol):
    n, k = A.shape[0], Lbar.shape[0]
    A_eps = eps * np.kron(np.eye(k), A) - np.kron(Lbar, np.eye(n))
    I = np.eye(n * k)
    return norms.hinf_norm(A_eps, I, I, tol)


def compute_W2(A, Lbar, tol=DEFAULT, grid=EPSILON_GRID, golden_steps=GOLDEN_STEPS):
    """W2 = sup over 0 < epsilon <= 1 of ||(sI - eps I kron A + L-bar kron I)^-1||_Hinf.

    Parameters
    ----------
    A : ndarray, shape (n, n)
    Lbar : ndarray, shape (N-1, N-1)
    tol : Tolerances

    Returns
    -------
    W2Result

    Raises
    ------
    UntrustworthyError
        An H-infinity norm on the grid could not be computed.
    """
    samples = []
    for eps in grid:
        h = _h_eps(A, Lbar, eps, tol)
        samples.append((float(eps), h.lower, h.upper))
    k = int(np.argmax([s[2] for s in samples]))
    best = samples[k]
    if 0 < k < len(samples) - 1 or (k == len(samples) - 1 and len(samples) > 1):
        lo = samples[max(k - 1, 0)][0]
        hi = samples[min(k + 1, len(samples) - 1)][0]
        best = max([best] + _golden(A, Lbar, lo, hi, tol, golden_steps), key=lambda s: s[2])
    return W2Result(best[1], best[2], best[0],
                    [{"epsilon": e, "lower": lo_, "upper": hi_} for e, lo_, hi_ in samples])


def _golden(A, Lbar, lo, hi, tol, steps):
    """Golden-section search for the maximum of the upper bound on [lo, hi] (log scale when
    lo > 0); returns the points evaluated."""
    g = (np.sqrt(5) - 1) / 2
    to_x = (lambda e: np.log(e)) if lo > 0 else (lambda e: e)
    from_x = (lambda x: float(np.exp(x))) if lo > 0 else (lambda x: float(x))
    a, b = to_x(lo), to_x(hi)
    out = []

    def f(x):
        h = _h_eps(A, Lbar, from_x(x), tol)
        out.append((from_x(x), h.lower, h.upper))
        return h.upper

    c, d = b - g * (b - a), a + g * (b - a)
    fc, fd = f(c), f(d)
    for _ in range(steps):
        if fc > fd:
            b, d, fd = d, c, fc
            c = b - g * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + g * (b - a)
            fd = f(d)
    return out


def constants(model, graph, P, W2, W2_lower=None):
    """The norms the bounds are made of, M and W as the paper defines them, and the corrected
    M_c, W_c (see the module docstring).

    Parameters
    ----------
    model : AgentModel
    graph : Graph
    P : ndarray, shape (n, n)
    W2 : float
        An upper value of W2 (the bounds grow with it).
    W2_lower : float, optional
        A lower value of W2, where W2 is known only in a range: then also ``W2_lower``,
        ``M_lower``, ``W_lower`` (the paper's M and W at it; the true ones lie between).

    Returns
    -------
    dict
    """
    B, E = model.B, model.E
    X = np.linalg.pinv(B) @ E
    Pi = np.asarray(graph.pi(), float)
    Lbar = np.asarray(graph.reduced_laplacian(), float)
    N = graph.N
    n_pinv = float(np.linalg.norm(np.linalg.inv(P), 2))
    tr_pinv = float(np.trace(np.linalg.inv(P)))
    n_pi = float(np.linalg.norm(Pi, 2))
    n_x = float(np.linalg.norm(X, 2))
    n_btp = float(np.linalg.norm(B.T @ P, 2))
    n_bx = float(np.linalg.norm(B @ X, 2))
    n_lbar = float(np.linalg.norm(Lbar, 2))
    root = n_pi * np.sqrt((N - 1) * tr_pinv)

    def paper_M(w2):
        return n_pinv * n_pi * (n_pi * n_x**2 + w2 * n_btp * n_bx)

    def paper_W(w2):
        return n_pinv * n_pi * (n_pi * n_x**2 + w2 * n_btp * n_lbar + w2 * n_btp * n_bx)

    out = {
        "norm_Pinv": n_pinv, "trace_Pinv": tr_pinv, "norm_Pi": n_pi, "norm_X": n_x,
        "norm_BtP": n_btp, "norm_BX": n_bx, "norm_Lbar": n_lbar, "W2": float(W2),
        "M": paper_M(W2), "W": paper_W(W2),
        "M_corrected": float(root * (n_x + W2 * n_btp * n_bx)),
        "W_corrected": float(root * (n_x + W2 * n_btp * (n_lbar + n_bx))),
    }
    if W2_lower is not None:
        out.update(W2_lower=float(W2_lower), M_lower=paper_M(W2_lower),
                   W_lower=paper_W(W2_lower))
    return out
