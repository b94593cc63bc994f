"""(arespecial3) solved for every rho >= 1 at once, for an agent that is a chain of integrators.

For ``A`` the n-chain (A[i, i+1] = 1, else 0), ``E = e_n`` and ``C = e_1'`` (the paper's
example: the triple integrator with E = B), the scaling ``Q = D Qs D`` with

    eps = delta^(1/n),  D = eps^((2n-1)/2) diag(1, eps^-1, ..., eps^-(n-1))

turns (arespecial3), ``Q A' + A Q + EE' - delta^-2 Q C'C Q + rho^2 Q^2 = 0``, into

    Qs A' + A Qs + EE' - Qs (C'C - Delta) Qs = 0,   Delta = rho^2 diag(eps^(2n), ..., eps^2),

(D^-1 A D = A / eps, D^-1 E = eps^(-1/2) E, C D = eps^(n - 1/2) delta^0 C, and the equation
divided by D on both sides and multiplied by eps), and the observer into
``D^-1 (A - delta^-2 Q C'C) D = (A - Qs C'C) / eps``. Every entry of Delta lies in
[0, rho^2 eps^2]. So if, for every diagonal Delta with entries in [0, eta], the scaled equation
has a solution Qs > 0 with A - Qs C'C Hurwitz, then for every rho >= 1 and every delta with
``0 < delta <= (eta / rho^2)^(n/2)`` (arespecial3) has the solution Q = D Qs D > 0 with
A - delta^-2 Q C'C Hurwitz: a delta exists for every rho, as Protocol 2 needs.

The premise is one Krawczyk enclosure with interval data (verify.certify.certify_riccati:
Delta enters G as balls [0, eta], and the operator's inclusion holds for each member of the
box), its definiteness and the observer's stability proved for every matrix of the enclosure.
Uniqueness among all positive definite solutions is not part of it (Krawczyk's uniqueness
is within the enclosure only).
"""

from dataclasses import dataclass, field

import numpy as np

from verify import certify
from verify.certify import certify_lyapunov
from verify.certify.certify_riccati import DATA_PRECISION, PROOF_ERRORS, enclose_care
from verify.numerics import riccati

__all__ = ["FamilyProof", "is_integrator_chain", "prove_existence_for_every_rho", "ETAS",
           "scaling", "prove_box", "observer_stable"]

#: The widths eta of the box [0, eta]^n of Delta tried, widest first: the widest that
#: proves gives the largest delta(rho) = (eta / rho^2)^(n/2).
ETAS = (0.5, 0.2, 0.1, 0.05, 0.02, 0.01, 5e-3, 2e-3, 1e-3, 5e-4, 2e-4, 1e-4)


@dataclass
class FamilyProof:
    """The outcome: ``proved``, the box width ``eta`` that proved, the reason."""

    proved: bool
    reason: str
    eta: float | None = None
    n: int | None = None
    enclosure: object = None
    tried: list = field(default_factory=list)

    def delta_bound(self, rho):
        """(eta / rho^2)^(n/2): every delta in (0, this] is admissible at rho (when proved)."""
        return (self.eta / rho ** 2) ** (self.n / 2)

    def to_dict(self):
        return {"proved": self.proved, "reason": self.reason, "eta": self.eta, "n": self.n,
                "delta_bound": (f"(eta / rho^2)^(n/2) = ({self.eta:g} / rho^2)^{self.n / 2:g}"
                                if self.proved else None),
                "tried": self.tried}


def is_integrator_chain(model):
    """Whether A is the n-chain, E = e_n and C = e_1' exactly (the scaling's form)."""
    n = model.n
    A, E, C = (np.asarray(X, float) for X in (model.A, model.E, model.C))
    return (n >= 1 and np.array_equal(A, np.eye(n, k=1)) and E.shape == (n, 1)
            and C.shape == (1, n) and np.array_equal(E[:, 0], np.eye(n)[-1])
            and np.array_equal(C[0], np.eye(n)[0]))


def scaling(n, delta):
    """(eps, D) of the module docstring, in float64 (for cross-checks; the proof needs none)."""
    eps = delta ** (1.0 / n)
    return eps, eps ** ((2 * n - 1) / 2) * np.diag(eps ** -np.arange(n, dtype=float))


