"""Riccati solutions enclosed: a ball matrix proved to contain the exact solution.

For F(X) = a'X + X a - X G X + q (the form of ``verify.numerics.riccati.care_data_P`` and
``care_data_Q``; the data in ball arithmetic, so delta^-2 and rho^2 are exact), the slope
F(Y) - F(Z) = S(Y, Z)[Y - Z] with S(Y, Z)[H] = a'H + H a - H G Y - Z G H holds exactly. In the
row-major vec form S = (a' - Z G) kron I + I kron (a - G Y)'. The Krawczyk operator

    K = -R vec F(Xc) + (I - R S(Y, Y)) [-eps, eps],     Y = Xc + [-eps, eps],

with R a float approximation of S(Xc, Xc)^-1, contains Z - Xc for every zero Z of F in Y;
if K lies in the interior of [-eps, eps], F has exactly one zero in Y and it lies in Xc + K
(Krawczyk 1969; Moore; for Riccati equations Haqiri & Poloni [1], Miyajima [2]). The ball is
symmetric under transposition and F(X)' = F(X'), so the unique zero is symmetric. The center
Xc is the float solution refined by Newton steps whose residual is computed in ball
arithmetic (iterative refinement), so the enclosure is far tighter than float64.

Definiteness (X > 0) and the stabilizing property are proved for every matrix in the ball by
``verify.certify`` and ``verify.certify.certify_lyapunov``.

References
----------
.. [1] T. Haqiri, F. Poloni, "Methods for verified stabilizing solutions to continuous-time
   algebraic Riccati equations", J. Comput. Appl. Math. 313 (2017) 515-535.
.. [2] S. Miyajima, "Fast verified computation for solutions of continuous-time algebraic
   Riccati equations", Japan J. Indust. Appl. Math. 32 (2015) 529-544.
"""

from dataclasses import dataclass

import numpy as np

from verify import certify
from verify.core.errors import VerifyError

__all__ = ["RiccatiEnclosure", "CertifiedSolution", "certified_P", "certified_Q", "enclose_care",
           "care_data_P_ball", "care_data_Q_ball"]

NEWTON_STEPS = 6
#: The data (delta^-2, products of the model's matrices) are formed at this precision: their
#: radii then cost nothing against the enclosure's.
DATA_PRECISION = 256
INFLATION_STEPS = 12
#: Krawczyk's radius starts at this multiple of |R F(Xc)| (epsilon inflation).
INFLATION = 10.0


@dataclass(frozen=True)
class RiccatiEnclosure:
    """The outcome of enclosing a Riccati solution.

    Attributes
    ----------
    ok : bool
        True when a unique solution is proved in the ball ``X``.
    X : flint.arb_mat or None
        Contains the exact solution (symmetric), unique within radius ``search_radius``.
    radius : float
        The largest entry radius of ``X`` (upper bound).
    search_radius : float
        Uniqueness holds in the box of this entrywise radius around the center.
    reason : str
    """

    ok: bool
    X: object
    radius: float
    search_radius: float
    reason: str

    def bounds(self):
        """(lower, upper) float arrays enclosing the solution entrywise (each end rounded
        outward from the ball, not computed as mid -+ rad in round-to-nearest)."""
        n = self.X.nrows()
        lower = np.array([[certify.lower_float(self.X[i, j]) for j in range(n)]
                          for i in range(n)])
        upper = np.array([[certify.upper_float(self.X[i, j]) for j in range(n)]
                          for i in range(n)])
        return lower, upper

    def summary(self):
        return {"enclosed": self.ok, "radius": self.radius if self.ok else None,
                "uniqueness_radius": self.search_radius if self.ok else None,
                "reason": self.reason}


def care_data_P_ball(model):
    """(a, G, q) of (arespecial) as exact ball matrices: a = A, G = BB', q = I."""
    from flint import arb_mat

    with certify.working_precision(DATA_PRECISION):
        A, B = certify.ball_matrix(model.A), certify.ball_matrix(model.B)
        return A, B * B.transpose(), arb_mat(np.eye(model.n).tolist())


