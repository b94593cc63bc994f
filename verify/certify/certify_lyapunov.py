"""Hurwitz proofs: a Lyapunov certificate found in floating point, its inequality proved in
ball arithmetic.

``verify.numerics.lyapunov`` decides Hurwitz from a checked float64 solve with its rounding bounded
a priori; here the same certificate Y is put into A Y + Y A' in ball arithmetic (python-flint
arb, the data exact) and both Y > 0 and -(A Y + Y A') > 0 are proved by
``verify.certify.positive_definite``. Then, for every matrix A in the ball (the ball carries
the enclosure of P or Q_rho that A is built from), A is Hurwitz (Lyapunov), and a left
eigenvector in the inequality gives Re(lambda) <= -s / (2 y) with s a lower bound on
lambda_min(-(A Y + Y A')) and y an upper bound on lambda_max(Y).

An unstable verdict needs the inertia of Y, which is proved only by an LDL' in ball
arithmetic (small matrices); otherwise it stays with the float64 certificate.
"""

from dataclasses import dataclass

import numpy as np

from verify import certify
from verify.numerics.lyapunov import hurwitz_certificate
from verify.core.tolerances import DEFAULT

__all__ = ["HurwitzProof", "prove_hurwitz", "prove_lyapunov_inequality"]


@dataclass(frozen=True)
class HurwitzProof:
    """The outcome of proving A Hurwitz in ball arithmetic.

    Attributes
    ----------
    proved : bool
        True when A (every matrix in its ball) is proved Hurwitz.
    decay : float or None
        Proved: every eigenvalue has Re <= -decay.
    abscissa_enclosure : list or None
        [-inf, -decay] when proved (an upper bound on the spectral abscissa).
    reason : str
    """

    proved: bool
    decay: float | None
    reason: str
    norm_bound: float | None = None

    @property
    def abscissa_enclosure(self):
        """[-||A||, -decay]: every eigenvalue has modulus <= ||A||_F (a proved lower end)."""
        if not self.proved:
            return None
        return [-self.norm_bound if self.norm_bound is not None else -np.inf, -self.decay]

    def summary(self):
        return {"proved": self.proved, "decay": self.decay, "reason": self.reason}


def prove_lyapunov_inequality(A, Y):
    """Prove Y > 0 and A Y + Y A' < 0 in ball arithmetic.

    Parameters
    ----------
    A : ndarray (exact float64) or flint.arb_mat, shape (n, n)
    Y : ndarray, shape (n, n), symmetric float64 (exact as given)

    Returns
    -------
    (y_pos, lyap_neg) : two verify.certify.Definiteness
        For Y and for -(A Y + Y A').
    """
    with certify.working_precision():
        Ab = A if not isinstance(A, np.ndarray) else certify.ball_matrix(A)
        Ysym = np.triu(Y) + np.triu(Y, 1).T
        Yb = certify.ball_matrix(Ysym)
        y_pos = certify.positive_definite(Ysym)
        if not y_pos.holds:
            return y_pos, None
        L = Ab * Yb
        return y_pos, certify.positive_definite(-(L + L.transpose()))


def prove_hurwitz(A, Y=None, tol=DEFAULT):
    """Prove A Hurwitz with a float Lyapunov certificate checked in ball arithmetic.

    Parameters
    ----------
    A : ndarray (exact) or flint.arb_mat, shape (n, n)
        A ball matrix stands for every matrix in it.
    Y : ndarray or None
        A certificate (A Y + Y A' ~ -I); found by ``verify.numerics.lyapunov.hurwitz_certificate``
        on the midpoint when None.

    Returns
    -------
    HurwitzProof
        Never raises for a finite input: an undecided proof says why.
    """
    with certify.working_precision():
        if isinstance(A, np.ndarray):
            mid, rad = np.asarray(A, float), np.zeros(np.shape(A))
        else:
            mid, rad = certify.mid_rad(A)
        if not np.isfinite(mid).all():
            return HurwitzProof(False, None, "the matrix is not finite")
        if Y is None:
            cert = hurwitz_certificate(mid, tol)
            if cert.status != "hurwitz" or cert.Y is None:
                return HurwitzProof(False, None, "no float certificate to prove: " + cert.reason)
            Y = cert.Y
        y_pos, neg = prove_lyapunov_inequality(A, Y)
        if not y_pos.holds:
            return HurwitzProof(False, None, "the certificate Y is not proved positive "
                                f"definite ({y_pos.reason})")
        if not neg.holds:
            return HurwitzProof(False, None, "A Y + Y A' < 0 not proved: " + neg.reason)
        top = certify.lambda_max_enclosure(np.triu(Y) + np.triu(Y, 1).T)
        norm = certify.frobenius_upper(mid, rad)
        if neg.bound is None or top is None:
            return HurwitzProof(True, 0.0, "Y > 0 and A Y + Y A' < 0 proved in ball arithmetic "
                                "(no decay bound)", norm)
        from flint import arb

        # in ball arithmetic: a float quotient below the normal range rounds by up to half
        # the smallest subnormal, which no relative factor covers (an adversarial review)
        decay = certify.lower_float(arb(float(neg.bound)) / (2 * arb(float(top[1]))))
        return HurwitzProof(True, float(decay), (
            f"Y > 0 and A Y + Y A' <= -{neg.bound:.3g} I proved in ball arithmetic "
            f"({neg.method}): every eigenvalue has Re <= {-decay:.4g}"), norm)
