"""The warnings a claim's check raises, recorded with its result (verify.claims._checked)
rather than printed among the table's lines."""

import os

__all__ = ["WARNINGS_KEPT", "WarningLog"]

#: At most this many distinct warnings are kept in a result's ``details["warnings"]``.
WARNINGS_KEPT = 20


class WarningLog:
    """The warnings a check raised (numpy's overflows, scipy's ill-conditioning notes), each
    distinct one counted once: recorded with the result, never printed among the table's
    lines. Every answer is post-checked, so a warning is context, not evidence."""

    def __init__(self):
        self.counts = {}

    def __call__(self, message, category, filename, lineno, file=None, line=None):
        key = (category.__name__, " ".join(str(message).split()),
               f"{os.path.basename(filename)}:{lineno}")
        if key in self.counts or len(self.counts) < WARNINGS_KEPT:
            self.counts[key] = self.counts.get(key, 0) + 1

    def records(self):
        return [{"category": c, "message": m, "where": w, "count": n}
                for (c, m, w), n in self.counts.items()]
