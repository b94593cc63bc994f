"""The Remark's rho*: where A - rho BB'P is Hurwitz for rho in (0, 1], proved from the
Routh-Hurwitz determinants as polynomials in rho with ball coefficients
(verify.certify.certify_gain), and thm1.rho_range decided at rho*, not on a grid. Each headline
number two ways (the closed form 3 - 2 sqrt 2, the float pencil), and negative controls that only
the proof rejects."""

from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla

from verify.certify import certify_gain, certify_riccati
from verify import claims
from verify.claims import Rigor, Verdict
from verify.systems.graph_families import builtin_graph
from verify.systems.model import builtin_model
from verify.systems.model_io import load_model
from verify.claims.workspace import Selection, Workspace, default_cases

DATA = Path(__file__).parent / "data" / "models"
claims.load_all()


def enclosed_P(model):
    P0 = sla.solve_continuous_are(model.A, model.B, np.eye(model.n), np.eye(model.m))
    proof = certify_riccati.certified_P(model.with_full_state(), P0)
    assert proof.proved, proof.reason
    return proof.X, P0


def test_berkowitz_is_the_characteristic_polynomial():
    from flint import arb, arb_poly, fmpq

    rng = np.random.default_rng(7)
    M = rng.standard_normal((6, 6))
    got = certify_gain.berkowitz([[arb_poly([arb(float(x))]) for x in row] for row in M],
                                 arb_poly([1]), arb_poly([]))
    values = [float(p.coeffs()[0].mid()) if p.coeffs() else 0.0 for p in got]
    assert np.allclose(values, np.poly(M), rtol=1e-12, atol=1e-12)
    # over Q, exactly: the companion matrix of s^3 - 2 s + 5
    comp = [[fmpq(0), fmpq(0), fmpq(-5)], [fmpq(1), fmpq(0), fmpq(2)], [fmpq(0), fmpq(1), fmpq(0)]]
    assert certify_gain.berkowitz(comp, fmpq(1), fmpq(0)) == [1, 0, -2, 5]


def test_hurwitz_determinants_of_a_cubic():
    from flint import fmpq

    a = [fmpq(1), fmpq(2), fmpq(3), fmpq(5)]   # s^3 + 2 s^2 + 3 s + 5: Delta = 2, 1, 5
    d = certify_gain._hurwitz_determinants(a, fmpq(1), fmpq(0))
    assert d == [2, 2 * 3 - 5, 5 * (2 * 3 - 5)]


def test_the_papers_rho_star_is_enclosed_and_is_3_minus_2_sqrt2():
    model = builtin_model("paper")
    P, P0 = enclosed_P(model)
    gain = certify_gain.prove_gain_boundary(model.A, model.B, P)
    lo, hi = gain.rho_star
    exact = 3 - 2 * np.sqrt(2)
    assert gain.decided and lo <= exact <= hi and hi - lo < 1e-9
    # second way: the float pencil's crossing, and Routh on s^3 + rho (k3 s^2 + k2 s + k1)
    assert certify_gain.float_crossings(model.A, model.B, P0)[-1] == pytest.approx(exact, 1e-9)
    k1, k2, k3 = P0[2]
    assert k1 / (k2 * k3) == pytest.approx(exact, rel=1e-9)
    assert 0 < gain.witness_rho < lo and gain.witness_delta["enclosure"][1] < 0


def test_rho_star_zero_is_proved_for_the_double_integrator():
    model = builtin_model("double-integrator")
    P, _ = enclosed_P(model)
    gain = certify_gain.prove_gain_boundary(model.A, model.B, P)
    assert gain.decided and gain.rho_star == [0.0, 0.0] and gain.witness_rho is None
    assert gain.orders == [1, 2]     # Delta_1 = rho k2, Delta_2 = rho^2 k1 k2: exact zeros at 0


def test_below_rho_star_nothing_is_proved_hurwitz():
    """Negative control: on (0, 0.1], under the paper's rho*, every piece is unstable."""
    model = builtin_model("paper")
    P, _ = enclosed_P(model)
    gain = certify_gain.prove_gain_boundary(model.A, model.B, P, rho_hi=0.1)
    assert gain.decided and gain.rho_star == [0.1, 0.1] and gain.witness_rho < 0.1


def test_a_coefficient_the_balls_cannot_sign_is_undecided():
    """Delta_1 = rho g with g a ball around 0: neither Hurwitz nor unstable can be proved near
    rho = 0, and the proof says so instead of deciding."""
    from flint import arb, arb_mat

    gain = certify_gain.prove_gain_boundary(np.zeros((1, 1)), np.ones((1, 1)),
                                            arb_mat([[arb(0, 1e-30)]]), max_pieces=200)
    assert not gain.decided and gain.undecided


def workspace(model, graph="paper-N3"):
    ws = Workspace(Selection(model, [builtin_graph(graph)], default_cases([4.0], 0.0004)))
    claims.run_claims(claims.select(["thm1.rho_range"]), ws)
    return ws.results


def test_rho_star_below_the_grid_is_found_and_proved():
    """The chain with couplings 1e-3 has rho* = 5.76e-4, under the float grid's first point
    1e-3: every float grid case synchronizes (the old grid verdict was 'holds'), and the claim
    is violated with rho* in the reason and a proved witness."""
    res = workspace(load_model(str(DATA / "slow_chain.toml")))["thm1.rho_range"]
    assert res.verdict is Verdict.VIOLATED and res.rigor is Rigor.CERTIFIED, res.reason
    lo, hi = res.details["certification"]["rho_star_enclosure"]
    assert 5.7e-4 < lo <= hi < 5.8e-4 and "rho*" in res.reason
    grid = [c for c in res.cases if c.graph == "paper-N3" and c.rho >= 1e-3]
    assert grid and all(c.verdict is Verdict.HOLDS for c in grid)     # the grid alone holds
    witness = res.details["certification"]["witness"]
    assert witness["rho"] < lo and witness["hurwitz_determinant"]["enclosure"][1] < 0
    # second way: the float pencil's crossing
    assert res.details["rho_star_float"] == pytest.approx(hi, rel=1e-6)


def test_rho_range_holds_for_every_rho_when_rho_star_is_0():
    res = workspace(builtin_model("double-integrator"))["thm1.rho_range"]
    assert res.verdict is Verdict.HOLDS and res.rigor is Rigor.CERTIFIED, res.reason
    assert res.details["certification"]["argument"]["proved"]


def test_without_the_proof_the_float_boundary_decides_numerically(monkeypatch):
    """With P not proved the proof is not attempted: the float pencil finds the chain's rho*
    below the grid, and a float certificate just under it decides, numerical."""
    from verify.claims.workspace import Workspace as W

    monkeypatch.setattr(W, "P_certified", lambda self: certify_riccati.switched_off("x"))
    res = workspace(load_model(str(DATA / "slow_chain.toml")))["thm1.rho_range"]
    assert res.rigor is Rigor.NUMERICAL
    assert res.details["rho_star_float"] == pytest.approx(5.76e-4, rel=1e-3)
    assert res.verdict is Verdict.VIOLATED
    bad = [c for c in res.cases if c.verdict is Verdict.VIOLATED]
    assert bad and all(c.rho < 5.76e-4 for c in bad)