def care_data_Q_ball(model, rho, delta):
    """(a, G, q) of (arespecial3) in ball arithmetic: a = A', G = delta^-2 C'C - rho^2 I,
    q = EE' (rho and delta exact as the floats given)."""
    from flint import arb, arb_mat

    with certify.working_precision(DATA_PRECISION):
        A, C, E = (certify.ball_matrix(M) for M in (model.A, model.C, model.E))
        d, r = arb(float(delta)), arb(float(rho))
        eye = arb_mat(np.eye(model.n).tolist())
        G = C.transpose() * C * (1 / (d * d)) - eye * (r * r)
        return A.transpose(), G, E * E.transpose()


def residual(a, G, q, X):
    """F(X) = a'X + X a - X G X + q in ball arithmetic."""
    aX = a.transpose() * X
    return aX + X * a - X * G * X + q


def _vec(Mb):
    from flint import arb_mat

    n, m = Mb.nrows(), Mb.ncols()
    return arb_mat([[Mb[i, j]] for i in range(n) for j in range(m)])


def _unvec(v, n):
    from flint import arb_mat

    return arb_mat([[v[i * n + j, 0] for j in range(n)] for i in range(n)])


def _slope(a, G, Y, Z):
    """S(Y, Z) in row-major vec form (see the module docstring)."""
    from flint import arb_mat

    n = a.nrows()
    eye = arb_mat(np.eye(n).tolist())
    return (certify.ball_kron(a.transpose() - Z * G, eye)
            + certify.ball_kron(eye, (a - G * Y).transpose()))


def _refine(a, G, q, X0):
    """Newton steps from X0 in ball arithmetic on midpoints (the vec form of the Jacobian,
    solved at the working precision), the center kept as exact arb midpoints: quadratic
    convergence however ill-conditioned float64 finds the equation."""
    from flint import arb_mat

    n = X0.shape[0]
    X = arb_mat(((X0 + X0.T) / 2).tolist())
    for _ in range(NEWTON_STEPS):
        F = _vec(residual(a, G, q, X))
        J = _midpoints(_slope(a, G, X, X))
        try:
            H = _unvec(J.solve(_midpoints(F)), n)
        except (ZeroDivisionError, ValueError):
            break
        X = _midpoints(X - H)
        X = _midpoints((X + X.transpose()) * 0.5)
    return X


def _midpoints(M):
    from flint import arb_mat

    return arb_mat([[M[i, j].mid() for j in range(M.ncols())] for i in range(M.nrows())])


def _approximate_inverse(J):
    """The midpoint of J's inverse in ball arithmetic (any matrix serves as Krawczyk's R; a
    precise one keeps I - R S small when J is ill-conditioned, near delta_max), or None."""
    try:
        inv = _midpoints(J).inv()
    except (ZeroDivisionError, ValueError):
        return None
    return _midpoints(inv)


