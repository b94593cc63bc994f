"""H2 and H-infinity norms enclosed: intervals that provably contain the true norm.

Every matrix is a ball (``flint.arb_mat``) or an exact float array; an enclosure holds for
every system in the balls, so one built from the enclosed P or Q_rho is a statement about the
paper's system.

* **H2** (``h2_enclosure``). With W a floating-point Gramian, R = A W + W A' + BB' its
  residual in ball arithmetic, and a Lyapunov certificate Y > 0 with A Y + Y A' <= -s I proved
  (``verify.certify.certify_lyapunov``), the exact Gramian W* = W + E has A E + E A' + R = 0, and
  -||R|| I <= R <= ||R|| I gives -(||R|| / s) Y <= E <= (||R|| / s) Y (compare the solutions
  of two Lyapunov equations with ordered right sides, A Hurwitz). Hence
  ||G||_H2^2 = tr(C W* C') lies in tr(C W C') -+ (||R|| / s) tr(C Y C'). The work is done in
  the exactly balanced coordinates of the float certificate (a diagonal of powers of two).
* **H-infinity, upper** (``hinf_upper``). The bounded real lemma: a symmetric X with
      [[A'X + XA + C'C, XB], [B'X, -gamma^2 I]] < 0
  gives, with v = (jw - A)^-1 B u, |C v|^2 - gamma^2 |u|^2 < 0 for every w and u != 0 (the
  X terms sum to 2 Re(v* X jw v) = 0), so ||G||_Hinf <= gamma once A is Hurwitz, which X > 0
  and the (1, 1) block prove. X is the stabilizing solution of a slightly perturbed H-infinity
  Riccati equation at gamma, solved in floating point; the LMI is proved in ball arithmetic
  (``verify.certify.positive_definite``).
* **H-infinity, lower** (``hinf_lower``). ||G||_Hinf >= |G(jw) u| / |u| for any frequency and
  vector: G(jw) u from a linear solve in complex ball arithmetic (acb).

References
----------
.. [1] S. Boyd, L. El Ghaoui, E. Feron, V. Balakrishnan, Linear Matrix Inequalities in System
   and Control Theory, SIAM 1994, section 2.7.3 (the bounded real lemma).
.. [2] K. Zhou, J. C. Doyle, K. Glover, Robust and Optimal Control, Prentice Hall 1996,
   Corollary 13.24 (the Riccati equation of the bounded real lemma).
"""

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from verify import certify

__all__ = ["NormEnclosure", "GramianEnclosure", "gramian_enclosure", "h2_enclosure", "hinf_upper",
           "hinf_lower", "hinf_enclosure", "spectral_norm_enclosure", "brl_matrix"]

#: Relative slacks tried, smallest first, above the float H-infinity estimate.
HINF_SLACKS = (1e-9, 1e-7, 1e-5, 1e-3, 1e-2)


@dataclass(frozen=True)
class NormEnclosure:
    """A proved interval [lower, upper] for a norm, or the reason there is none.

    ``proved`` is True when both ends are proved (upper may be proved alone: then ``lower`` is
    0.0, which is always a valid lower end)."""

    lower: float
    upper: float
    proved: bool
    reason: str

    @property
    def interval(self):
        return [self.lower, self.upper]

    def summary(self):
        return {"lower": self.lower, "upper": self.upper, "proved": self.proved,
                "reason": self.reason}


def _failed(reason):
    return NormEnclosure(0.0, np.inf, False, reason)


def _ball(M):
    return M if not isinstance(M, np.ndarray) else certify.ball_matrix(M)


def _mid(M):
    return np.asarray(M, float) if isinstance(M, np.ndarray) else certify.mid_rad(M)[0]


def _diag(values):
    from flint import arb_mat

    n = len(values)
    out = arb_mat(n, n)
    for i, v in enumerate(values):
        out[i, i] = float(v)
    return out


def _trace(M):
    from flint import arb

    total = arb(0)
    for i in range(M.nrows()):
        total += M[i, i]
    return total


# ---------------------------------------------------------------------------------------------
# H2


