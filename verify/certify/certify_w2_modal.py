"""W2 proved at network scale through L-bar's eigenvectors: agent-size certificates only.

W2 = sup over eps in [0, 1] of ||(sI - A_eps)^-1||_Hinf, A_eps = eps (I kron A) - L-bar kron I
(``verify.certify.certify_w2``). Take V, the float eigenvectors of L-bar (unit columns), as
an exact matrix, and enclose D = V^-1 L-bar V in complex ball arithmetic: D = diag(d) + F with
F the (small) off-diagonal part. Then

    (sI - A_eps)^-1 = (V kron I) (sI - I kron eps A + D kron I)^-1 (V^-1 kron I),

and with R(s) = blockdiag_i (sI - eps A + d_i I)^-1,

    ||(sI - I kron eps A + D kron I)^-1|| <= ||R|| / (1 - ||R|| ||F||)   when ||R|| ||F|| < 1

(a Neumann series), so, with w = sup over eps, s and i of ||(sI - eps A + d_i I)^-1||:

    W2 <= kappa w / (1 - w ||F||),   kappa = ||V|| ||V^-1||   (upper end, proved).

Each mode is an n-dimensional complex family; its real form [[eps A - Re d, Im d], [-Im d,
eps A - Re d]] has the same H-infinity norm and is affine in eps, so ``certify_family`` proves
its sup over [0, 1] with the balls of d_i as interval data (d_i and the conjugate of its
partner merged: their modes have the same norm). The bound on the closed right half plane
also proves every A_eps Hurwitz (the Neumann series converges there).

The lower end: for an eigenpair L-bar v = lambda v, (sI - A_eps)^-1 (v kron y) =
v kron (sI - eps A + lambda I)^-1 y, so W2 >= ||(sI - eps A + lambda I)^-1||_Hinf exactly;
proved with lambda's rigorous enclosure (flint's ``acb_mat.eig``) as interval data. The gap
between the ends is at most kappa / (1 - w ||F||): reported, never hidden.
"""

import numpy as np

from verify import certify
from verify.certify.certify_norms import hinf_lower
from verify.certify.certify_w2 import CertifiedW2, Family, certify_family
from verify.core.errors import VerifyError
from verify.core.tolerances import DEFAULT

__all__ = ["certify_W2_modal", "mode_family", "modal_split"]

#: Eigenvalue balls whose union is at most this wide are merged into one mode family.
MERGE_RADIUS = 1e-9


def _realify(d):
    """[[Re d, -Im d], [Im d, Re d]] (kron I_n) as an arb_mat for a complex ball d."""
    from flint import arb_mat

    re, im = d.real, d.imag
    return arb_mat([[re, -im], [im, re]])


def mode_family(A, d):
    """The real form of eps A - d I: K = I_2 kron A, L = [[Re d, -Im d], [Im d, Re d]] kron I
    (d a complex ball: every member's mode is covered)."""
    from flint import arb_mat

    n = A.shape[0]
    K = certify.ball_kron(arb_mat(np.eye(2).tolist()), certify.ball_matrix(A))
    L = certify.ball_kron(_realify(d), arb_mat(np.eye(n).tolist()))
    return Family(K, L)


#: Squarings of M*M in the spectral norm's bound: ||M||_2 <= ||(M*M)^(2^p)||_1^(1/2^(p+1)),
#: within a factor k^(1/2^(p+1)) of the norm (k^(1/64) < 1.1 for k < 450).
NORM_SQUARINGS = 5


def _norm2_upper(M, squarings=NORM_SQUARINGS):
    """An upper bound on the spectral norm of a complex ball matrix: for H = M*M Hermitian,
    ||M||_2^(2m) = ||H^m||_2 <= ||H^m||_1 with m = 2^squarings (ball arithmetic)."""
    from flint import arb

    H = M.conjugate().transpose() * M
    for _ in range(squarings):
        H = H * H
    k = H.nrows()
    one = max((sum((abs(H[i, j]) for i in range(k)), arb(0)) for j in range(k)),
              key=certify.upper_float)
    bound = certify.upper_float(one.root(2 ** (squarings + 1))) if one > 0 else np.inf
    return min(bound, _frobenius_upper(M))


def _frobenius_upper(M):
    """||M||_F (an upper bound on ||M||_2), also where the power bound's ball touches 0."""
    from flint import arb

    total = sum((certify.abs2(M[i, j]) for i in range(M.nrows()) for j in range(M.ncols())),
                arb(0))
    return certify.upper_float(total.sqrt())


def modal_split(Lbar):
    """(kappa, f, d): ||V|| ||V^-1|| and ||F|| (upper bounds) and the diagonal balls d of
    D = V^-1 L-bar V (complex balls), V the float eigenvectors of L-bar with unit columns.

    Raises
    ------
    ZeroDivisionError or ValueError
        When V is singular at the working precision (L-bar not diagonalizable, numerically).
    """
    from flint import acb_mat

    _, V = np.linalg.eig(Lbar)
    V = V / np.linalg.norm(V, axis=0)
    k = V.shape[0]
    Vb = acb_mat([[complex(V[i, j]) for j in range(k)] for i in range(k)])
    Vinv = Vb.inv()
    D = Vinv * acb_mat(np.asarray(Lbar, float).tolist()) * Vb
    F = acb_mat(k, k)
    for i in range(k):
        for j in range(k):
            if i != j:
                F[i, j] = D[i, j]
    kappa = _norm2_upper(Vb) * _norm2_upper(Vinv)
    return kappa, _norm2_upper(F), [D[i, i] for i in range(k)]


