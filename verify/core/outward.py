"""Printing proved numbers without losing what was proved: rounded outward (an upper bound up,
a lower bound down) in exact decimal arithmetic, so the printed interval contains the proved
one and a printed constant is never below the proved constant."""

import math
from decimal import ROUND_CEILING, ROUND_FLOOR, Decimal

__all__ = ["fmt_outward", "fmt_enclosure"]


def fmt_outward(x, up, digits=6):
    """x to ``digits`` significant digits, rounded up (``up``) or down; non-finite numbers
    and 0 as themselves."""
    x = float(x)
    if not math.isfinite(x) or x == 0:
        return "inf" if x == math.inf else "-inf" if x == -math.inf else format(x, "g")
    d = Decimal(x)
    step = Decimal(1).scaleb(d.adjusted() - digits + 1)
    return format(d.quantize(step, rounding=ROUND_CEILING if up else ROUND_FLOOR).normalize(),
                  "g")


def fmt_enclosure(lo, hi, digits=6):
    """'[lo, hi]' rounded outward."""
    return f"[{fmt_outward(lo, False, digits)}, {fmt_outward(hi, True, digits)}]"
