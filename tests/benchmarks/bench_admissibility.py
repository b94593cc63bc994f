"""The delta_max searches in multiprecision (issue 20): the Hamiltonian's eigenvectors from
python-flint's acb_mat.eig against mpmath's pure-Python eig, the baseline measured in the same
run on the same searches.

Run by hand (not by the test command):

    python tests/benchmarks/bench_admissibility.py          # rho = 4, 50, 1000, 1e4 (~1 minute)

Printed per rho: delta_max by each route (they must agree to the search's precision), the
seconds of each and their ratio; then the total. The default run spends most of its
multiprecision time in these searches (are.Q's cases and thm2.tweinf's ladder).
"""

import sys
import time

import mpmath as mp

from verify.numerics import riccati_mp
from verify.systems.model import builtin_model

RHOS = (4.0, 50.0, 1000.0, 1e4)


def timed(model, rho):
    start = time.perf_counter()
    value = riccati_mp.delta_max_mp(model, rho)
    return value, time.perf_counter() - start


def main():
    model = builtin_model("paper")
    fast_eig = riccati_mp._eig
    totals = [0.0, 0.0]
    print(f"{'rho':>8} {'delta_max (flint)':>20} {'delta_max (mpmath)':>20} "
          f"{'flint s':>8} {'mpmath s':>9} {'ratio':>6}")
    for rho in RHOS:
        riccati_mp._eig = fast_eig
        fast, t_fast = timed(model, rho)
        riccati_mp._eig = lambda H: mp.eig(H)          # the baseline: mpmath's own eig
        slow, t_slow = timed(model, rho)
        riccati_mp._eig = fast_eig
        if abs(fast - slow) > 2e-6 * slow:
            print(f"rho = {rho:g}: the routes disagree ({fast!r} vs {slow!r})")
            return 1
        totals[0] += t_fast
        totals[1] += t_slow
        print(f"{rho:8g} {fast:20.10g} {slow:20.10g} {t_fast:8.2f} {t_slow:9.2f} "
              f"{t_slow / t_fast:6.2f}")
    print(f"total: flint {totals[0]:.2f} s, mpmath {totals[1]:.2f} s, "
          f"{totals[1] / totals[0]:.2f}x faster")
    return 0


if __name__ == "__main__":
    sys.exit(main())
