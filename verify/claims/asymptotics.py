"""The closed loops of Theorem 1 as rho -> infinity: exact time scaling and the limit system.

With epsilon = 1/rho and s = rho sigma, a realization (A_cl, B, C) whose state matrix is
rho A_eps, A_eps affine in epsilon, satisfies exactly

    C (rho sigma I - rho A_eps)^-1 B = rho^-1 C (sigma I - A_eps)^-1 B,
    ||C (sI - A_cl)^-1 B||_H2 = ||C (sigma I - A_eps)^-1 B||_H2 / sqrt(rho),

(substitute omega = rho nu in the frequency integral). For Protocol 1 in the proof's
coordinates (newsystem2), (newsystem22),

    A_eps = [[I kron (eps A - BB'P), I kron BB'P], [0, I kron eps A - L-bar kron I]],

whose entries stay of order one however large rho is: the H2 norm at any rho is computed on
it (:func:`protocol1_scaled`), and agrees with the direct computation where both run (tests).

At epsilon = 0 the x-bar block -BB'P is singular, but the inputs (Pi kron E with E = B X,
and the coupling I kron BB'P e) lie in im (I kron B): with U an orthonormal basis of im B and
R = U'B, x-bar = (I kron U) z on that subspace and the limit system is

    z' = -(I kron R R' U'PU) z + (I kron R B'P) e + (Pi kron U'E) w,
    e' = -(L-bar kron I) e + (Pi kron E) w,                 x-bar = (I kron U) z,

Hurwitz (R R' U'PU is a product of positive definite matrices; -L-bar is Hurwitz with a
spanning tree). The modes of ker(B'P) are slow (eigenvalues O(epsilon)) and reached only
through O(epsilon) couplings, so they add O(epsilon) to the squared norm: H2(G_eps) ->
H2(G_0), and

    ||T_{w x-bar}||_H2 = (c + o(1)) rho^-1/2,  c = ||G_0||_H2 > 0 (E != 0),

the rate of every H2 claim of Theorem 1: the paper's bounds M / rho decay faster, so they
fail from about rho = (M / c)^2 on. The single-agent norms of the proof, ||T3^-1 (I kron B)||
and ||T3^-1 (Pi kron BX)||, have the same structure with the fast block alone:
c^2 = tr(Z), K Z + Z K' = U' Bin Bin' U, K = R R' U'PU.

References
----------
.. [1] P. V. Kokotovic, H. K. Khalil, J. O'Reilly, "Singular Perturbation Methods in Control",
   Academic Press, 1986.
"""

from types import SimpleNamespace

import numpy as np
import scipy.linalg as sla

from verify.numerics import norms
from verify.systems.protocols import Realization, pairs
from verify.core.tolerances import DEFAULT

__all__ = ["protocol1_scaled", "scaled_h2", "agent_limit_coefficient", "thm1_limit_system",
           "limit_h2"]


def _range_basis(B):
    """U (orthonormal columns spanning im B) and R = U'B (full row rank)."""
    U = sla.orth(np.asarray(B, float))
    return U, U.T @ B


def agent_limit_coefficient(B, P, Bin):
    """c with ||(sI - A + rho BB'P)^-1 Bin||_H2 = (c + o(1)) rho^-1/2, for Bin in im B.

    Parameters
    ----------
    B : ndarray, shape (n, m)
    P : ndarray, shape (n, n), positive definite
    Bin : ndarray, shape (n, q), with im Bin in im B

    Returns
    -------
    float
    """
    U, R = _range_basis(B)
    K = R @ R.T @ U.T @ P @ U
    G = U.T @ Bin
    Z = sla.solve_continuous_lyapunov(-K, -G @ G.T)
    return float(np.sqrt(max(np.trace(Z), 0.0)))