@dataclass(frozen=True)
class GramianEnclosure:
    """The controllability Gramian W* of (A, B) enclosed as W -+ factor Y: for every output C,
    tr(C W* C') lies in tr(C W C') -+ factor tr(C Y C') (W, Y float arrays, exact; factor an
    arb; see ``gramian_enclosure``). ``proved`` False: the reason."""

    W: np.ndarray
    Y: np.ndarray
    factor: object
    proved: bool
    reason: str

    def h2_from_traces(self, center, ytrace):
        """The H2 enclosure of an output whose tr(C W C') and tr(C Y C') are the arb values
        ``center`` and ``ytrace``."""
        if not self.proved:
            return _failed(self.reason)
        with certify.working_precision():
            spread = self.factor * ytrace
            hi, lo = center + spread, center - spread
            upper = certify.upper_float(hi.sqrt()) if hi > 0 else 0.0
            lower = certify.lower_float(lo.sqrt()) if lo > 0 else 0.0
        if not np.isfinite(upper):
            return _failed("the Gramian's residual bound is not finite")
        return NormEnclosure(float(lower), float(upper), True, self.reason)

    def h2(self, C):
        """The H2 enclosure of the output y = C x (C a float array or a ball matrix)."""
        if not self.proved:
            return _failed(self.reason)
        with certify.working_precision():
            Cb = _ball(C)
            center = _trace(Cb * certify.ball_matrix(self.W) * Cb.transpose())
            ytrace = _trace(Cb * certify.ball_matrix(self.Y) * Cb.transpose())
        return self.h2_from_traces(center, ytrace)


def gramian_enclosure(A, B, tol=None, candidate=None):
    """Enclose the controllability Gramian of (A, B) for every pair in the balls.

    With T = diag(t) the float certificate's balancing (powers of two), R = A W + W A' + BB'
    and r >= ||T^-1 R T^-1||, s <= lambda_min(-T^-1 (A Y + Y A') T^-1) (both proved in ball
    arithmetic, the scalings exact), R <= r T^2 and A Y + Y A' <= -s T^2, so
    Z = (r / s) Y -+ (W* - W) has A Z + Z A' <= 0, hence Z >= 0: W* lies in W -+ (r / s) Y.
    Everything stays in the original coordinates (two products of n x n ball matrices).

    Parameters
    ----------
    A : ndarray (exact) or flint.arb_mat, shape (n, n)
    B : ndarray or arb_mat, shape (n, m)
    candidate : (HurwitzCertificate, ndarray) or None
        A float certificate and Gramian already computed for a nearby float A (the
        workspace's): only candidates, the proof is made on the balls whatever their origin.

    Returns
    -------
    GramianEnclosure
        Never raises for finite input; ``proved`` False with the reason when A is not proved
        Hurwitz.
    """
    from flint import arb

    from verify.numerics.lyapunov import hurwitz_certificate, refined_lyapunov
    from verify.core.tolerances import DEFAULT

    def failed(reason):
        return GramianEnclosure(None, None, None, False, reason)

    tol = DEFAULT if tol is None else tol
    with certify.working_precision():
        if candidate is not None:
            cert, W = candidate
        else:
            Am, Bm = _mid(A), _mid(B)
            if not (np.isfinite(Am).all() and np.isfinite(Bm).all()):
                return failed("the realization is not finite")
            cert = hurwitz_certificate(Am, tol)
            W = None
        if not cert.certified:
            return failed("no float Hurwitz certificate: " + cert.reason)
        t = certify.powers_of_two(cert.scaling if cert.scaling is not None
                                  else np.ones(len(cert.Y)))
        tt = np.outer(t, t)   # products of powers of two: exact
        if W is None:
            Wb, _ = refined_lyapunov(Am / t[:, None] * t[None, :], (Bm / t[:, None]) @
                                     (Bm / t[:, None]).T)
            W = np.asarray(Wb, float) * tt
        Y, W = (_symmetric(np.asarray(M, float)) for M in (cert.Y, W))
        if not (np.isfinite(W).all() and np.isfinite(Y).all()):
            return failed("the float Gramian or certificate is not finite")
        Ab = _ball(A)
        y_pos = certify.positive_definite(_unbalanced(Y, 0.0, tt))
        if not y_pos.holds:
            return failed("the Lyapunov certificate Y > 0 is not proved: " + y_pos.reason)
        AY = Ab * certify.ball_matrix(Y)
        mid, rad = certify.mid_rad(-(AY + AY.transpose()))
        neg = certify.positive_definite(_unbalanced(mid, rad, tt))
        if not neg.holds or neg.bound is None:
            return failed("A Y + Y A' < 0 not proved: " + neg.reason)
        AW = Ab * certify.ball_matrix(W)
        Bb = _ball(B)
        mid, rad = certify.mid_rad(AW + AW.transpose() + Bb * Bb.transpose())
        r = certify.frobenius_upper(*_unbalanced(mid, rad, tt))
        factor = arb(r) / arb(float(neg.bound))
        return GramianEnclosure(W, Y, factor, True, (
            f"Gramian residual <= {r:.2e} (balanced), Lyapunov certificate with "
            f"A Y + Y A' <= -{neg.bound:.3g} T^2 ({neg.method}), in ball arithmetic"))


