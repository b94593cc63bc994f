"""A selection (model, graphs, rho/delta cases, claim patterns) and the computations on it.

The :class:`Workspace` computes each expensive object once (P, Q_rho per case, the closed
loops, their norms) and remembers failures too, so that every claim sees the same numbers and
the same reasons.
"""

from dataclasses import dataclass, field

import os

import numpy as np

from verify.structured import kron, kron_norms
from verify.numerics import norms, riccati, riccati_mp
from verify.systems import protocols
from verify.core.errors import (InputError, NotApplicableError, SolverError, UntrustworthyError,
                           VerifyError)
from verify.core.tolerances import DEFAULT, DENSE_MAX_N

__all__ = ["Selection", "CaseSpec", "Workspace", "PAPER_RHO", "PAPER_DELTA", "SWEEP_RHO",
           "default_selection", "parse_rho_list", "parse_delta"]

PAPER_RHO = (4.0, 6.0, 10.0)
#: Protocol 1's sync-error loop is solved directly up to this rho; beyond it through the exact
#: time scaling s = rho sigma (verify.claims.asymptotics), better conditioned at high gain.
DIRECT_RHO_MAX = 1e6
PAPER_DELTA = 0.0004
# The default sweep: 1 to 1e4 at 1, 2, 5 per decade.
SWEEP_RHO = tuple(float(m * 10**e) for e in range(4) for m in (1, 2, 5)) + (1e4,)


@dataclass(frozen=True)
class CaseSpec:
    """One rho of the selection and how its delta is given (a number, or "auto")."""

    rho: float
    delta: object  # float or "auto"
    origin: str = "user"  # "paper" | "sweep" | "user"


@dataclass
class Selection:
    """What a command runs on."""

    model: object
    graphs: list
    cases: list
    claim_patterns: list = field(default_factory=list)
    #: The seed of every random draw a claim makes (Monte Carlo, random initial states);
    #: recorded in the provenance so that a run can be repeated draw for draw.
    seed: int = 0

    @property
    def rhos(self):
        """The distinct rho values, sorted (the grid of the delta-free claims)."""
        return sorted({c.rho for c in self.cases})

    def rho_cases(self):
        """One case per distinct rho (first occurrence), for the delta-free claims."""
        seen, out = set(), []
        for c in self.cases:
            if c.rho not in seen:
                seen.add(c.rho)
                out.append(c)
        return out

    def inputs_dict(self):
        deltas = sorted({c.delta for c in self.cases}, key=str)
        return {"model": self.model.to_dict(),
                "graphs": [g.to_dict() for g in self.graphs],
                "rho": self.rhos,
                "cases": [{"rho": c.rho, "delta": c.delta, "origin": c.origin}
                          for c in self.cases],
                "delta": deltas[0] if len(deltas) == 1 else deltas,
                "claims": list(self.claim_patterns), "seed": self.seed}


#: What --rho and --delta accept: beyond, rho^2 or delta^-2 overflows float64 (1e150 squared
#: is 1e300) before any claim can say anything.
RHO_RANGE = (1e-100, 1e100)
DELTA_RANGE = (1e-100, 1e100)


#: The environment variable that switches the proofs in ball arithmetic off (0) or on (1).
CERTIFY_ENV = "VERIFY_CERTIFY"


def certify_enabled():
    """True unless ``VERIFY_CERTIFY=0``.

    Raises
    ------
    InputError
        The variable is set to anything but 0 or 1 (a typo must not leave the proofs on
        silently, or off).
    """
    text = os.environ.get(CERTIFY_ENV, "").strip()
    if text in ("", "1"):
        return True
    if text == "0":
        return False
    raise InputError(CERTIFY_ENV, f"expected 0 (proofs off) or 1 (on), got {text!r}")


def parse_rho_list(text):
    """'4,6,10' -> [4.0, 6.0, 10.0]; refuses anything but distinct finite numbers > 0 (a
    duplicate, '4,4' or '10,1e1', is refused rather than merged: it is a typo more often than
    not, and a case run twice would be counted twice)."""
    values, given = [], {}
    for part in str(text).split(","):
        part = part.strip()
        try:
            v = float(part)
        except ValueError:
            raise InputError("--rho", f"expected comma-separated numbers > 0, got {part!r}")
        if not np.isfinite(v) or v <= 0:
            raise InputError("--rho", f"expected finite numbers > 0, got {part!r}")
        if not RHO_RANGE[0] <= v <= RHO_RANGE[1]:
            raise InputError("--rho", f"expected numbers from {RHO_RANGE[0]:g} to "
                             f"{RHO_RANGE[1]:g} (rho^2 and the loops' entries must stay "
                             f"finite in float64), got {part!r}")
        if v in given:
            raise InputError("--rho", f"expected distinct numbers, got {v:g} twice "
                             f"({given[v]!r} and {part!r})")
        given[v] = part
        values.append(v)
    if not values:
        raise InputError("--rho", "expected at least one number")
    return values


