"""Structured H2 norms, pairwise norms and Hurwitz certificates of the sync-error loops.

The Gramian W and, when needed, the certificate solve Y (right-hand side I) come from
``verify.structured.kron`` (Schur coordinates) and are checked by ``verify.structured.kron_check``
in the original coordinates: ||A W + W A^T + B B^T|| <= r_W and ||A Y + Y A^T + I|| <= r_Y < 1,
rounding included. Then, exactly as for the dense path (``verify.numerics.norms``), the true
Gramian differs from W by at most r_W Y_true (Loewner order), and Y_true <= Y / (1 - r_Y) once A is
Hurwitz, so |tr(C W C^T) - ||G||_H2^2| <= r_W tr(C Y C^T) / (1 - r_Y). Where the cascade's
structure allows, the certificate solve covers only the part of the cascade after x-bar
(``_certificate_traces``).

Hurwitz, structurally: the cascade is block triangular, so its spectrum is the union of its
types' spectra; a type not coupled through the graph has the spectrum of its agent block
(I kron F), and the coupled type I kron F + gamma L-bar kron I (gamma < 0) has the spectrum
{lambda(F) + gamma mu(L-bar)} (a Kronecker sum). So the loop is Hurwitz when each uncoupled
F is, and when Re mu(L-bar) >= alpha and Re lambda(F) <= beta < -gamma alpha for the coupled
one: alpha from a checked Lyapunov certificate of -L-bar (graph-sized, in float64 with its
rounding bounded, as ``verify.numerics.lyapunov``), beta from a checked certificate of F - beta I
(agent-sized). Eigenvalues computed in floating point are used only to choose shifts.
"""

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from verify.structured import kron, kron_check, kron_refine
from verify.core.errors import UntrustworthyError
from verify.structured.kron_solve import quasi_sylvester
from verify.numerics.norms import not_hurwitz_error
from verify.numerics.lyapunov import (HurwitzCertificate, hurwitz_certificate, norm2_upper,
                             residual_rounding_bound)
from verify.core.tolerances import DEFAULT, EPS, EPS_EXTENDED

__all__ = ["StructuredCertificate", "StructuredH2", "structured_certificate",
           "structured_h2", "graph_decay", "pairwise_from_traces", "spectral_abscissa",
           "quasi_eigenvalues", "rump_positive_definite"]


@dataclass(frozen=True)
class StructuredCertificate(HurwitzCertificate):
    """A Hurwitz decision for a KronLoop built from agent- and graph-sized certificates.

    A ``verify.numerics.lyapunov.HurwitzCertificate`` (same status, decay and reason, read the same
    way by the claims) whose ``Y`` is None: the certificate is the set of its parts, listed in
    ``parts``; ``graph`` is the ``GraphDecay`` it used (None when no type is coupled).
    """

    parts: tuple = ()
    graph: object = None

    def summary(self):
        return {**super().summary(), "method": "structured (block triangular, Kronecker sum)"}


