"""W2 = sup over rho >= 1 of rho ||T2^-1||_Hinf, proved for every rho by epsilon intervals.

With s = rho sigma and epsilon = 1/rho (``verify.claims.bounds``),
    rho T2^-1(rho sigma) = (sigma I - A_eps)^-1,   A_eps = eps (I kron A) - L-bar kron I,
so W2 = sup over eps in (0, 1] of ||(sI - A_eps)^-1||_Hinf, and A_eps is affine in eps. The
bounded-real LMI of ``verify.certify.certify_norms`` (B = C = I)
    [[A_eps' X + X A_eps + I, X], [X, -gamma^2 I]] < 0
is then affine in eps for a fixed X: proved at both ends of an interval [a, b] with one X, it
holds on all of [a, b] (a convex combination of two negative definite matrices), and with
X > 0 it makes every A_eps there Hurwitz with ||(sI - A_eps)^-1||_Hinf <= gamma. [0, 1] is
partitioned adaptively (bisection where a certificate fails) until every piece carries one;
W2 <= the largest gamma. The lower end is the largest |G(jw) u| / |u| proved in complex ball
arithmetic at the sampled eps (``hinf_lower``), eps = 1 (rho = 1) among them. The limit
rho -> infinity is eps = 0, inside the first piece.
"""

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from verify import certify
from verify.numerics import norms
from verify.certify.certify_loops import reduced_laplacian_ball
from verify.certify.certify_norms import hinf_lower, prove_brl
from verify.core.errors import VerifyError
from verify.core.tolerances import DEFAULT

__all__ = ["CertifiedW2", "Family", "certify_W2", "certify_family", "TARGET_GAP", "MAX_PIECES"]

#: The upper bound aims at this factor above the best lower bound (1 %).
TARGET_GAP = 0.01
#: A partition that needs more pieces than this is abandoned (the answer is then unproved).
MAX_PIECES = 400
#: Pieces narrower than this are not split further.
MIN_WIDTH = 1e-9
#: A piece this narrow that fails at the common level is tried at its own sampled level.
LOCAL_WIDTH = 1 / 64
#: The eps where the sup is estimated first (the common level of the pieces).
ESTIMATE_GRID = (0.0, 0.01, 0.1, 0.25, 0.5, 0.75, 0.9, 1.0)


@dataclass
class CertifiedW2:
    """The proved enclosure of W2 and the partition of eps = 1/rho in [0, 1] that proves it.

    Attributes
    ----------
    lower, upper : float
        W2 in [lower, upper]; upper is inf when not proved.
    proved : bool
        Every piece of [0, 1] carries a proved bounded-real certificate.
    pieces : list of dict
        {"eps": [a, b], "gamma": gamma}: ||(sI - A_eps)^-1||_Hinf <= gamma on [a, b].
    at : dict
        Where the best lower bound was proved: eps, rho, omega.
    reason : str
    """

    lower: float
    upper: float
    proved: bool
    pieces: list = field(default_factory=list)
    at: dict = field(default_factory=dict)
    reason: str = ""

    @property
    def gap(self):
        """upper / lower - 1 (inf when either end is missing)."""
        if self.lower > 0 and np.isfinite(self.upper):
            return self.upper / self.lower - 1
        return np.inf

    def summary(self):
        return {"lower": self.lower, "upper": self.upper, "proved": self.proved,
                "relative_gap": self.gap if np.isfinite(self.gap) else "inf",
                "pieces": len(self.pieces), "partition": self.pieces, "lower_at": self.at,
                "reason": self.reason}