def parse_delta(text):
    """'auto' or a finite number > 0."""
    if text is None:
        return None
    if str(text).strip().lower() == "auto":
        return "auto"
    try:
        v = float(text)
    except ValueError:
        raise InputError("--delta", f"expected a number > 0 or 'auto', got {text!r}")
    if not np.isfinite(v) or v <= 0:
        raise InputError("--delta", f"expected a finite number > 0 or 'auto', got {text!r}")
    if not DELTA_RANGE[0] <= v <= DELTA_RANGE[1]:
        raise InputError("--delta", f"expected a number from {DELTA_RANGE[0]:g} to "
                         f"{DELTA_RANGE[1]:g} or 'auto' (delta^-2 must stay finite in "
                         f"float64), got {text!r}")
    return v


def default_cases(rhos=None, delta=None, paper_model=True):
    """The paper's cases and the sweep, or the user's rho list with the user's delta.

    With neither --rho nor --delta: rho = 4, 6, 10 at delta = 0.0004 (the paper's) plus the
    sweep 1..1e4 at delta = auto. With --rho only: those rho at delta = auto. With --delta
    only: the paper's rho and the sweep, all at that delta. On another model than the
    paper's (``paper_model`` False) the paper's rho are at delta = auto too: 0.0004 is the
    paper's choice for its triple integrator, and may be far below another model's
    delta_max (or above it).
    """
    if rhos is None:
        d_paper = (PAPER_DELTA if paper_model else "auto") if delta is None else delta
        d_sweep = "auto" if delta is None else delta
        cases = [CaseSpec(r, d_paper, "paper") for r in PAPER_RHO]
        cases += [CaseSpec(r, d_sweep, "sweep") for r in SWEEP_RHO]
        return cases
    return [CaseSpec(r, "auto" if delta is None else delta, "user") for r in rhos]


def default_selection():
    from verify.systems.graph_families import builtin_graph
    from verify.systems.model import builtin_model

    return Selection(builtin_model("paper"), [builtin_graph("paper-N3"),
                                              builtin_graph("paper-N20")], default_cases())


class Failure:
    """A remembered failure: the exception class and message."""

    def __init__(self, exc):
        self.exc = exc
        self.not_applicable = isinstance(exc, NotApplicableError)
        self.reason = str(exc)