def graph_decay(U, T, Lbar, tol=DEFAULT):
    """alpha > 0 with Re mu >= alpha for every eigenvalue mu of L-bar, or None.

    A candidate Y = U Y~ U^T from T~ Y~ + Y~ T~^T = I (T~ = T - shift I quasi-triangular, in
    Schur coordinates) is checked in the original coordinates: R = As Y + Y As^T - I
    (As = L-bar - shift I) with ||R|| <= r < 1, rounding included, and Y > 0 (Rump's
    criterion, ``rump_positive_definite``) give L-bar Y + Y L-bar^T >= (1 - r) I + 2 shift Y,
    so Re mu >= alpha = shift + (1 - r) / (2 lmax(Y)). Half the smallest computed Re mu is
    tried first: alpha >= that shift whenever it is certified, while the unshifted
    certificate proves at most twice that shift (alpha <= min Re mu), and less on a
    non-normal L-bar; the shift 0 only when the first fails: one graph-sized solve, not two.

    Returns
    -------
    GraphDecay or None, and a reason
    """
    k = T.shape[0]
    best, reason = None, ""
    shift0 = 0.5 * float(np.min(np.diag(T)))
    for shift in (shift0, 0.0) if shift0 > 0 else (0.0,):
        if best is not None:
            break
        Ts = T - shift * np.eye(k)
        Yt = quasi_sylvester(Ts, 0.0, Ts, 0.0, np.eye(k))
        Y = U @ Yt @ U.T
        Y = (Y + Y.T) / 2
        As = Lbar - shift * np.eye(k)
        R = As @ Y + Y @ As.T - np.eye(k)
        r = norm2_upper(R) + residual_rounding_bound(As, Y, 1.0)
        if not np.isfinite(r) or r > tol.lyapunov_residual:
            reason = f"graph certificate residual {r:.1e} exceeds {tol.lyapunov_residual:.0e}"
            continue
        if not rump_positive_definite(Y):
            reason = "graph certificate Y is not proved positive definite (Rump's criterion)"
            continue
        y_max = norm2_upper(Y)
        alpha = shift + (1 - r) / (2 * y_max)
        if best is None or alpha > best.alpha:
            best = GraphDecay(float(alpha), float(r), float(shift))
            reason = (f"L-bar: checked Lyapunov certificate (residual {r:.1e}, shift "
                      f"{shift:.3g}): Re mu >= {alpha:.4g}")
    return best, reason


@dataclass(frozen=True)
class GraphDecay:
    """Re mu(L-bar) >= alpha, proved by a certificate with this residual and shift."""

    alpha: float
    residual: float
    shift: float


def rump_positive_definite(Y):
    """True when the symmetric Y is proved positive definite in float64: a floating-point
    Cholesky factorization of Y - c I succeeds with c = 1.1 (k + 1) k eps max(diag Y), which
    bounds the backward error of that factorization (S. M. Rump, BIT 46, 2006). False: not
    proved (Y may still be definite by less than c)."""
    k = Y.shape[0]
    c = 1.1 * (k + 1) * k * EPS * float(np.max(np.abs(np.diag(Y))))
    try:
        sla.cholesky(Y - c * np.eye(k), lower=True, check_finite=True)
    except (np.linalg.LinAlgError, ValueError):
        return False
    return True


def _coupled_type(F, gamma, alpha, tol):
    """Decay of I kron F + gamma L-bar kron I from Re mu >= alpha: (decay or None, reason).

    A checked certificate of F - beta I (beta a fraction of |gamma| alpha) proves Re lambda(F)
    <= beta - its decay. Where beta is tiny (long rings and paths make alpha small) and F has
    eigenvalues on the axis (integrators), that certificate is too ill-conditioned for float64;
    then Re lambda(F) <= 0, decided as ``cond.closed_lhp`` decides it (exactly, by the
    characteristic polynomial over Q, when an eigenvalue is near the axis), gives decay
    |gamma| alpha."""
    from verify.numerics.conditions import closed_lhp

    if not (np.isreal(gamma) and gamma < 0):
        return None, f"coupling {gamma} is not a negative real: no structured argument"
    margin = -gamma * alpha
    for fraction in (0.5, 0.9):
        beta = fraction * margin
        cert = hurwitz_certificate(F - beta * np.eye(F.shape[0]), tol)
        if cert.certified:
            decay = margin - beta + cert.decay_bound
            return decay, (f"agent block: F - {beta:.3g} I certified Hurwitz, so every "
                           f"eigenvalue of the coupled type has Re <= {-decay:.4g}")
    lhp = closed_lhp(F, tol)
    if lhp.holds:
        return margin, (f"agent block: every eigenvalue of F has Re <= 0 ({lhp.reason}), so "
                        f"every eigenvalue of the coupled type has Re <= {-margin:.4g}")
    verdict = "false" if lhp.holds is False else "not decided"
    return None, (f"agent block: F - beta I not certified Hurwitz for beta up to "
                  f"{0.9 * margin:.3g} (= 0.9 |gamma| alpha): {cert.reason}; and Re "
                  f"lambda(F) <= 0 is {verdict}: {lhp.reason}")