class Family:
    """A_eps = eps K - L in ball arithmetic and as floats (the midpoints)."""

    def __init__(self, K, L):
        self.K, self.L = K, L
        self.q = K.nrows()
        self.Kf = certify.mid_rad(K)[0]
        self.Lf = certify.mid_rad(L)[0]
        self.I = np.eye(self.q)

    @classmethod
    def network(cls, A, graph):
        """K = I kron A, L = L-bar kron I (exact)."""
        from flint import arb_mat

        n, k = A.shape[0], graph.N - 1
        return cls(certify.ball_kron(arb_mat(np.eye(k).tolist()), certify.ball_matrix(A)),
                   certify.ball_kron(reduced_laplacian_ball(graph), arb_mat(np.eye(n).tolist())))

    def ball(self, eps):
        from flint import arb

        return self.K * arb(float(eps)) - self.L

    def float(self, eps):
        return eps * self.Kf - self.Lf


def _float_hinf(fam, eps, tol):
    h = norms.hinf_norm(fam.float(eps), fam.I, fam.I, tol)
    return h.lower, h.upper, h.peak_frequency


#: Weights w of the anti-stabilizing solution in X = (1 - w) X_- + w X_+, tried in order.
BLEND_WEIGHTS = (0.1, 0.02, 0.3)


def _riccati_pair(A, gamma):
    """(X_-, X_+): the stabilizing and anti-stabilizing solutions of
    A'X + XA + I + gamma^-2 X^2 = 0, from the stable and unstable invariant subspaces of one
    Hamiltonian [[A, gamma^-2 I], [-I, -A']] (float; None when a subspace is not a graph)."""
    q = A.shape[0]
    H = np.block([[A, np.eye(q) / gamma ** 2], [-np.eye(q), -A.T]])
    out = []
    for side in ("lhp", "rhp"):
        try:
            _, Z, dim = sla.schur(H, output="real", sort=side)
            if dim != q:
                return None
            X = np.linalg.solve(Z[:q, :q].T, Z[q:, :q].T).T
        except (np.linalg.LinAlgError, ValueError):
            return None
        if not np.isfinite(X).all():
            return None
        out.append(0.5 * (X + X.T))
    return out


def _candidates(fam, at, gamma):
    """Certificates for the LMI near eps = ``at``: blends of the stabilizing (X_-) and the
    anti-stabilizing (X_+) solutions of A'X + XA + I + gamma^-2 X^2 = 0. The Riccati
    inequality's solution set is convex and X_- lies on its boundary; a blend lies strictly
    inside (by w (1 - w) (X_+ - X_-)^2 / gamma^2 at eps = ``at``), which leaves room for the
    other end of the piece."""
    pair = _riccati_pair(fam.float(at), gamma)
    if pair is None:
        return
    lo, hi = pair
    for w in BLEND_WEIGHTS:
        X = (1 - w) * lo + w * hi
        yield np.triu(X) + np.triu(X, 1).T


def _piece(fam, a, b, gamma):
    """Prove ||(sI - A_eps)^-1||_Hinf <= gamma on [a, b] with one X for both ends (the LMI
    proved at a and at b): (True, reason) or (False, why not). The candidate X come from the
    midpoint first, then the ends."""
    why = f"no Riccati solution pair at gamma = {gamma:.6g}"
    for at in (0.5 * (a + b), b, a):
        for X in _candidates(fam, at, gamma):
            if not all(_float_lmi_negative(fam, end, X, gamma) for end in (a, b)):
                why = f"no float certificate from eps = {at:.6g} at gamma = {gamma:.6g}"
                continue
            for end in (a, b):
                ok, why = prove_brl(fam.ball(end), fam.I, fam.I, X, gamma)
                if not ok:
                    why = f"X from eps = {at:.6g}, at eps = {end:.6g}: {why}"
                    break
            else:
                return True, "proved"
    return False, why


def _float_lmi_negative(fam, eps, X, gamma):
    """A cheap float screen before the proof (the proof alone decides)."""
    A = fam.float(eps)
    top = A.T @ X + X @ A + fam.I
    M = np.block([[top, X], [X, -gamma ** 2 * fam.I]])
    return bool(np.linalg.eigvalsh(M).max() < 0)