def enclose_care(a, G, q, X0):
    """Enclose the solution of a'X + X a - X G X + q = 0 near X0.

    Parameters
    ----------
    a, G, q : flint.arb_mat, shape (n, n)
        The data, exact or as balls (G, q symmetric).
    X0 : ndarray, shape (n, n)
        A float approximation of the solution.

    Returns
    -------
    RiccatiEnclosure
        ``ok`` False with the reason when the Krawczyk test fails (the Jacobian nearly
        singular near delta_max, the refinement not converging, the radius not contracting).
    """
    from flint import arb, arb_mat

    X0 = np.asarray(X0, float)
    n = X0.shape[0]
    if not np.isfinite(X0).all():
        return RiccatiEnclosure(False, None, np.inf, 0.0, "the float solution is not finite")
    with certify.working_precision(2 * certify.PRECISION):
        try:
            Xc = _refine(a, G, q, X0)
        except (ValueError, np.linalg.LinAlgError) as exc:
            return RiccatiEnclosure(False, None, np.inf, 0.0, f"the refinement failed ({exc})")
        F = _vec(residual(a, G, q, Xc))
        Rb = _approximate_inverse(_slope(a, G, Xc, Xc))
        if Rb is None:
            return RiccatiEnclosure(False, None, np.inf, 0.0,
                                    "the Riccati Jacobian is singular at this precision")
        z = -(Rb * F)
        scale = max(float(np.abs(certify.mid_rad(Xc)[0]).max()), 1e-300)
        eps = np.array([INFLATION * certify.upper_float(abs(z[i, 0])) for i in range(n * n)])
        # a floor for entries whose residual image is 0: far below the others, because the
        # quadratic term (||R|| ||G|| eps^2) must stay under eps when G is huge (tiny delta)
        eps = np.maximum(eps, max(float(eps.max()) * 1e-6, 1e-300))
        eye = arb_mat(np.eye(n * n).tolist())
        for _ in range(INFLATION_STEPS):
            E = np.maximum(eps.reshape(n, n), eps.reshape(n, n).T).ravel()  # symmetric box
            box = arb_mat([[arb(0, float(e))] for e in E])
            Y = Xc + _unvec(box, n)
            K = z + (eye - Rb * _slope(a, G, Y, Y)) * box
            Kup = np.array([certify.upper_float(abs(K[i, 0])) for i in range(n * n)])
            if np.all(Kup < E):
                X = Xc + _unvec(arb_mat([[arb(0, float(k))] for k in Kup]), n)
                return RiccatiEnclosure(True, X, float(Kup.max()), float(E.min()), (
                    f"Krawczyk: a unique solution within {E.min():.1e} of the refined center, "
                    f"enclosed to {Kup.max():.1e} (entries up to {scale:.3g})"))
            if not np.isfinite(Kup).all():
                break
            eps = np.maximum(1.5 * Kup, 2 * E)
        return RiccatiEnclosure(False, None, np.inf, 0.0, (
            "Krawczyk's test failed: the box did not contract (the Riccati Jacobian is "
            "ill-conditioned here: near delta_max, or rho large)"))


@dataclass(frozen=True)
class CertifiedSolution:
    """A Riccati solution proved: enclosed, definite and stabilizing for every matrix in the
    ball (``proved``), or the first of these that failed (``reason``).

    Attributes
    ----------
    enclosure : RiccatiEnclosure
    definite : verify.certify.Definiteness or None
        X > 0 for every symmetric matrix in the enclosure.
    stabilizing : verify.certify.certify_lyapunov.HurwitzProof or None
        The closed loop the paper needs Hurwitz, for every matrix in the enclosure.
    lambda_min : list or None
        An enclosure [lo, hi] of lambda_min(X).
    """

    enclosure: RiccatiEnclosure
    definite: object
    stabilizing: object
    lambda_min: list | None
    closed_loop: str
    care_stabilizing: object = None

    @property
    def proved(self):
        return bool(self.enclosure.ok and self.definite is not None and self.definite.holds
                    and self.stabilizing is not None and self.stabilizing.proved)

    @property
    def X(self):
        return self.enclosure.X

    @property
    def reason(self):
        if not self.enclosure.ok:
            return "no enclosure: " + self.enclosure.reason
        if not self.definite.holds:
            return "definiteness not proved: " + self.definite.reason
        if not self.stabilizing.proved:
            return f"{self.closed_loop} Hurwitz not proved: " + self.stabilizing.reason
        return (f"{self.enclosure.reason}; positive definite ({self.definite.method}); "
                f"{self.closed_loop} Hurwitz: {self.stabilizing.reason}")

    def summary(self):
        return {"proved": self.proved, "reason": self.reason,
                "care_stabilizing": self.care_stabilizing.summary()
                if self.care_stabilizing else None,
                "enclosure": self.enclosure.summary(), "lambda_min_enclosure": self.lambda_min,
                "definite": self.definite.summary() if self.definite else None,
                "stabilizing": self.stabilizing.summary() if self.stabilizing else None}


def _certified(data, X0, closed_loop, label):
    from verify.certify import certify_lyapunov

    with certify.working_precision(DATA_PRECISION):
        enc = enclose_care(*data, X0)
        if not enc.ok:
            return CertifiedSolution(enc, None, None, None, label)
        definite = certify.positive_definite(enc.X)
        if not definite.holds:
            return CertifiedSolution(enc, definite, None, None, label)
        stab = certify_lyapunov.prove_hurwitz(closed_loop(enc.X))
        a, G, _ = data
        care = certify_lyapunov.prove_hurwitz(a - G * enc.X)
        low = certify.lambda_min_enclosure(enc.X)
        if low is not None:
            # definite is proved: lambda_min > 0, and >= its bound when Rump's gave one
            low = [max(low[0], definite.bound or 0.0), low[1]]
        return CertifiedSolution(enc, definite, stab, low, label, care)