def structured_certificate(kl, sf, tol=DEFAULT, graph=None):
    """Decide whether the cascade ``kl`` is Hurwitz from its parts (module docstring).

    ``graph`` is ``graph_decay``'s answer for this L-bar when already computed (it does not
    depend on rho or the agent).

    Returns
    -------
    StructuredCertificate
        ``undecided`` when a part cannot be certified (the reason names it); ``unstable``
        when an uncoupled agent block is certified unstable.
    """
    parts, decays, residuals = [], [], []
    alpha, alpha_reason = None, ""
    for s in range(kl.types):
        F, gamma, name = kl.F[(s, s)], kl.gamma[s], kl.names[s]
        if gamma == 0:
            cert = hurwitz_certificate(F, tol)
            parts.append(f"{name}: {cert.reason}")
            residuals.append(cert.residual)
            if cert.status == "unstable":
                return StructuredCertificate(
                    "unstable", cert.unstable_count * kl.size, None, cert.residual, None,
                    f"type {name}: its agent block is certified unstable, and the loop has "
                    f"N - 1 copies of it: {cert.reason}", parts=tuple(parts))
            if not cert.certified:
                return _undecided(parts, residuals, f"type {name}: {cert.reason}")
            decays.append(cert.decay_bound)
            continue
        if alpha is None:
            alpha, alpha_reason = graph if graph is not None else graph_decay(
                sf.U, sf.T, kl.Lbar, tol)
            parts.append(alpha_reason)
            if alpha is None:
                return _undecided(parts, residuals, alpha_reason)
        decay, reason = _coupled_type(F, gamma, alpha.alpha, tol)
        parts.append(f"{name}: {reason}")
        if decay is None:
            return _undecided(parts, residuals, f"type {name}: {reason}")
        decays.append(decay)
    decay = float(min(decays))
    return StructuredCertificate(
        "hurwitz", 0, decay, float(max(residuals, default=0.0)), None,
        f"block-triangular cascade of certified blocks: every eigenvalue has Re <= "
        f"{-decay:.4g}", parts=tuple(parts), graph=alpha)


def _undecided(parts, residuals, reason):
    return StructuredCertificate("undecided", None, None, float(max(residuals, default=np.inf)),
                                 None, reason, parts=tuple(parts))


@dataclass(frozen=True)
class StructuredH2:
    """||T_{w x-bar}||_H2 from the structured Gramian, with its error bound.

    Attributes
    ----------
    value, lower, upper : float
    K : ndarray (k, k)
        Block traces tr(W_ij) of the x-bar Gramian in the original coordinates (Hermitian).
    KY : ndarray (k, k)
        Block traces bounding those of Y_true (``_certificate_traces``).
    scale : float
        |tr(S D S^T)| <= scale (the same form of KY) for an x-bar selector S, D the error of
        the Gramian.
    residual : float
        ||Res_W|| in the original coordinates (bound).
    certificate : StructuredCertificate
    details : dict
        The residuals in Schur coordinates and the Schur defects.
    """

    value: float
    lower: float
    upper: float
    K: np.ndarray
    KY: np.ndarray
    scale: float
    residual: float
    certificate: StructuredCertificate
    details: dict
    method: str = "structured"

    @property
    def relative_error(self):
        return (self.upper - self.lower) / (2 * self.value) if self.value > 0 else np.inf

    def summary(self):
        return {"value": self.value, "lower": self.lower, "upper": self.upper,
                "relative_error": self.relative_error, "method": self.method}

    def pairwise_max(self, N, n=None):
        """(pair, value, lower, upper, max_lower, max_upper) of the largest pairwise norm."""
        return pairwise_from_traces(self.K, self.KY, self.scale)


def quasi_eigenvalues(T):
    """Eigenvalues of an upper quasi-triangular T from its 1 x 1 and 2 x 2 diagonal blocks."""
    k = T.shape[0]
    out, i = [], 0
    while i < k:
        if i + 1 < k and T[i + 1, i] != 0:
            out.extend(np.linalg.eigvals(T[i:i + 2, i:i + 2]))
            i += 2
        else:
            out.append(T[i, i])
            i += 1
    return np.asarray(out, complex)