def certify_W2(A, graph, tol=DEFAULT, target=TARGET_GAP, max_pieces=MAX_PIECES):
    """Prove an enclosure of W2 for every rho >= 1 (every eps in [0, 1]).

    Parameters
    ----------
    A : ndarray, shape (n, n)
        The agent's A (exact floats).
    graph : Graph
        With a spanning tree (L-bar's eigenvalues in the open right half plane).
    target : float
        The relative gap aimed at between the proved upper and lower ends.

    Returns
    -------
    CertifiedW2
        Never raises on a finite input: ``proved`` False with the reason.
    """
    A = np.asarray(A, float)
    with certify.working_precision():
        return certify_family(Family.network(A, graph), tol, target, max_pieces)


def certify_family(fam, tol=DEFAULT, target=TARGET_GAP, max_pieces=MAX_PIECES):
    """sup over eps in [0, 1] of ||(sI - A_eps)^-1||_Hinf, A_eps = eps K - L (a ``Family``,
    ball data allowed: the enclosure holds for every member), proved by eps pieces."""
    cache = {}

    def h(eps):
        if eps not in cache:
            cache[eps] = _float_hinf(fam, eps, tol)
        return cache[eps]

    with certify.working_precision():
        try:
            gamma0 = (1 + target / 2) * max(h(e)[1] for e in ESTIMATE_GRID)
            pieces, failure = _partition(fam, h, float(gamma0), target, max_pieces)
        except VerifyError as exc:
            return CertifiedW2(0.0, np.inf, False, reason=f"a float H-infinity norm failed: {exc}")
        lower, at = _best_lower(fam, cache)
    if failure:
        return CertifiedW2(lower, np.inf, False, pieces, at, failure)
    upper = max(p["gamma"] for p in pieces)
    return CertifiedW2(lower, upper, True, pieces, at, (
        f"bounded-real certificates on {len(pieces)} pieces of eps = 1/rho in [0, 1], each "
        "proved at both ends in ball arithmetic (affine in eps); lower end "
        f"|G(jw) u| / |u| at eps = {at.get('eps', float('nan')):.4g}"))


def _partition(fam, h, gamma0, target, max_pieces):
    """Bisect [0, 1] until every piece has a proved certificate: (pieces, failure or "").

    Every piece is tried at the common level gamma0 (the sampled sup times 1 + target / 2:
    pieces far below the sup have room and stay wide); a narrow piece that fails there is
    tried once more at the level of its own sampled values, in case the samples missed a
    higher sup."""
    stack, pieces = [(0.0, 1.0)], []
    while stack:
        a, b = stack.pop()
        ok, why = _piece(fam, a, b, gamma0)
        gamma = gamma0
        if not ok and b - a <= LOCAL_WIDTH:
            local = (1 + target / 2) * max(h(e)[1] for e in (a, b, 0.5 * (a + b)))
            if local > gamma0:
                gamma = float(local)
                ok, why = _piece(fam, a, b, gamma)
        if ok:
            pieces.append({"eps": [a, b], "gamma": gamma})
            continue
        if b - a < MIN_WIDTH or len(pieces) + len(stack) + 2 > max_pieces:
            return pieces, f"no certificate on eps in [{a:.6g}, {b:.6g}] ({why})"
        m = 0.5 * (a + b)
        stack.extend([(m, b), (a, m)])
    pieces.sort(key=lambda p: p["eps"][0])
    return pieces, ""


def _best_lower(fam, cache):
    """The largest proved lower bound among the sampled eps (largest float values first)."""
    best, at = 0.0, {}
    for eps, (lo, _, omega) in sorted(cache.items(), key=lambda kv: -kv[1][0])[:3]:
        value = hinf_lower(fam.ball(eps), fam.I, fam.I, omega)
        if value > best:
            best, at = value, {"eps": eps, "rho": (1 / eps) if eps > 0 else "inf",
                               "omega": omega}
    return best, at
