"""The commit in a result's provenance (verify/core/commit.py, verify/core/build_hook.py):
a checkout's HEAD, marked dirty when tracked files differ, the commit recorded at build time
for an installed copy, and null, never some other repository's commit."""

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from verify.core import commit
from verify.report import provenance

GIT = shutil.which("git")
pytestmark = pytest.mark.skipif(GIT is None, reason="git is not installed")
ROOT = Path(__file__).resolve().parent.parent


def _git(folder, *args):
    return subprocess.run(["git", "-C", str(folder), *args], check=True, capture_output=True,
                          text=True).stdout.strip()


@pytest.fixture
def repo(tmp_path):
    """A checkout tracking code.py, with one commit."""
    folder = tmp_path / "repo"
    folder.mkdir()
    _git(folder, "init", "-q")
    _git(folder, "config", "user.email", "t@example.org")
    _git(folder, "config", "user.name", "t")
    (folder / "code.py").write_text("x = 1\n")
    _git(folder, "add", "code.py")
    _git(folder, "commit", "-qm", "one")
    return folder


def test_a_clean_checkout_gives_its_head(repo):
    assert commit.checkout_commit(repo, "code.py") == _git(repo, "rev-parse", "HEAD")


def test_a_changed_tracked_file_marks_the_commit_dirty(repo):
    head = _git(repo, "rev-parse", "HEAD")
    (repo / "code.py").write_text("x = 2\n")
    assert commit.checkout_commit(repo, "code.py") == f"{head}-dirty"


def test_an_untracked_file_leaves_the_commit_clean(repo):
    (repo / "notes.txt").write_text("scratch")
    assert commit.checkout_commit(repo, "code.py") == _git(repo, "rev-parse", "HEAD")


def test_code_inside_another_repository_has_no_commit(repo):
    # a virtual environment inside some project: its files are not that project's code
    site = repo / ".venv" / "site-packages" / "verify" / "core"
    site.mkdir(parents=True)
    (site / "commit.py").write_text("")
    assert commit.checkout_commit(site, "commit.py") is None


def test_outside_any_checkout_there_is_no_commit(tmp_path):
    assert commit.checkout_commit(tmp_path, "code.py") is None


def test_the_recorded_commit_comes_first(tmp_path, monkeypatch):
    (tmp_path / commit.RECORD).write_text("abc123\n")
    assert commit.recorded_commit(tmp_path) == "abc123"
    assert commit.recorded_commit(tmp_path / "none") is None
    (tmp_path / commit.RECORD).write_text("\n")
    assert commit.recorded_commit(tmp_path) is None


def test_the_provenance_of_this_checkout_is_its_commit():
    expected = commit.checkout_commit(ROOT, "verify/core/commit.py")
    if expected is None:
        pytest.skip("the tests run outside a git checkout of the toolkit")
    assert expected.startswith(_git(ROOT, "rev-parse", "HEAD"))
    assert provenance(["run"])["git"] == expected


def test_the_build_step_records_the_source_commit(repo, tmp_path, monkeypatch):
    pytest.importorskip("setuptools")
    from setuptools.command.build_py import build_py
    from setuptools.dist import Distribution

    from verify.core.build_hook import BuildWithCommit

    (repo / "verify" / "core").mkdir(parents=True)
    (repo / "verify" / "core" / "commit.py").write_text("")
    _git(repo, "add", ".")
    _git(repo, "commit", "-qm", "two")
    monkeypatch.chdir(repo)
    monkeypatch.setattr(build_py, "run", lambda self: None)  # the copying is setuptools'
    step = BuildWithCommit(Distribution())
    step.build_lib, step.editable_mode = str(tmp_path / "lib"), False
    step.run()
    recorded = tmp_path / "lib" / "verify" / "core" / commit.RECORD
    assert recorded.read_text().strip() == _git(repo, "rev-parse", "HEAD")
    # an editable install asks its checkout at run time: nothing is recorded
    recorded.unlink()
    step.editable_mode = True
    step.run()
    assert not recorded.exists()


@pytest.mark.slow
@pytest.mark.skipif(commit.checkout_commit(ROOT, "verify/core/commit.py") is None,
                    reason="the tests run outside a git checkout of the toolkit")
def test_a_built_wheel_carries_the_commit(tmp_path):
    # pip builds in its own environment (the build-system's setuptools), as an install does
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w",
                    str(tmp_path), str(ROOT)], check=True, capture_output=True)
    wheel, = tmp_path.glob("*.whl")
    with zipfile.ZipFile(wheel) as archive:
        recorded = archive.read("verify/core/COMMIT").decode().strip()
    assert recorded == commit.checkout_commit(ROOT, "verify/core/commit.py")