def protocol1_scaled(model, graph, eps, P):
    """The time-scaled proof realization of Protocol 1 (module docstring): A_eps, the same
    B and C; its H2 norm divided by sqrt(rho) = eps^-1/2 is ||T_{w x-bar}||_H2 at rho."""
    A, B, E = model.A, model.B, model.E
    n, k = A.shape[0], graph.N - 1
    Lbar = np.asarray(graph.reduced_laplacian(), float)
    Pi = np.asarray(graph.pi(), float)
    G = B @ B.T @ P
    Ik = np.eye(k)
    A_eps = np.block([[np.kron(Ik, eps * A - G), np.kron(Ik, G)],
                      [np.zeros((k * n, k * n)), np.kron(Ik, eps * A) - np.kron(Lbar, np.eye(n))]])
    B_eps = np.vstack([np.kron(Pi, E), np.kron(Pi, E)])
    C_eps = np.hstack([np.eye(k * n), np.zeros((k * n, k * n))])
    return Realization(A_eps, B_eps, C_eps, ("x-bar", "e"))


def scaled_h2(realization, rho, tol=DEFAULT):
    """||T||_H2 at rho from the time-scaled realization, as an object with the fields of
    norms.H2Result that the bound claims read (value, lower, upper, gramian, residual, and a
    certificate with Y and residual), each scaled back to the unscaled loop exactly: the
    Gramian and the certificate by 1 / rho, the norm by 1 / sqrt(rho), the residual unchanged
    (A W + W A' + BB' is the same matrix for A = rho A_eps, W = W_eps / rho)."""
    h = norms.h2_norm(realization.A, realization.B, realization.C, tol)
    r = np.sqrt(rho)
    cert = SimpleNamespace(Y=h.certificate.Y / rho, residual=h.certificate.residual,
                           decay_bound=h.certificate.decay_bound * rho,
                           status=h.certificate.status, reason=h.certificate.reason,
                           summary=h.certificate.summary)
    return SimpleNamespace(value=h.value / r, lower=h.lower / r, upper=h.upper / r,
                           gramian=h.gramian / rho, residual=h.residual, certificate=cert,
                           method="exact time scaling s = rho sigma")


def thm1_limit_system(model, graph, P):
    """The epsilon = 0 limit G_0 of the scaled Protocol 1 loop (module docstring), for
    E in im B. Returns a Realization with output x-bar."""
    A, B, E = model.A, model.B, model.E
    n, k = A.shape[0], graph.N - 1
    U, R = _range_basis(B)
    r = U.shape[1]
    Lbar = np.asarray(graph.reduced_laplacian(), float)
    Pi = np.asarray(graph.pi(), float)
    Ik = np.eye(k)
    K = R @ R.T @ U.T @ P @ U
    A0 = np.block([[-np.kron(Ik, K), np.kron(Ik, R @ B.T @ P)],
                   [np.zeros((k * n, k * r)), -np.kron(Lbar, np.eye(n))]])
    B0 = np.vstack([np.kron(Pi, U.T @ E), np.kron(Pi, E)])
    C0 = np.hstack([np.kron(Ik, U), np.zeros((k * n, k * n))])
    return Realization(A0, B0, C0, ("z", "e"))


def limit_h2(model, graph, P, tol=DEFAULT):
    """The coefficients c of ||T_{w x-bar}||_H2 ~ c rho^-1/2 and of the largest pairwise
    ||T_{w (x_i - x_j)}||_H2 ~ c_pair rho^-1/2 (Protocol 1), from the limit system.

    Returns
    -------
    dict
        ``xbar``, ``pairwise_max``, ``pairwise_argmax``, ``order`` of G_0.
    """
    G0 = thm1_limit_system(model, graph, P)
    h = norms.h2_norm(G0.A, G0.B, G0.C, tol)
    Wx = G0.C @ h.gramian @ G0.C.T
    n, N = model.n, graph.N
    T = np.zeros((N, N))
    T[:N - 1, :N - 1] = np.einsum("aibi->ab", Wx.reshape(N - 1, n, N - 1, n))
    d = np.diag(T)
    sq = d[:, None] + d[None, :] - T - T.T
    vals = {(i, j): float(np.sqrt(max(sq[i - 1, j - 1], 0.0))) for i, j in pairs(N)}
    arg = max(vals, key=vals.get)
    return {"xbar": h.value, "xbar_bounds": [h.lower, h.upper], "pairwise_max": vals[arg],
            "pairwise_argmax": list(arg), "order": G0.order}