def certified_P(model, P0):
    """(arespecial) proved near the float solution P0: enclosure, P > 0, A - BB'P Hurwitz."""
    A, B = certify.ball_matrix(model.A), certify.ball_matrix(model.B)
    return _certified(care_data_P_ball(model), P0, lambda X: A - B * B.transpose() * X,
                      "A - BB'P")


def certified_Q(model, rho, delta, Q0):
    """(arespecial3) proved near Q0: enclosure, Q_rho > 0, A - delta^-2 Q C'C Hurwitz."""
    from flint import arb

    A, C = certify.ball_matrix(model.A), certify.ball_matrix(model.C)
    d = arb(float(delta))

    def observer(X):
        with certify.working_precision(DATA_PRECISION):
            return A - X * C.transpose() * C * (1 / (d * d))

    return _certified(care_data_Q_ball(model, rho, delta), Q0, observer,
                      "A - delta^-2 Q C'C")


#: What a failed proof may raise: a limit it names (ProofLimit, SolverError: VerifyError
#: subclasses). The float and ball steps catch their own library's failures where they call
#: them and say so; any other exception is a bug of the toolkit and propagates (an internal
#: error of the claim, exit 4), never a silent "not proved".
PROOF_ERRORS = (VerifyError,)


SWITCHED_OFF = "certification switched off (VERIFY_CERTIFY=0)"


def switched_off(label):
    """The CertifiedSolution of a run without proofs."""
    enc = RiccatiEnclosure(False, None, np.inf, 0.0, SWITCHED_OFF)
    return CertifiedSolution(enc, None, None, None, label)


def guarded(label, prove):
    """prove(), or a CertifiedSolution that is not proved, naming the error."""
    try:
        return prove()
    except PROOF_ERRORS as exc:
        enc = RiccatiEnclosure(False, None, np.inf, 0.0,
                               f"the proof failed ({type(exc).__name__}: {exc})")
        return CertifiedSolution(enc, None, None, None, label)


MAX_COUNT_ORDER = 8
#: Precisions (bits) tried in turn by count_solutions: tiny delta makes the Hamiltonian's
#: entries span many orders of magnitude.
COUNT_PRECISIONS = (256, 1024, 4096)


def count_solutions(a, G, q, stabilizing_definite=None):
    """``count_solutions_at`` at increasing precision until it decides (see there)."""
    out = None
    for bits in COUNT_PRECISIONS:
        out = count_solutions_at(a, G, q, bits, stabilizing_definite)
        if out["decided"]:
            out["precision_bits"] = bits
            return out
    return out


