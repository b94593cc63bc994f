"""H2 and H-infinity norms with accuracy information.

H2 comes from the controllability Gramian, with a rigorous-in-float64 error bound: if the
computed Gramian W leaves the residual Res = A W + W A' + B B', then the true Gramian differs
from W by the solution of A D + D A' = Res, and -||Res|| I <= Res <= ||Res|| I gives
|D| <= ||Res|| Y_true (Loewner order), where A Y_true + Y_true A' = -I. The Hurwitz
certificate Y of ``verify.numerics.lyapunov`` bounds Y_true <= Y / (1 - r). Hence
|tr(C W C') - ||G||_H2^2| <= ||Res|| tr(C Y C') / (1 - r).

H-infinity comes from the Bruinsma-Steinbuch two-step iteration on the Hamiltonian, returning a
lower bound (a frequency where sigma_max(G(jw)) is attained, evaluated directly) and an upper
bound (a level whose Hamiltonian has no imaginary eigenvalue), never only a midpoint.

References
----------
.. [1] N. A. Bruinsma, M. Steinbuch, "A fast algorithm to compute the H-infinity norm of a
   transfer function matrix", Systems & Control Letters 14 (1990) 287-293.
.. [2] S. Boyd, V. Balakrishnan, P. Kabamba, "A bisection method for computing the H-infinity
   norm of a transfer matrix and related problems", MCSS 2 (1989) 207-219.
"""

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from verify.core.errors import UnstableLoopError, UntrustworthyError
from verify.numerics.lyapunov import hurwitz_certificate, refined_lyapunov
from verify.core.tolerances import DEFAULT

__all__ = ["H2Result", "HinfResult", "h2_norm", "h2_of_outputs", "hinf_norm",
           "frequency_response", "sigma_max"]


@dataclass(frozen=True)
class H2Result:
    """An H2 norm with its error bound.

    Attributes
    ----------
    value : float
        ||G||_H2 from the Gramian.
    lower, upper : float
        Bounds from the Gramian residual (see module docstring).
    gramian : ndarray, shape (n, n)
        The controllability Gramian W (symmetric).
    certificate : HurwitzCertificate
    residual : float
        ||A W + W A' + BB'||_2 plus its rounding bound.
    """

    value: float
    lower: float
    upper: float
    gramian: np.ndarray
    certificate: object
    residual: float

    @property
    def relative_error(self):
        if self.value > 0:
            return (self.upper - self.lower) / (2 * self.value)
        # a zero norm known exactly (a zero input or output: the enclosure is [0, 0]) has no
        # error; a zero value with a wider enclosure has an unbounded relative one
        return 0.0 if self.upper == self.lower == 0 else np.inf

    def summary(self):
        return {"value": self.value, "lower": self.lower, "upper": self.upper,
                "relative_error": self.relative_error}


@dataclass(frozen=True)
class HinfResult:
    """An H-infinity norm as an interval [lower, upper] and the peak frequency."""

    lower: float
    upper: float
    peak_frequency: float
    iterations: int

    @property
    def value(self):
        return self.upper

    def summary(self):
        return {"lower": self.lower, "upper": self.upper, "peak_frequency": self.peak_frequency}


def _require_hurwitz(A, tol):
    cert = hurwitz_certificate(A, tol)
    if not cert.certified:
        raise not_hurwitz_error(cert)
    return cert


def not_hurwitz_error(cert):
    """The error of a realization that is not certified Hurwitz: UnstableLoopError when the
    certificate proves it unstable, UntrustworthyError when it cannot decide."""
    text = f"the realization is not certified Hurwitz: {cert.reason}"
    if cert.status == "unstable":
        return UnstableLoopError(text + " (proved unstable)")
    return UntrustworthyError(text)


def controllability_gramian(A, B, cert):
    """W solving A W + W A' + B B' = 0, and a bound on the norm of its residual.

    Solved, with extended-precision iterative refinement, in the certificate's balanced
    coordinates (Ab = T^-1 A T, Bb = T^-1 B, W = T Wb T, exact since T holds powers of two).
    With Y = T Yb T, the bound r_b on ||Res_b|| bounds the error of tr(C W C') by
    r_b tr(C Y C') / (1 - r).

    Returns
    -------
    W : ndarray (longdouble), shape (n, n)
    bound : float
    """
    t = cert.scaling if cert.scaling is not None else np.ones(A.shape[0])
    Ab = A / t[:, None] * t[None, :]
    Bb = B / t[:, None]
    Wb, bound = refined_lyapunov(Ab, Bb @ Bb.T)
    t_x = np.asarray(t, np.longdouble)
    return t_x[:, None] * Wb * t_x[None, :], bound