def _symmetric(M):
    return np.triu(M) + np.triu(M, 1).T


def _unbalanced(mid, rad, tt):
    """The ball T^-1 M T^-1 from M's (mid, rad): division by powers of two is exact except
    where it underflows, which the added smallest subnormal covers."""
    return mid / tt, rad / tt + 2.0 ** -1073


def h2_enclosure(A, B, C, tol=None):
    """[lo, hi] containing ||C (sI - A)^-1 B||_H2 for every system in the balls.

    Parameters
    ----------
    A : ndarray (exact) or flint.arb_mat, shape (n, n)
    B : ndarray or arb_mat, shape (n, m)
    C : ndarray or arb_mat, shape (p, n)

    Returns
    -------
    NormEnclosure
        Never raises for finite input; ``proved`` False with the reason when A is not proved
        Hurwitz or the Gramian cannot be formed.
    """
    return gramian_enclosure(A, B, tol).h2(C)


# ---------------------------------------------------------------------------------------------
# H-infinity


def brl_matrix(A, B, C, X, gamma):
    """[[A'X + XA + C'C, XB], [B'X, -gamma^2 I]] in ball arithmetic (X a float array, exact;
    gamma a float, exact)."""
    from flint import arb, arb_mat

    Ab, Bb, Cb = _ball(A), _ball(B), _ball(C)
    Xb = certify.ball_matrix(X)
    n, m = Ab.nrows(), Bb.ncols()
    top = Ab.transpose() * Xb
    top = top + top.transpose() + Cb.transpose() * Cb
    XB = Xb * Bb
    g2 = arb(float(gamma)) ** 2
    out = arb_mat(n + m, n + m)
    for i in range(n):
        for j in range(n):
            out[i, j] = top[i, j]
        for j in range(m):
            out[i, n + j] = XB[i, j]
            out[n + j, i] = XB[i, j]
    for j in range(m):
        out[n + j, n + j] = -g2
    return out


def _brl_solution(A, B, C, gamma, eps):
    """The stabilizing X of A'X + XA + C'C + eps I + gamma^-2 X BB' X = 0 (float), or None."""
    n, m = A.shape[0], B.shape[1]
    try:
        X = sla.solve_continuous_are(A, B, C.T @ C + eps * np.eye(n), -gamma ** 2 * np.eye(m))
    except (np.linalg.LinAlgError, ValueError):
        return None
    if not np.isfinite(X).all():
        return None
    return np.triu(X) + np.triu(X, 1).T


def prove_brl(A, B, C, X, gamma):
    """True when X > 0 and the bounded-real LMI at gamma are proved for every system in the
    balls (so ||G||_Hinf <= gamma); (proved, reason)."""
    with certify.working_precision():
        x_pos = certify.positive_definite(X)
        if not x_pos.holds:
            return False, "X > 0 not proved: " + x_pos.reason
        neg = certify.negative_definite(brl_matrix(A, B, C, X, gamma))
        if not neg.holds:
            return False, "the bounded-real LMI not proved: " + neg.reason
        return True, (f"X > 0 and the bounded-real LMI at gamma = {gamma:.10g} proved "
                      f"({neg.method})")


def hinf_upper(A, B, C, estimate, slacks=HINF_SLACKS):
    """A proved upper bound on ||C (sI - A)^-1 B||_Hinf near ``estimate`` (a float upper value
    from ``verify.numerics.norms.hinf_norm``): (gamma or None, X or None, reason).

    gamma = estimate (1 + slack) for the smallest slack whose certificate is proved."""
    Am, Bm, Cm = _mid(A), _mid(B), _mid(C)
    if not (np.isfinite(estimate) and estimate > 0):
        return None, None, f"no finite positive estimate ({estimate})"
    scale = max(float(np.linalg.norm(Cm, 2)) ** 2, 1e-300)
    reason = "no slack tried"
    for slack in slacks:
        gamma = float(estimate * (1 + slack))
        X = _brl_solution(Am, Bm, Cm, gamma * (1 - slack / 4), slack * scale / 4)
        if X is None:
            reason = f"no stabilizing Riccati solution at gamma = {gamma:.6g}"
            continue
        ok, reason = prove_brl(A, B, C, X, gamma)
        if ok:
            return gamma, X, reason
    return None, None, reason