def count_solutions_at(a, G, q, bits, stabilizing_definite=None):
    """Every real symmetric solution of a'X + X a - X G X + q = 0, counted and classified in
    ball arithmetic: how many, how many positive definite.

    The Hamiltonian H = [[a, -G], [-q, -a']] is real and Hamiltonian, so its spectrum is
    symmetric under lambda -> -conj(lambda) and lambda -> conj(lambda). When its 2n eigenvalues
    are isolated in disjoint balls (acb eig; then they are simple), the partner of each ball
    under either map is the one ball it overlaps. A real symmetric solution X is exactly an
    n-dimensional invariant graph subspace [I; X] that is Lagrangian and real: the span of one
    eigenvector of each pair {lambda, -conj(lambda)}, closed under conjugation, with V1
    invertible, X = V2 V1^-1. Each candidate is decided: V1 proved invertible (else undecided:
    a singular V1 cannot be proved), X enclosed, its definiteness decided.

    ``stabilizing_definite`` (True, False or None): the definiteness of the stabilizing
    solution (a - G X Hurwitz) when it is known otherwise (an enclosure proved definite and
    stabilizing: there is at most one stabilizing solution, the span of the stable
    eigenvectors), used for that candidate when its own enclosure is too wide to decide.

    Returns
    -------
    dict
        ``decided`` (bool), ``symmetric``, ``positive_definite`` (counts, when decided),
        ``reason``.
    """
    from itertools import product

    from flint import acb_mat

    n = a.nrows()
    if n > MAX_COUNT_ORDER:
        return {"decided": False, "reason": f"order {n} > {MAX_COUNT_ORDER}: not enumerated"}
    with certify.working_precision(bits):
        H = acb_mat(n * 2, n * 2)
        blocks = ((a, 0, 0, 1), (G, 0, n, -1), (q, n, 0, -1), (a.transpose(), n, n, -1))
        for M, r0, c0, sign in blocks:
            for i in range(n):
                for j in range(n):
                    H[r0 + i, c0 + j] = M[i, j] * sign
        E = R = None
        for algorithm in (None, "rump"):
            try:
                E, R = H.eig(right=True, algorithm=algorithm)
                break
            except (ValueError, ZeroDivisionError) as exc:
                failure = exc
        if E is None:
            # flint's own words ("try higher prec, multiple=True") are its API's, not a reason
            return {"decided": False, "reason": "the Hamiltonian's eigenvalues could not be "
                                                "isolated in ball arithmetic at this precision "
                                                f"({type(failure).__name__} from python-flint)"}
        partner, conj = [], []
        for i, lam in enumerate(E):
            hits = [j for j, mu in enumerate(E) if mu.overlaps(-lam.conjugate())]
            chits = [j for j, mu in enumerate(E) if mu.overlaps(lam.conjugate())]
            if len(hits) != 1 or len(chits) != 1 or hits[0] == i:
                return {"decided": False, "reason": "an eigenvalue on or too near the "
                                                    "imaginary axis, or not separated"}
            partner.append(hits[0])
            conj.append(chits[0])
        pairs = sorted({tuple(sorted((i, partner[i]))) for i in range(2 * n)})
        if len(pairs) != n:
            return {"decided": False, "reason": "the eigenvalues do not pair up"}
        symmetric = definite = borrowed = 0
        for choice in product((0, 1), repeat=n):
            S = sorted(pair[c] for pair, c in zip(pairs, choice))
            if sorted(conj[i] for i in S) != S:
                continue   # not closed under conjugation: a complex solution
            V1 = acb_mat([[R[i, j] for j in S] for i in range(n)])
            V2 = acb_mat([[R[n + i, j] for j in S] for i in range(n)])
            try:
                X = V1.transpose().solve(V2.transpose()).transpose()
            except (ValueError, ZeroDivisionError):
                return {"decided": False, "reason": "a candidate subspace's V1 is not proved "
                                                    "invertible (it may not be a graph)"}
            symmetric += 1
            pd = certify.positive_definite(X.real)
            stable = all(E[i].real < 0 for i in S)
            if pd.holds is None and stable and stabilizing_definite is not None:
                definite += bool(stabilizing_definite)
                borrowed = 1
                continue
            if pd.holds is None:
                return {"decided": False, "reason": "a solution's definiteness is undecided: "
                                                    + pd.reason}
            definite += bool(pd.holds)
    return {"decided": True, "symmetric": symmetric, "positive_definite": definite,
            "reason": f"{symmetric} real symmetric solutions, {definite} positive definite "
                      "(Hamiltonian eigenvalues isolated in ball arithmetic; every Lagrangian "
                      "real invariant graph subspace enclosed and its definiteness proved"
                      + ("; the stabilizing one's from its Krawczyk enclosure)" if borrowed
                         else ")")}


def solution_count(data, proof):
    """count_solutions for the equation ``data`` = (a, G, q), with the stabilizing solution's
    definiteness from ``proof`` (a CertifiedSolution) when it proved that solution definite
    and a - G X Hurwitz; never raises for a failed proof."""
    if proof.enclosure.reason == SWITCHED_OFF:
        return {"decided": False, "reason": SWITCHED_OFF}
    known = bool(proof.definite.holds) if (
        proof.proved and proof.care_stabilizing is not None
        and proof.care_stabilizing.proved) else None
    try:
        return count_solutions(*data, known)
    except PROOF_ERRORS as exc:
        return {"decided": False, "reason": f"the count failed ({type(exc).__name__}: {exc})"}