def _family_data(n, eta):
    """(a, G, q) of the scaled equation with Delta = diag([0, eta]) as balls."""
    from flint import arb, arb_mat

    with certify.working_precision(DATA_PRECISION):
        A = arb_mat(np.eye(n, k=1).tolist())
        e1, en = np.eye(n)[:, :1], np.eye(n)[:, -1:]
        G = arb_mat((e1 @ e1.T).tolist())
        for i in range(n):
            G[i, i] -= arb(eta / 2, eta / 2)        # the ball [0, eta]
        return A.transpose(), G, arb_mat((en @ en.T).tolist())


def _center_solution(n, eta):
    """The float stabilizing solution of the scaled equation at the box's center Delta."""
    A = np.eye(n, k=1)
    mid = np.eye(n)[:, :1] @ np.eye(n)[:1, :] - np.eye(n) * (eta / 2)
    return riccati._stable_subspace_solution(A.T, mid, np.eye(n)[:, -1:] @ np.eye(n)[-1:, :])


def observer_stable(X):
    """Whether A - X C'C (A the n-chain, C = e_1') is proved Hurwitz for every matrix of the
    ball matrix X: a HurwitzProof."""
    n = X.nrows()
    C = certify.ball_matrix(np.eye(n)[:1, :])
    return certify_lyapunov.prove_hurwitz(certify.ball_matrix(np.eye(n, k=1))
                                          - X * (C.transpose() * C))


def prove_box(n, eta, X0=None):
    """The three steps for the box [0, eta]^n of Delta: Krawczyk's enclosure of a solution of
    the scaled equation for every Delta of the box (near X0, default the center's stabilizing
    solution), its definiteness and the observer's stability on the whole enclosure.

    Returns
    -------
    (RiccatiEnclosure or None, str)
        The enclosure when all three are proved, else None; the reason either way.
    """
    a, G, q = _family_data(n, eta)
    try:
        X0 = _center_solution(n, eta) if X0 is None else np.asarray(X0, float)
    except PROOF_ERRORS as exc:
        return None, f"eta = {eta:g}: no float solution at the box's center ({exc})"
    with certify.working_precision(DATA_PRECISION):
        enc = enclose_care(a, G, q, X0)
        if not enc.ok:
            return None, f"eta = {eta:g}: {enc.reason}"
        definite = certify.positive_definite(enc.X)
        if not definite.holds:
            return None, f"eta = {eta:g}: Qs > 0 not proved ({definite.reason})"
        stable = observer_stable(enc.X)
        if not stable.proved:
            return None, f"eta = {eta:g}: A - Qs C'C Hurwitz not proved ({stable.reason})"
    return enc, (f"for every diagonal Delta in [0, {eta:g}]^{n}: {enc.reason}; Qs > 0 and "
                 "A - Qs C'C Hurwitz proved for every matrix of the enclosure")


def prove_existence_for_every_rho(model):
    """Prove that (arespecial3) has, for every rho >= 1, a solution Q > 0 with the observer
    Hurwitz at every delta in (0, (eta / rho^2)^(n/2)] (module docstring).

    Parameters
    ----------
    model : AgentModel
        Proved only for an integrator chain with E = e_n, C = e_1' (``is_integrator_chain``).

    Returns
    -------
    FamilyProof
        ``proved`` False with the reason for any other model or when no box of ETAS proves.
    """
    if not is_integrator_chain(model):
        return FamilyProof(False, "no argument for every rho: the scaling Q = D Qs D applies "
                                  "to an integrator chain with E = e_n and C = e_1' only")
    tried = []
    for eta in ETAS:
        enc, why = prove_box(model.n, eta)
        tried.append(why)
        if enc is not None:
            n = model.n
            return FamilyProof(True, (
                f"the scaling Q = D Qs D, eps = delta^(1/{n}), maps (arespecial3) to "
                f"Qs A' + A Qs + EE' - Qs (C'C - Delta) Qs = 0 with Delta = rho^2 "
                f"diag(eps^{2 * n}, ..., eps^2); {why}; so for every rho >= 1 and every "
                f"delta in (0, ({eta:g} / rho^2)^{n / 2:g}] Q = D Qs D > 0 solves "
                "(arespecial3) with A - delta^-2 Q C'C Hurwitz"), eta, n, enc, tried)
    return FamilyProof(False, "no box of Delta proved: " + "; ".join(tried), tried=tried)