def spectral_abscissa(kl, sf):
    """The computed spectral abscissa of the cascade (floating point, not a proof): the
    largest real part of the agent blocks' eigenvalues, and for a coupled type of
    lambda(F) + gamma mu with mu the eigenvalues of L-bar's Schur form."""
    mus = quasi_eigenvalues(sf.T)
    best = -np.inf
    for s in range(kl.types):
        lam = np.linalg.eigvals(kl.F[(s, s)])
        if kl.gamma[s] != 0:
            lam = (lam[:, None] + kl.gamma[s] * mus[None, :]).ravel()
        best = max(best, float(np.max(lam.real)))
    return best


def pairwise_from_traces(K, KY, scale):
    """The largest ||T_{w (x_i - x_j)}||_H2 over all pairs from block traces.

    ||x_i - x_j||^2 = K_ii + K_jj - 2 Re K_ij (with x-bar_N = 0: row and column N of K are
    zero), its error at most scale (KY_ii + KY_jj - 2 Re KY_ij).

    Returns
    -------
    tuple
        ((i, j) 1-based, value, lower, upper of that pair, largest lower bound over pairs,
        largest upper bound over pairs).
    """
    k = K.shape[0]
    N = k + 1
    Kf = np.zeros((N, N))
    Kf[:k, :k] = K.real
    d = np.diag(Kf)
    sq = d[:, None] + d[None, :] - 2 * Kf
    Sf = np.zeros((N, N))
    Sf[:k, :k] = KY.real
    ds = np.diag(Sf)
    err = scale * (ds[:, None] + ds[None, :] - 2 * Sf)
    iu = np.triu_indices(N, 1)
    vals = sq[iu]
    m = int(np.argmax(vals))
    i, j = int(iu[0][m]) + 1, int(iu[1][m]) + 1
    t, e = vals[m], err[iu][m]
    lo_all = np.sqrt(np.maximum(vals - err[iu], 0.0))
    hi_all = np.sqrt(np.maximum(vals + err[iu], 0.0))
    return ((i, j), float(np.sqrt(max(t, 0.0))), float(np.sqrt(max(t - e, 0.0))),
            float(np.sqrt(t + e)), float(lo_all.max()), float(hi_all.max()))


def _checked_solve(kl, sf, identity, refine):
    """(candidate, residual bound, how) of the Gramian (or, with ``identity``, of the
    certificate equation) in the original coordinates: the float64 structured solve, then,
    when ``refine`` (a residual bound above which to refine) is exceeded, its iterative
    refinement with the residual in extended precision (``verify.structured.kron_refine``)."""
    W = kron_check.to_original(kl, sf, kron.gramian(kl, sf, identity=identity))
    r, _ = kron_check.original_residual(kl, W, identity=identity)
    if refine is None or not r > refine:
        return W, r, None
    ref = kron_refine.refine(kl, sf, W, identity=identity)
    if not ref.residual < r:
        return W, r, ref
    return ref.W, ref.residual, ref


def _traces(W):
    """The x-bar block traces, in float64 whatever the candidate's precision."""
    return np.asarray(kron_check.block_traces(W), float)


