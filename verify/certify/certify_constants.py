"""The paper's constants M (Theorem 1) and W (Theorem 2), and the corrected M_c, W_c, proved.

Every factor is enclosed: ||P^-1|| and tr(P^-1) from the enclosure of P (``verify.
certify_riccati``), ||B'P|| likewise, ||Pi||, ||L-bar|| from the graph's exact weights,
X = (B'B)^-1 B'E exactly over Q (B of full column rank; E = BX is cond.imE_in_imB), ||X||,
||BX||, and W2 from ``verify.certify.certify_w2`` (every rho >= 1). The constants are increasing in
every factor, so their lower (upper) ends are the formulas of ``verify.claims.bounds.constants``
evaluated at the lower (upper) ends, in ball arithmetic and rounded outward.
"""

from dataclasses import dataclass, field

import numpy as np

from verify import certify
from verify.certify.certify_loops import reduced_laplacian_ball
from verify.certify.certify_norms import spectral_norm_enclosure

__all__ = ["CertifiedConstants", "certified_constants", "exact_X"]


@dataclass
class CertifiedConstants:
    """Proved enclosures [lo, hi] of the factors and of M, W, M_c, W_c (``proved`` False with
    the reason when a factor is not enclosed; the enclosures then are absent)."""

    proved: bool
    reason: str
    enclosures: dict = field(default_factory=dict)

    def get(self, name):
        """The enclosure [lo, hi] of a constant or factor, or None."""
        return self.enclosures.get(name) if self.proved else None

    def summary(self):
        return {"proved": self.proved, "reason": self.reason, "enclosures": self.enclosures}


def exact_X(model):
    """X = (B'B)^-1 B'E over Q (an fmpq_mat), or None when B'B is singular."""
    from verify.numerics.exact_spectrum import rational_matrix

    B, E = rational_matrix(model.B), rational_matrix(model.E)
    BtB = B.transpose() * B
    if BtB.det() == 0:
        return None
    return BtB.solve(B.transpose() * E)


def _factors(model, graph, P_ball, w2):
    """{name: [lo, hi]} for the factors, or (None, reason)."""
    from flint import arb, arb_mat

    Xq = exact_X(model)
    if Xq is None:
        return None, "B'B is singular: X = B^+ E is not enclosed"
    Bb = certify.ball_matrix(model.B)
    Pinv = P_ball.inv()
    Xb = arb_mat(Xq)
    mats = {"norm_Pinv": Pinv, "norm_Pi": certify.ball_matrix(np.asarray(graph.pi(), float)),
            "norm_X": Xb, "norm_BtP": Bb.transpose() * P_ball, "norm_BX": Bb * Xb,
            "norm_Lbar": reduced_laplacian_ball(graph)}
    out = {}
    for name, M in mats.items():
        enc = spectral_norm_enclosure(M)
        if not enc.proved:
            return None, f"{name} not enclosed: {enc.reason}"
        out[name] = [enc.lower, enc.upper]
    trace = arb(0)
    for i in range(Pinv.nrows()):
        trace += Pinv[i, i]
    out["trace_Pinv"] = [certify.lower_float(trace), certify.upper_float(trace)]
    if not w2.proved:
        return None, "W2 not proved: " + w2.reason
    out["W2"] = [w2.lower, w2.upper]
    return out, ""


def _formulas(f, N):
    """M, W, M_c, W_c at one end (f: name -> arb)."""
    root = f["norm_Pi"] * ((N - 1) * f["trace_Pinv"]).sqrt()
    return {
        "M": f["norm_Pinv"] * f["norm_Pi"] * (f["norm_Pi"] * f["norm_X"] ** 2
                                              + f["W2"] * f["norm_BtP"] * f["norm_BX"]),
        "W": f["norm_Pinv"] * f["norm_Pi"] * (f["norm_Pi"] * f["norm_X"] ** 2
                                              + f["W2"] * f["norm_BtP"] * f["norm_Lbar"]
                                              + f["W2"] * f["norm_BtP"] * f["norm_BX"]),
        "M_corrected": root * (f["norm_X"] + f["W2"] * f["norm_BtP"] * f["norm_BX"]),
        "W_corrected": root * (f["norm_X"] + f["W2"] * f["norm_BtP"]
                               * (f["norm_Lbar"] + f["norm_BX"])),
    }


def certified_constants(model, graph, P_ball, w2):
    """Enclosures of the constants of ``verify.claims.bounds.constants``.

    Parameters
    ----------
    model : AgentModel
    graph : Graph
    P_ball : flint.arb_mat
        The enclosure of the solution P of (arespecial).
    w2 : verify.certify.certify_w2.CertifiedW2

    Returns
    -------
    CertifiedConstants
    """
    from flint import arb

    with certify.working_precision():
        factors, why = _factors(model, graph, P_ball, w2)
        if factors is None:
            return CertifiedConstants(False, why)
        lower = _formulas({k: arb(v[0]) for k, v in factors.items()}, graph.N)
        upper = _formulas({k: arb(v[1]) for k, v in factors.items()}, graph.N)
        out = dict(factors)
        for name in lower:
            out[name] = [certify.lower_float(lower[name]), certify.upper_float(upper[name])]
    return CertifiedConstants(True, (
        "every factor enclosed in ball arithmetic (P from its enclosure, X exact over Q, W2 "
        "for every rho >= 1); M, W, M_c, W_c increasing in each"), out)