def hinf_lower(A, B, C, omega):
    """A proved lower bound on ||G||_Hinf: |G(j omega) u| / |u| in complex ball arithmetic,
    u the top right singular vector of the float G(j omega)."""
    from flint import acb, acb_mat, arb

    Am, Bm, Cm = _mid(A), _mid(B), _mid(C)
    n = Am.shape[0]
    G = Cm @ np.linalg.solve(1j * omega * np.eye(n) - Am, Bm)
    u = np.linalg.svd(G)[2][0].conj()
    with certify.working_precision():
        M = acb_mat(n, n)
        Ab = _ball(A)
        for i in range(n):
            for j in range(n):
                M[i, j] = -Ab[i, j] + (acb(0, float(omega)) if i == j else 0)
        Bb, Cb = _ball(B), _ball(C)
        ub = acb_mat([[acb(float(z.real), float(z.imag))] for z in u])
        rhs = acb_mat(Bb) * ub
        try:
            v = M.solve(rhs)
        except (ZeroDivisionError, ValueError):
            return 0.0
        y = acb_mat(Cb) * v
        # |z|^2 as a product: arb's ** on a ball containing 0 gives nan (exp(2 log |z|)),
        # which silently turned the bound into 0 wherever an entry of G u is exactly 0
        num, den = arb(0), arb(0)
        for i in range(y.nrows()):
            num += certify.abs2(y[i, 0])
        for i in range(ub.nrows()):
            den += certify.abs2(ub[i, 0])
        q = num / den
        return certify.lower_float(q.sqrt()) if q > 0 else 0.0


def hinf_enclosure(A, B, C, tol=None, balance=False):
    """[lo, hi] containing ||C (sI - A)^-1 B||_Hinf: the float norm (verify.numerics.norms), then
    the bounded real lemma above it and a frequency evaluation below it, both proved.

    ``balance``: first the exact similarity T^-1 A T, T^-1 B, C T with T a diagonal of powers
    of two (scipy.linalg.matrix_balance of the midpoint), which leaves the transfer matrix
    unchanged and makes badly scaled systems (delta^-2 ~ 1e37 beside ones) decidable."""
    from verify.numerics import norms
    from verify.core.errors import VerifyError
    from verify.core.tolerances import DEFAULT

    tol = DEFAULT if tol is None else tol
    if balance:
        A, B, C = _balanced(A, B, C)
    try:
        h = norms.hinf_norm(_mid(A), _mid(B), _mid(C), tol)
    except VerifyError as exc:
        return _failed(f"no float H-infinity norm: {exc}")
    # the Riccati equation of the certificate is solved for G / k with k a power of two near
    # the norm (exact), so that its gamma is near 1 whatever the norm's size
    k = float(certify.powers_of_two([norms.pow2(h.upper)])[0])
    with certify.working_precision():
        Ck = _ball(C) * (1 / k) if not isinstance(C, np.ndarray) else np.asarray(C, float) / k
    gamma, _, reason = hinf_upper(A, B, Ck, h.upper / k)
    lower = hinf_lower(A, B, Ck, h.peak_frequency) * k
    if gamma is None:
        return NormEnclosure(lower, np.inf, False, "upper bound not proved: " + reason)
    return NormEnclosure(lower, gamma * k, True, (
        f"{reason} (for G / {k:g}); lower end at omega = {h.peak_frequency:.4g} in complex "
        "ball arithmetic"))


def _balanced(A, B, C):
    """(T^-1 A T, T^-1 B, C T) in ball arithmetic, T = diag of powers of two."""
    with certify.working_precision():
        mid = _mid(A)
        if not np.isfinite(mid).all():
            return A, B, C
        _, (t, _) = sla.matrix_balance(mid, permute=False, separate=True)
        t = certify.powers_of_two(t)            # so that 1 / t is exact and T^-1 T = I
        T, Ti = _diag(t), _diag(1.0 / t)
        return Ti * _ball(A) * T, Ti * _ball(B), _ball(C) * T


# ---------------------------------------------------------------------------------------------
# spectral norms


def spectral_norm_enclosure(M):
    """[lo, hi] containing ||M||_2 for every M in the ball: sqrt of lambda_max(M'M) enclosed.

    Returns
    -------
    NormEnclosure
    """
    from flint import arb

    with certify.working_precision():
        Mb = _ball(M)
        if Mb.nrows() == 0 or Mb.ncols() == 0:
            return NormEnclosure(0.0, 0.0, True, "empty matrix")
        G = Mb.transpose() * Mb if Mb.ncols() <= Mb.nrows() else Mb * Mb.transpose()
        enc = certify.lambda_max_enclosure(G)
        if enc is None:
            return _failed("lambda_max(M'M) not enclosed")
        lo, hi = max(enc[0], 0.0), max(enc[1], 0.0)
        return NormEnclosure(certify.lower_float(arb(lo).sqrt()),
                             certify.upper_float(arb(hi).sqrt()), True,
                             "sqrt(lambda_max(M'M)) enclosed (Rump's criterion and a "
                             "Rayleigh quotient)")