def _certificate_traces(kl, sf, tol, refine=None):
    """(KY, factor, r, how): block traces KY with tr(S Y_true S^T) <= factor * (the same form
    of KY) for every x-bar selector S, from the cheapest certificate solve that gives them.

    When the x-bar type is not coupled through the graph and feeds only on type 1 (both
    protocols), unit noise on every state gives x-bar = G_0 (w_0 + F_01 z), z the first
    output of the rest of the cascade under unit noise, G_0 = I kron g, g = (sI - F_00)^-1.
    So for S = s^T kron I: ||S G_0||_H2^2 = ||s||^2 ||g||_H2^2 and ||S G_0 F_01 G_rest||_H2
    <= ||g F_01||_Hinf ||(s^T kron I) G_rest||_H2: KY = ||g||_H2^2 I + ||g F_01||_Hinf^2
    KY_rest / (1 - r_rest), with KY_rest from the certificate solve of the rest alone (no
    x-bar blocks, and none of the complex ones when F_00 has complex eigenvalues). Otherwise
    the certificate solve of the whole cascade. ``refine``: refine the certificate solve
    when its residual exceeds this (``_checked_solve``).
    """
    from verify.numerics import norms

    chain_head = (kl.gamma[0] == 0 and kl.types > 1
                  and all(key in ((0, 0), (0, 1)) for key in kl.F if 0 in key))
    if chain_head:
        rest = kl.tail()
        Y, r_rest, ref = _checked_solve(rest, sf.tail(), True, refine)
        KY_rest = _traces(Y)
        del Y
        refined = f", {ref.describe()}" if ref is not None else ""
        F00 = kl.F[(0, 0)]
        I = np.eye(F00.shape[0])
        h2 = norms.h2_norm(F00, I, I, tol).upper
        gain = norms.hinf_norm(F00, kl.F[(0, 1)], I, tol).upper
        if not r_rest < 1:
            return None, 1.0, r_rest, "certificate solve of the cascade after x-bar" + refined
        KY = h2**2 * np.eye(kl.size) + gain**2 / (1 - r_rest) * KY_rest
        return KY, 1.0, r_rest, ("certificate solve of the cascade after x-bar, with the "
                                 f"x-bar agent's ||g||_H2 = {h2:.4g} and ||g F_01||_Hinf = "
                                 f"{gain:.4g}" + refined)
    Y, r_Y, ref = _checked_solve(kl, sf, True, refine)
    KY = _traces(Y)
    how = "certificate solve (right-hand side I)" + (f", {ref.describe()}" if ref else "")
    return KY, 1.0 / (1 - r_Y) if r_Y < 1 else np.inf, r_Y, how


#: Refined, the certificate solve's residual is pushed below this (its factor 1 / (1 - r)).
CERTIFICATE_REFINE = 0.05
#: Refinement holds the candidate in longdouble beside its float64 copy, the residual and the
#: correction: about this many times one solve's ``footprint``.
REFINE_MEMORY = 3


def structured_h2(kl, tol=DEFAULT, max_relative_error=None, schur=None, certificate=None,
                  refine=True):
    """||T_{w x-bar}||_H2 of a KronLoop with a rigorous-in-float64 error bound.

    Parameters
    ----------
    kl : KronLoop
    tol : Tolerances
    max_relative_error : float, optional
        Refuse an answer whose bound is wider (default ``tol.h2_relative_error``).
    schur : SchurForm, optional
        Reuse a Schur form already computed for ``kl``.
    certificate : StructuredCertificate, optional
        Reuse a certificate already computed for ``kl``.
    refine : bool
        When the float64 bound is wider than ``max_relative_error`` (or there is none),
        refine the Gramian and the certificate solve with their residuals in extended
        precision (``verify.structured.kron_refine``) before refusing.

    Returns
    -------
    StructuredH2
        ``details["refined"]`` says whether (and how) the candidates were refined.

    Raises
    ------
    UntrustworthyError
        Not certified Hurwitz, or the bound is still too wide (or missing) after
        refinement; the message estimates the precision a solve would need.
    """
    if max_relative_error is None:
        max_relative_error = tol.h2_relative_error
    sf = schur if schur is not None else kron.schur_form(kl)
    cert = certificate if certificate is not None else structured_certificate(kl, sf, tol)
    if not cert.certified:
        raise not_hurwitz_error(cert)
    W, res_W, KY_parts = _both_solves(kl, sf, tol)
    first = _assemble(kl, cert, _traces(W), res_W, *KY_parts)
    if _acceptable(first, max_relative_error) or not refine:
        del W
        return _checked(first, max_relative_error)
    need, free = REFINE_MEMORY * footprint(kl), available_memory()
    if free is not None and need > free:
        del W
        first.details["refined"] = (f"not refined: extended-precision refinement needs about "
                                    f"{need / 2**30:.1f} GB, {free / 2**30:.1f} GB free")
        return _checked(first, max_relative_error, note=first.details["refined"])
    # the float64 bound is too wide: refine both solves, the Gramian only as far as needed
    ref = kron_refine.refine(kl, sf, W)
    del W
    K, res_W = _traces(ref.W), ref.residual
    del ref.W
    KY_parts = _certificate_traces(kl, sf, tol, refine=CERTIFICATE_REFINE)
    second = _assemble(kl, cert, K, res_W, *KY_parts)
    second.details["refined"] = ref.describe()
    best = second if _width(second) <= _width(first) else first
    return _checked(best, max_relative_error, refinement=ref, certificate_residual=KY_parts[2])