def h2_of_outputs(W, Y, residual, certificate, Cs):
    """H2 norms of several outputs y = C_k x sharing one Gramian.

    Returns a list of (value, lower, upper).
    """
    scale = residual / (1 - certificate.residual)
    out = []
    for C in Cs:
        t = float(np.trace(np.asarray(C, W.dtype) @ W @ np.asarray(C, W.dtype).T))
        e = scale * float(np.trace(C @ Y @ C.T))
        lo, hi = max(t - e, 0.0), t + e
        out.append((np.sqrt(max(t, 0.0)), np.sqrt(lo), np.sqrt(hi)))
    return out


def h2_norm(A, B, C, tol=DEFAULT, max_relative_error=None, certificate=None):
    """H2 norm of the strictly proper G(s) = C (sI - A)^-1 B.

    Parameters
    ----------
    A : ndarray, shape (n, n)
        Must be certified Hurwitz.
    B : ndarray, shape (n, m)
    C : ndarray, shape (p, n)
    tol : Tolerances
    max_relative_error : float, optional
        Refuse the answer when its error bound is wider than this (relative); default
        ``tol.h2_relative_error``.
    certificate : HurwitzCertificate, optional
        A certificate already computed for this A (saves the solve).

    Returns
    -------
    H2Result

    Raises
    ------
    UntrustworthyError
        A is not certified Hurwitz, or the error bound is too wide.
    """
    if max_relative_error is None:
        max_relative_error = tol.h2_relative_error
    cert = certificate if certificate is not None else _require_hurwitz(A, tol)
    if not cert.certified:
        raise not_hurwitz_error(cert)
    W, residual = controllability_gramian(A, B, cert)
    (value, lo, hi), = h2_of_outputs(W, cert.Y, residual, cert, [C])
    result = H2Result(value, lo, hi, W, cert, residual)
    if result.relative_error > max_relative_error:
        raise UntrustworthyError(
            f"H2 error bound {result.relative_error:.1e} (relative) exceeds "
            f"{max_relative_error:.0e}: Gramian residual {residual:.1e}")
    return result


def frequency_response(A, B, C, omegas, D=None):
    """G(j w) for each w, shape (len(omegas), p, m), via a Hessenberg reduction of A."""
    H, Z = sla.hessenberg(A, calc_q=True)
    Bz, Cz = Z.T @ B, C @ Z
    n = A.shape[0]
    out = np.empty((len(omegas), C.shape[0], B.shape[1]), dtype=complex)
    for k, w in enumerate(omegas):
        out[k] = Cz @ np.linalg.solve(1j * w * np.eye(n) - H, Bz)
        if D is not None:
            out[k] += D
    return out


def sigma_max(A, B, C, omega, D=None):
    """Largest singular value of G(j omega)."""
    G = frequency_response(A, B, C, [omega], D)[0]
    return float(np.linalg.svd(G, compute_uv=False)[0])


def _hamiltonian(A, B, C, gamma):
    return np.block([[A, B @ B.T / gamma**2], [-C.T @ C, -A.T]])


def _imaginary_frequencies(A, B, C, gamma, tol):
    H = _hamiltonian(A, B, C, gamma)
    eigs = np.linalg.eigvals(H)
    band = tol.imaginary_axis * np.linalg.norm(H, 1)
    freqs = np.sort(np.abs(eigs[np.abs(eigs.real) <= band].imag))
    return freqs


def pow2(x):
    """The power of two nearest x (> 0): scaling by it is exact in floating point."""
    return float(2.0 ** np.round(np.log2(x))) if x > 0 and np.isfinite(x) else 1.0


