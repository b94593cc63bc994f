"""The build step that records the commit a package is built from (pyproject.toml's
``[tool.setuptools.cmdclass]``): an installed copy is not in a git checkout, so
:func:`verify.core.commit.source_commit` reads what was recorded here.

Imported by setuptools at build time only, from its file: the package is not importable
then, so :mod:`verify.core.commit` is loaded from the file beside this one. The running
toolkit never imports this module (nor setuptools).
"""

import importlib.util
from pathlib import Path

from setuptools.command.build_py import build_py


def _commit_module():
    path = Path(__file__).with_name("commit.py")
    spec = importlib.util.spec_from_file_location("_verify_commit", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


class BuildWithCommit(build_py):
    """``build_py``, then ``verify/core/COMMIT`` in the build holding the source's commit (or
    nothing when the source is not a git checkout, or for an editable install, which asks
    its checkout directly: the provenance then says what git says, or null)."""

    def run(self):
        super().run()
        if self.editable_mode:
            return
        commit = _commit_module()
        sha = commit.checkout_commit(Path.cwd(), "verify/core/commit.py")
        if sha:
            target = Path(self.build_lib) / "verify" / "core" / commit.RECORD
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_text(sha + "\n", encoding="utf-8")
