"""The git commit the running code comes from, for a result's provenance.

An installed copy (``pip install .``) is not in a checkout: its commit was asked when the
package was built (:mod:`verify.core.build_hook`) and stored beside this module as
:data:`RECORD`. A checkout (an editable install, or the tests) is asked directly. Either way
the answer is ``git rev-parse HEAD``, with ``-dirty`` appended when tracked files differ from
that commit, so that a commit never vouches for code it does not hold. Neither: None (the
results schema's null).
"""

import subprocess
from pathlib import Path

#: The file, beside this module in a built package, holding the commit it was built from.
RECORD = "COMMIT"


def checkout_commit(folder, tracked):
    """The commit of the git checkout holding ``folder`` (``<sha>`` or ``<sha>-dirty``).

    Parameters
    ----------
    folder : path-like
        Where git is run.
    tracked : str
        A file, relative to ``folder``, that the checkout must track: a copy installed into
        some other repository's tree (a virtual environment inside a project) is not that
        repository's code.

    Returns
    -------
    str or None
        None when ``folder`` is not in a checkout tracking ``tracked``, or git cannot be run.
    """
    def git(*args):
        out = subprocess.run(["git", "-C", str(folder), *args], capture_output=True,
                             text=True, timeout=10)
        return out.stdout.strip() if out.returncode == 0 else None

    try:
        if git("ls-files", "--error-unmatch", tracked) is None:
            return None
        sha = git("rev-parse", "HEAD")
        changes = git("status", "--porcelain", "--untracked-files=no")
    except (OSError, subprocess.SubprocessError):
        return None
    if not sha:
        return None
    # a status git could not give is not a clean tree
    return sha if changes == "" else f"{sha}-dirty"


def recorded_commit(folder):
    """The commit recorded in ``folder/COMMIT`` when the package was built, or None."""
    try:
        text = (Path(folder) / RECORD).read_text(encoding="utf-8").strip()
    except (OSError, UnicodeDecodeError):
        return None
    return text or None


def source_commit():
    """The commit the running package comes from: the one recorded when it was built, else
    its checkout's, else None."""
    here = Path(__file__).resolve()
    return recorded_commit(here.parent) or checkout_commit(here.parent, here.name)