class Workspace:
    """Caches of P, Q_rho, closed loops and norms for one selection."""

    def __init__(self, selection, tol=DEFAULT):
        self.selection = selection
        self.tol = tol
        self._cache = {}

    @property
    def model(self):
        return self.selection.model

    @property
    def graphs(self):
        return self.selection.graphs

    def memo(self, key, compute):
        """compute() once per key; a VerifyError is remembered and raised again."""
        if key not in self._cache:
            try:
                self._cache[key] = compute()
            except VerifyError as exc:
                self._cache[key] = Failure(exc)
        value = self._cache[key]
        if isinstance(value, Failure):
            raise value.exc
        return value

    # --- Riccati -------------------------------------------------------------------------
    def P(self):
        """The checked solution of (arespecial) (Schur, agreeing with CARE)."""
        def compute():
            try:
                return riccati.solve_P_checked(self.model, self.tol)
            except NotApplicableError as exc:
                from verify.numerics import conditions

                if conditions.stabilizable(self.model.A, self.model.B, self.tol).holds:
                    # a stabilizing solution exists (Kucera): float64 missed it
                    raise SolverError(f"{exc}; but (A, B) is stabilizable, so a stabilizing "
                                      "solution exists: float64 did not find it") from None
                raise
        return self.memo(("P",), compute)

    def _high_precision_affordable(self):
        return self.model.n <= riccati_mp.MAX_ORDER

    def delta_max(self, rho):
        """(delta_max(rho), precision): float64 bisection, or mpmath where float64 cannot
        decide admissibility."""
        def compute():
            try:
                return riccati.delta_max(self.model, rho, self.tol), "float64"
            except SolverError:
                if not self._high_precision_affordable():
                    raise
            return (riccati_mp.delta_max_mp(self.model, rho),
                    f"mpmath, >= {riccati_mp.DEFAULT_DPS} digits")

        return self.memo(("delta_max", rho), compute)

    def delta_for(self, rho, spec):
        """(delta, how) for a case: an explicit delta is never replaced; "auto" takes
        delta_max(rho) / 2."""
        def compute():
            if spec != "auto":
                return riccati.choose_delta(self.model, rho, spec, self.tol)
            dmax, precision = self.delta_max(rho)
            if not np.isfinite(dmax):
                return 1.0, "auto: every delta admissible, delta = 1"
            return dmax / 2, f"auto: delta_max/2 with delta_max = {dmax:.6g} ({precision})"

        return self.memo(("delta", rho, spec), compute)

    def Q(self, rho, delta):
        """The checked Q_rho at an explicit delta: float64 (Schur, agreeing with CARE), or,
        where float64 fails its accuracy checks, mpmath confirmed at two precisions."""
        def compute():
            try:
                return riccati.solve_Q_checked(self.model, rho, delta, self.tol)
            except NotApplicableError as exc:
                raise self._beyond_delta_max(rho, delta, exc) from None
            except SolverError as exc:
                if not self._high_precision_affordable():
                    raise
                float_failure = str(exc)
            try:
                sol = riccati_mp.solve_Q_mp(self.model, rho, delta)
            except NotApplicableError as exc:
                raise self._beyond_delta_max(rho, delta, exc) from None
            out = riccati_mp.as_riccati_solution(self.model, rho, delta, sol)
            out.params["float64_failure"] = float_failure
            return out

        return self.memo(("Q", rho, delta), compute)

    def _beyond_delta_max(self, rho, delta, exc):
        """The NotApplicableError of a delta without Q_rho > 0, leading with what to do when
        delta is above delta_max(rho) (the admissible deltas form (0, delta_max))."""
        try:
            dmax, _ = self.delta_max(rho)
        except VerifyError:
            return exc
        if not delta > dmax:
            return exc
        return NotApplicableError(
            f"delta = {delta:g} > delta_max({rho:g}) = {dmax:.6g}: (arespecial3) has no "
            f"Q_rho > 0 at this delta (use a smaller delta, or auto = delta_max / 2); the "
            f"solver: {exc}")

    # --- proofs in ball arithmetic (verify.certify*) --------------------------------------
    @property
    def certifying(self):
        """False when ``VERIFY_CERTIFY=0``: the proofs are skipped (the float checks are not),
        to compare costs (tests/benchmarks/bench_certify.py)."""
        return certify_enabled()

    def P_certified(self):
        """(arespecial) proved around the checked P: a CertifiedSolution (``proved`` False
        with the reason when a step fails; never raises for a failed proof)."""
        from verify.certify import certify_riccati

        if not self.certifying:
            return certify_riccati.switched_off("A - BB'P")

        def compute():
            return certify_riccati.guarded("A - BB'P", lambda: certify_riccati.certified_P(
                self.model.with_full_state(), self.P().X))
        return self.memo(("P_certified",), compute)

    def Q_certified(self, rho, delta):
        """(arespecial3) proved around the checked Q_rho at (rho, delta)."""
        from verify.certify import certify_riccati

        if not self.certifying:
            return certify_riccati.switched_off("A - delta^-2 Q C'C")

        def compute():
            return certify_riccati.guarded("A - delta^-2 Q C'C", lambda: (
                certify_riccati.certified_Q(self.model, rho, delta, self.Q(rho, delta).X)))
        return self.memo(("Q_certified", rho, delta), compute)

    def Q_family(self):
        """(arespecial3) for every rho >= 1 at once, for an integrator chain: a FamilyProof
        (verify.certify.certify_riccati_family; ``proved`` False with the reason otherwise)."""
        from verify.certify import certify_riccati, certify_riccati_family as family

        if not self.certifying:
            return family.FamilyProof(False, certify_riccati.SWITCHED_OFF)

        def compute():
            try:
                return family.prove_existence_for_every_rho(self.model)
            except certify_riccati.PROOF_ERRORS as exc:
                return family.FamilyProof(False, f"the proof failed ({type(exc).__name__}: "
                                                 f"{exc})")
        return self.memo(("Q_family",), compute)

    def W2_certified(self, graph):
        """W2 proved for every rho >= 1: a CertifiedW2 (``verify.certify.certify_w2``, dense, up
        to DENSE_MAX_N; ``certify_w2_modal``, agent-size modes, beyond), ``proved`` False with
        the reason when it is not (never raises for a failed proof)."""
        from verify.certify import certify_riccati, certify_w2, certify_w2_modal

        def unproved(reason):
            return certify_w2.CertifiedW2(0.0, np.inf, False, reason=reason)

        if not self.certifying:
            return unproved(certify_riccati.SWITCHED_OFF)

        def compute():
            try:
                if self.structured(graph):
                    return certify_w2_modal.certify_W2_modal(self.model.A, graph, self.tol)
                return certify_w2.certify_W2(self.model.A, graph, self.tol)
            except certify_riccati.PROOF_ERRORS as exc:
                return unproved(f"the proof failed ({type(exc).__name__}: {exc})")

        return self.memo(("W2_certified", graph.key), compute)

    def constants_certified(self, graph):
        """Enclosures of M, W, M_c, W_c and their factors
        (``verify.certify.certify_constants``)."""
        from verify.certify import certify_constants, certify_riccati

        def compute():
            P = self.P_certified()
            if not P.proved:
                return certify_constants.CertifiedConstants(False, "P not proved: " + P.reason)
            try:
                return certify_constants.certified_constants(self.model, graph, P.X,
                                                             self.W2_certified(graph))
            except certify_riccati.PROOF_ERRORS as exc:
                return certify_constants.CertifiedConstants(
                    False, f"the proof failed ({type(exc).__name__}: {exc})")

        return self.memo(("constants_certified", graph.key), compute)

    # --- closed loops --------------------------------------------------------------------
    def loop(self, protocol, graph, rho, delta=None):
        def build():
            P = self.P().X
            if protocol == "full":
                return protocols.protocol1(self.model.with_full_state(), graph, rho, P)
            Q = self.Q(rho, delta).X
            return protocols.protocol2(self.model, graph, rho, delta, P, Q)

        return self.memo(("loop", protocol, graph.key, rho, delta), build)

    @staticmethod
    def structured(graph):
        """True when a graph's loops are too large for the dense route: their norms and
        certificates then come from the Kronecker structure (``verify.structured.kron_norms``)."""
        return graph.N > DENSE_MAX_N

    def kron_loop(self, protocol, graph, rho, delta=None):
        """The loop as a Kronecker cascade (``verify.structured.kron``), without dense matrices."""
        def build():
            P = self.P().X
            if protocol == "full":
                return kron.kron_loop("full", self.model.with_full_state(), graph, rho, P)
            return kron.kron_loop("partial", self.model, graph, rho, P, delta,
                                  self.Q(rho, delta).X)

        return self.memo(("kron_loop", protocol, graph.key, rho, delta), build)

    def graph_schur(self, graph):
        """The real Schur form (T, U) of L-bar, once per graph."""
        return self.memo(("graph_schur", graph.key), lambda: kron.graph_schur(
            np.asarray(graph.reduced_laplacian(), float)))

    def graph_decay(self, graph):
        """(GraphDecay or None, reason): Re mu(L-bar) >= alpha proved, once per graph."""
        def compute():
            T, U = self.graph_schur(graph)
            return kron_norms.graph_decay(U, T, np.asarray(graph.reduced_laplacian(), float),
                                          self.tol)

        return self.memo(("graph_decay", graph.key), compute)

    def kron_schur(self, protocol, graph, rho, delta=None):
        """Its Schur coordinates (the graph's part shared through ``graph_schur``)."""
        return self.memo(("kron_schur", protocol, graph.key, rho, delta), lambda: kron.schur_form(
            self.kron_loop(protocol, graph, rho, delta), self.graph_schur(graph)))

    def t2_certificate(self, graph, rho):
        """The structured Hurwitz certificate of T2's matrix I kron A - rho L-bar kron I (the
        e-block of Protocol 1's cascade alone), for graphs beyond the dense size."""
        def compute():
            model = self.model
            kl = kron.KronLoop({(0, 0): model.A}, (-float(rho),),
                               (np.asarray(graph.pi(), float),), (model.E,),
                               np.asarray(graph.reduced_laplacian(), float), ("T2",))
            return kron_norms.structured_certificate(
                kl, kron.schur_form(kl, self.graph_schur(graph)), self.tol,
                graph=self.graph_decay(graph))

        return self.memo(("t2_cert", graph.key, rho), compute)

    def h2(self, protocol, graph, rho, delta=None):
        """H2 of T_{w x-bar}, on the sync-error realization in the proof's (block-triangular)
        coordinates: the same transfer matrix, better conditioned (see protocols). Dense for
        N <= DENSE_MAX_N, structured above."""
        def compute():
            if self.structured(graph):
                return kron_norms.structured_h2(
                    self.kron_loop(protocol, graph, rho, delta), self.tol,
                    schur=self.kron_schur(protocol, graph, rho, delta),
                    certificate=self.certificate(protocol, graph, rho, delta))
            red = self.loop(protocol, graph, rho, delta).proof
            return norms.h2_norm(red.A, red.B, red.C, self.tol,
                                 certificate=self.certificate(protocol, graph, rho, delta))

        return self.memo(("h2", protocol, graph.key, rho, delta), compute)

    def h2_protocol1(self, graph, rho):
        """||T_{w x-bar}||_H2 of Protocol 1 at any rho: ``h2`` up to ``DIRECT_RHO_MAX``, the
        exactly time-scaled realization (``verify.claims.asymptotics``, dense) beyond it."""
        from verify.claims import asymptotics

        if rho <= DIRECT_RHO_MAX:
            return self.h2("full", graph, rho)

        def compute():
            if self.structured(graph):
                raise UntrustworthyError(
                    f"rho = {rho:g} > {DIRECT_RHO_MAX:g} needs the time-scaled realization, "
                    f"which is dense: not built for N = {graph.N} > {DENSE_MAX_N}")
            return asymptotics.scaled_h2(asymptotics.protocol1_scaled(
                self.model.with_full_state(), graph, 1 / rho, self.P().X), rho, self.tol)

        return self.memo(("thm1.h2_scaled", graph.key, rho), compute)

    def certificate(self, protocol, graph, rho, delta=None):
        """The Hurwitz certificate of the sync-error state matrix, in the proof's coordinates
        (similar to the (x-bar, chi-bar[, x-tilde]) realization, so the same eigenvalues):
        a checked dense Lyapunov solve for N <= DENSE_MAX_N, the structured certificate of
        ``verify.structured.kron_norms`` above."""
        from verify.numerics.lyapunov import hurwitz_certificate

        def compute():
            if self.structured(graph):
                return kron_norms.structured_certificate(
                    self.kron_loop(protocol, graph, rho, delta),
                    self.kron_schur(protocol, graph, rho, delta), self.tol,
                    graph=self.graph_decay(graph))
            return hurwitz_certificate(self.loop(protocol, graph, rho, delta).proof.A,
                                       self.tol)

        return self.memo(("cert", protocol, graph.key, rho, delta), compute)

    # --- the paper's constants ----------------------------------------------------------
    def W2(self, graph):
        """W2 of the graph (verify.claims.bounds.compute_W2): sup over rho >= 1 of rho ||T2^-1||.

        Its values are upper ends of dense H-infinity computations on the n (N-1)-state T2:
        for N > DENSE_MAX_N it is not computed (and the constants M, W built on it are not
        either), which the claims report as inconclusive with this reason."""
        from verify.claims import bounds

        def compute():
            if self.structured(graph):
                return self._W2_modal(graph)
            return bounds.compute_W2(self.model.A, np.asarray(graph.reduced_laplacian(), float),
                                     self.tol)

        return self.memo(("W2", graph.key), compute)

    def _W2_modal(self, graph):
        """W2 beyond DENSE_MAX_N: the proved modal enclosure (W2_certified), as a W2Result
        whose [lower, upper] is that enclosure (a gap up to kappa(V): the constants built on
        it then carry the gap, see ``constants``)."""
        from verify.claims import bounds

        cw = self.W2_certified(graph)
        if not cw.proved:
            raise UntrustworthyError(
                f"W2 for N = {graph.N} > {DENSE_MAX_N} comes from the modal bound only "
                f"(verify.certify.certify_w2_modal), not proved here: {cw.reason}")
        eps = cw.at.get("lower_eps", 0.0)
        return bounds.W2Result(cw.lower, cw.upper, float(eps),
                               [{"epsilon": eps, "lower": cw.lower, "upper": cw.upper}])

    def constants(self, graph):
        """M, W, the corrected M_c, W_c and the norms they are made of, with W2's upper value;
        where W2 is known only up to a gap (the modal bound beyond DENSE_MAX_N), also
        ``M_lower``, ``W_lower``: M and W at W2's lower end (the paper's M and W lie
        between)."""
        from verify.claims import bounds

        def compute():
            w2 = self.W2(graph)
            return bounds.constants(self.model, graph, self.P().X, w2.upper,
                                    w2.lower if self.structured(graph) else None)

        return self.memo(("constants", graph.key), compute)
