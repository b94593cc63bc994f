"""The paper, claim by claim. Each module registers its claims with verify.claims; importing
this package makes :func:`verify.claims.load_all` import every module (the layers above, the
Python API and the report's reproduce, import it)."""

import importlib
import pkgutil

from verify import claims as _claims

#: The order of the claims in a run and in every output (JSON, tables, reports): the order the
#: claims had before the modules were split by topic, kept so that outputs stay comparable.
#: tests/test_layers.py checks that it names every registered claim once.
CLAIM_ORDER = (
    "thm1.sync", "thm1.rho_range", "thm1.hurwitz_A_rhoBBP", "thm1.hurwitz_T2", "thm1.theta0",
    "thm1.theta", "thm1", "thm1.corrected", "thm2.corrected", "thm1.h2_T3_PiBX", "thm1.h2_T3_B",
    "thm1.W2", "thm1.bound_M", "thm1.almost", "thm2.almost", "cond.stabilizable",
    "cond.detectable", "cond.closed_lhp", "cond.min_phase_left_invertible", "cond.spanning_tree",
    "cond.imE_in_imB", "lemma1.spectrum", "lemma1", "nec.stabilizable", "nec.detectable",
    "nec.spanning_tree", "nec.closed_lhp", "nec.imE_in_imB", "nec.min_phase_left_invertible",
    "are.P", "are.Q", "stoch.rms_equals_h2", "example.h2_decreases_in_rho", "thm2.sync", "thm2",
    "thm2.tweinf", "thm2.bound_W", "thm2.V0")


def load_all():
    """Import every module of the package, so that its claims register, in CLAIM_ORDER."""
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        importlib.import_module(f"{__name__}.{info.name}")
    _claims.order_registry(CLAIM_ORDER)
    return _claims.REGISTRY


_claims.LOADERS.append(load_all)