def footprint(kl):
    """Bytes of one structured solve's blocks of ``kl`` (Schur coordinates, complex at worst,
    plus the candidate in the original coordinates): the estimate that decides whether two
    solves may run at once."""
    dims = kl.dims()
    pairs = sum(dims[s] * dims[t] for s in range(kl.types) for t in range(s, kl.types))
    return pairs * kl.size**2 * (16 + 8)


def available_memory():
    """Bytes of physical memory free now (Linux, macOS), or None where unknown."""
    import os

    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def _both_solves(kl, sf, tol):
    """The Gramian and the certificate traces, the two independent structured solves run on
    two threads (numpy's BLAS and LAPACK calls release the GIL; on a 2-core machine the
    certificate solve then costs little wall time), or one after the other when both at once
    would take more than half the free memory (at N = 5000 the Gramian alone holds ~13 GB).
    Each thread's results are its own."""
    from concurrent.futures import ThreadPoolExecutor

    free = available_memory()
    if free is not None and 2 * footprint(kl) > free / 2:
        W, res_W, _ = _checked_solve(kl, sf, False, None)
        return W, res_W, _certificate_traces(kl, sf, tol)
    with ThreadPoolExecutor(max_workers=2) as pool:
        certificate = pool.submit(_certificate_traces, kl, sf, tol)
        W, res_W, _ = _checked_solve(kl, sf, False, None)
        return W, res_W, certificate.result()


def _assemble(kl, cert, K, res_W, KY, scale, r_Y, how):
    """The StructuredH2 from the traces and residuals (KY None: no bound)."""
    t = float(np.trace(K))
    details = {"residual_W": res_W, "residual_Y": r_Y, "error_bound": how}
    if KY is None or not r_Y < 1:
        return StructuredH2(float(np.sqrt(max(t, 0.0))), 0.0, np.inf, K, KY, np.inf,
                            float(res_W), cert, details)
    scale = res_W * scale
    e = scale * float(np.trace(KY))
    return StructuredH2(float(np.sqrt(max(t, 0.0))), float(np.sqrt(max(t - e, 0.0))),
                        float(np.sqrt(t + e)), K, KY, float(scale), float(res_W), cert,
                        details)


def _width(h):
    return h.relative_error if np.isfinite(h.upper) else np.inf


def _acceptable(h, max_relative_error):
    return np.isfinite(h.upper) and h.relative_error <= max_relative_error


def _checked(h, max_relative_error, refinement=None, certificate_residual=None, note=None):
    """``h`` if its bound is narrow enough, else UntrustworthyError with the reason."""
    if _acceptable(h, max_relative_error):
        return h
    tried = (f"; {refinement.describe()}" if refinement is not None else
             f"; {note}" if note else "")
    if not np.isfinite(h.upper):
        r_Y = h.details["residual_Y"]
        digits, name = kron_refine.precision_needed(r_Y if certificate_residual is None
                                                    else max(r_Y, certificate_residual))
        raise UntrustworthyError(
            f"H2 = {h.value:.6g} has no error bound: the certificate solve's residual "
            f"{r_Y:.1e} is not below 1{tried} (the loop under unit noise is too "
            "ill-conditioned for a float64 solve, as for long paths and rings; a solve "
            f"carrying about {digits} significant digits, {name}, would be needed)")
    digits, name = kron_refine.precision_needed(
        h.relative_error * EPS / EPS_EXTENDED if refinement is not None
        else h.relative_error, max_relative_error)
    raise UntrustworthyError(
        f"H2 = {h.value:.6g} with error bound {h.relative_error:.1e} (relative), wider than "
        f"{max_relative_error:.0e}: structured Gramian residual {h.residual:.1e}{tried} (an "
        f"ill-conditioned loop, as for long paths and rings; about {digits} significant "
        f"digits, {name}, would be needed)")