def hinf_norm(A, B, C, tol=DEFAULT, max_iterations=60):
    """H-infinity norm of G(s) = C (sI - A)^-1 B by the Bruinsma-Steinbuch iteration.

    The iteration runs on an exactly scaled copy (every factor a power of two): the balancing
    similarity of the Hurwitz certificate (A -> T^-1 A T, B -> T^-1 B, C -> C T), a scalar c
    moved from C to B, and the frequency scaling s = a sigma, so that
    ||G||_Hinf = ||(C T / c)(sI - T^-1 A T / a)^-1 (c T^-1 B)||_Hinf / a. Badly scaled loops
    (a high-gain observer, delta^-2 ~ rho^6 against entries of order one) would otherwise
    defeat the Hamiltonian's imaginary-axis test.

    Parameters
    ----------
    A : ndarray, shape (n, n)
        Must be certified Hurwitz.
    B, C : ndarray
    tol : Tolerances
        Uses ``hinf_relative_gap`` and ``imaginary_axis``.

    Returns
    -------
    HinfResult
        ``lower`` is sigma_max(G(j w*)) at the returned peak frequency w*; ``upper`` is a level
        whose Hamiltonian has no eigenvalue within ``imaginary_axis`` of the axis.

    Raises
    ------
    UntrustworthyError
        A is not certified Hurwitz, or the iteration does not close the gap.
    """
    cert = _require_hurwitz(A, tol)
    t = cert.scaling if cert.scaling is not None else np.ones(A.shape[0])
    Ab, Bb, Cb = A / t[:, None] * t[None, :], B / t[:, None], C * t[None, :]
    c = pow2(np.sqrt(np.linalg.norm(Cb, 2) / max(np.linalg.norm(Bb, 2), 1e-300)))
    first = None
    for a in _frequency_scales(Ab):
        try:
            h = _bruinsma_steinbuch(Ab / a, Bb * c, Cb / c, tol, max_iterations)
        except UntrustworthyError as exc:
            first = first or (f"{exc} (on the copy scaled by s = {a:g} sigma: divide its "
                              f"levels by {a:g} for the original system)")
            continue
        return HinfResult(h.lower / a, h.upper / a, h.peak_frequency * a, h.iterations)
    raise UntrustworthyError(first + "; other frequency scalings (the slow poles') failed too")


def _frequency_scales(A):
    """Powers of two a for the frequency scaling s = a sigma, tried in turn (a generator: the
    poles are computed only when ||A||'s scale has failed): ||A|| first; then, for a stiff A
    (poles on several time scales), the scales of its slowest poles and 1. With a = ||A||
    alone, a peak on the slow scale sits at |sigma| ~ (slow / fast) where the Hamiltonian's
    imaginary-axis test cannot tell its eigenvalues from the axis (the high-gain loop
    A - rho BB'P at rho >= 2000: poles -4.8e3 and -0.5 +- 0.4i)."""
    first = float(pow2(np.linalg.norm(A, 2)))
    yield first
    poles = np.abs(np.linalg.eigvals(A))
    poles = poles[poles > 0]
    rest = [pow2(poles.min()), pow2(np.sqrt(poles.min() * poles.max()))] if poles.size else []
    for a in dict.fromkeys(float(a) for a in rest + [1.0]):
        if a != first:
            yield a


def _bruinsma_steinbuch(A, B, C, tol, max_iterations):
    poles = np.linalg.eigvals(A)
    candidates = [0.0] + sorted({float(abs(p)) for p in poles if abs(p.imag) > 0} |
                                {float(abs(p.imag)) for p in poles if abs(p.imag) > 0})
    values = [sigma_max(A, B, C, w) for w in candidates]
    k = int(np.argmax(values))
    lower, peak = values[k], candidates[k]
    if lower == 0.0:
        return HinfResult(0.0, 0.0, 0.0, 0)
    for iteration in range(1, max_iterations + 1):
        gamma = (1 + 2 * tol.hinf_relative_gap) * lower
        freqs = _imaginary_frequencies(A, B, C, gamma, tol)
        if freqs.size == 0:
            return HinfResult(lower, gamma, peak, iteration)
        mids = (freqs[:-1] + freqs[1:]) / 2 if freqs.size > 1 else freqs
        trial = [sigma_max(A, B, C, w) for w in np.concatenate([mids, freqs])]
        j = int(np.argmax(trial))
        if trial[j] <= lower:
            # Near the peak the Hamiltonian's eigenvalues leave the axis by less than rounding:
            # raise the level until none is imaginary, and report the wider (honest) gap.
            return _widened_upper_bound(A, B, C, lower, peak, iteration, tol)
        lower, peak = trial[j], float(np.concatenate([mids, freqs])[j])
    raise UntrustworthyError(f"H-infinity iteration did not converge in {max_iterations} steps")


def _widened_upper_bound(A, B, C, lower, peak, iteration, tol, max_gap=1e-3):
    gap = 2 * tol.hinf_relative_gap
    while gap <= max_gap:
        gap *= 4
        gamma = (1 + gap) * lower
        if _imaginary_frequencies(A, B, C, gamma, tol).size == 0:
            return HinfResult(lower, gamma, peak, iteration)
    raise UntrustworthyError(
        f"H-infinity: no level within {max_gap:.0e} of the lower bound {lower:.6g} has a "
        "Hamiltonian free of imaginary eigenvalues")
