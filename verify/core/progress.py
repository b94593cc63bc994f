"""Progress bars for the long parts of a run, on a terminal only.

A bar (tqdm, on standard error) is shown when standard error is a terminal, the run is not in
CI (the ``CI`` environment variable, set by every common CI service), ``TERM`` is not
``dumb``, ``VERIFY_NO_PROGRESS`` is not set, and the user did not pass ``--quiet``. Otherwise
every call here is a no-op, so that logs, pipes and JSON on standard output stay clean.

Long inner loops (the rho searches of the bound claims, the symbolic sweep of Lemma 1, the
Monte Carlo replicas, the figures) call :func:`note` with what they are doing; the note is
shown beside the innermost open bar, and costs nothing when no bar is open.
"""

import contextlib
import os
import sys

__all__ = ["enabled", "bar", "note", "write"]

_STACK = []  # the open bars, innermost last


def enabled(quiet=False, stream=None):
    """Whether a progress bar should be shown on ``stream`` (default: standard error)."""
    if quiet or os.environ.get("VERIFY_NO_PROGRESS"):
        return False
    if os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no"):
        return False
    if os.environ.get("TERM", "") == "dumb":
        return False
    stream = sys.stderr if stream is None else stream
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # closed or not a file
        return False


class _Bar:
    """A tqdm bar, or nothing at all when progress is off."""

    def __init__(self, total, desc, show, unit):
        self._tqdm = None
        if show:
            from tqdm import tqdm

            self._tqdm = tqdm(total=total, desc=desc, unit=unit, leave=False,
                              dynamic_ncols=True, file=sys.stderr)

    def advance(self, label=None, n=1):
        """Count n steps done; ``label`` says what is next (or what was just done)."""
        if self._tqdm is not None:
            if label is not None:
                self._tqdm.set_postfix_str(str(label), refresh=False)
            self._tqdm.update(n)

    def set_note(self, text):
        if self._tqdm is not None:
            self._tqdm.set_postfix_str(str(text), refresh=True)

    def close(self):
        if self._tqdm is not None:
            self._tqdm.close()
            self._tqdm = None


@contextlib.contextmanager
def bar(total, desc, show=None, unit="it"):
    """Open a progress bar of ``total`` steps (``show=None``: :func:`enabled` decides)."""
    b = _Bar(total, desc, enabled() if show is None else show, unit)
    _STACK.append(b)
    try:
        yield b
    finally:
        _STACK.remove(b)
        b.close()


def note(text):
    """Show ``text`` beside the innermost open bar (nothing when none is open)."""
    if _STACK:
        _STACK[-1].set_note(text)


def write(text, file=None):
    """Write a line above the open bars without breaking them (a table row, say)."""
    file = sys.stdout if file is None else file
    live = [b._tqdm for b in _STACK if b._tqdm is not None]
    if not live:
        file.write(text)
        file.flush()
        return
    from tqdm import tqdm

    with tqdm.external_write_mode(file=sys.stderr):
        file.write(text)
        file.flush()