def _merged(balls):
    """The balls with negative imaginary midpoints conjugated, then merged where their union
    stays within MERGE_RADIUS (conjugate partners become one)."""
    out = []
    for d in sorted((b.conjugate() if b.imag.mid() < 0 else b for b in balls),
                    key=lambda b: (float(b.real.mid()), float(b.imag.mid()))):
        if out:
            u = out[-1].union(d)
            if max(float(u.real.rad()), float(u.imag.rad())) <= MERGE_RADIUS:
                out[-1] = u
                continue
        out.append(d)
    return out


def certify_W2_modal(A, graph, tol=DEFAULT):
    """Prove an enclosure of W2 for every rho >= 1 with agent-size certificates only.

    Parameters
    ----------
    A : ndarray, shape (n, n)
    graph : Graph
        With a spanning tree and L-bar diagonalizable (numerically).

    Returns
    -------
    CertifiedW2
        ``proved`` False with the reason when a mode, the Neumann condition or V's inverse
        fails; ``at`` records kappa, ||F||, the modes and the gap factor.
    """
    A = np.asarray(A, float)
    Lbar = np.asarray(graph.reduced_laplacian(), float)
    with certify.working_precision():
        try:
            kappa, f, d = modal_split(Lbar)
        except (ZeroDivisionError, ValueError) as exc:
            return CertifiedW2(0.0, np.inf, False, reason=(
                f"L-bar's eigenvector matrix is not invertible in ball arithmetic ({exc}): "
                "no modal bound"))
        modes = _merged(d)
        worst, failures, pieces = 0.0, [], 0
        for ball in modes:
            cw = certify_family(mode_family(A, ball), tol)
            pieces += len(cw.pieces)
            if not cw.proved:
                failures.append(f"mode {ball.mid()}: {cw.reason}")
                break
            worst = max(worst, cw.upper)
        lower, at = _lower(A, Lbar, tol)
    info = {"kappa": kappa, "norm_F": f, "modes": len(modes), "mode_sup_upper": worst,
            **at}
    if failures:
        return CertifiedW2(lower, np.inf, False, [], info, "a mode is not proved: " + failures[0])
    if not worst * f < 1:
        return CertifiedW2(lower, np.inf, False, [], info, (
            f"the Neumann condition w ||F|| < 1 fails (w <= {worst:.4g}, ||F|| <= {f:.3g})"))
    upper = _modal_upper(kappa, worst, f)
    info["gap_factor_bound"] = kappa / (1 - worst * f)
    return CertifiedW2(lower, upper, True, [], info, (
        f"modal bound: W2 <= kappa w / (1 - w ||F||) with kappa = ||V|| ||V^-1|| <= {kappa:.4g}, "
        f"||F|| <= {f:.2g} and w <= {worst:.6g} the largest of {len(modes)} agent-size mode "
        f"sups ({pieces} eps pieces, bounded-real certificates in ball arithmetic); lower end "
        "an eigenvalue's mode, exactly a lower bound (an eigenvector argument)"))


def _modal_upper(kappa, w, f):
    """kappa w / (1 - w f) rounded up (in ball arithmetic: no float rounding in between)."""
    from flint import arb

    with certify.working_precision():
        return certify.upper_float(arb(kappa) * arb(w) / (1 - arb(w) * arb(f)))


def _mode_estimates(fam, tol):
    """(float sup lower value, eps, omega) over the estimate grid, the eps where float64
    cannot compute the norm skipped; None when it can at none."""
    from verify.certify.certify_w2 import ESTIMATE_GRID, _float_hinf

    best = None
    for eps in ESTIMATE_GRID:
        try:
            lo, _, omega = _float_hinf(fam, eps, tol)
        except VerifyError:
            continue
        if best is None or lo > best[0]:
            best = (lo, eps, omega)
    return best


def _eigenvalues(Lbar):
    """Rigorous enclosures of L-bar's eigenvalues (repeated ones as clusters), or None."""
    from flint import acb_mat

    M = acb_mat(np.asarray(Lbar, float).tolist())
    for kwargs in ({}, {"multiple": True}):
        try:
            return M.eig(**kwargs)
        except (ValueError, ZeroDivisionError):
            continue
    return None


def _lower(A, Lbar, tol):
    """The largest proved mode lower bound over L-bar's eigenvalues (rigorous enclosures from
    acb_mat.eig), tried at the three modes with the largest float sup."""
    lams = _eigenvalues(Lbar)
    if lams is None:
        return 0.0, {"lower_from": "no rigorous eigenvalue enclosure"}
    scored = []
    for lam in lams:
        fam = mode_family(A, lam)
        best = _mode_estimates(fam, tol)
        if best is not None:
            scored.append((best[0], best[1], best[2], fam, lam))
    scored.sort(key=lambda t: -t[0])
    lower, at = 0.0, {}
    for _, eps, omega, fam, lam in scored[:3]:
        value = hinf_lower(fam.ball(eps), fam.I, fam.I, omega)
        if value > lower:
            lower, at = value, {"lower_eps": eps, "lower_omega": omega,
                                "lower_eigenvalue": [float(lam.real.mid()),
                                                     float(lam.imag.mid())]}
    return lower, at
