"""The report folder: written into a temporary folder beside its place and renamed into place,
so that the folder is the old report or the new one, never a mixture; a folder holding other
files, or an older report to which a file was added, is refused.
"""

import contextlib
import os
import shutil
import tempfile
from pathlib import Path

from verify.core.errors import InputError
from verify.report import probe_folder, readable_mode, shown_path, to_json
from verify.report.report_doc import MARKER, REPORT_FILES, markdown
from verify.report.report_html import html_page, latex_table

__all__ = ["check_report_dir", "staging_dir", "staged", "swap_folder", "write_report_dir"]


def check_report_dir(path):
    """Refuse, before any work, a ``--out`` folder that cannot hold a report.

    The folder may not exist yet (it is created), may be empty, or may hold an older verify
    report (it is replaced as a whole). A folder with other files is refused: a new report is
    never mixed with files it did not write.

    Raises
    ------
    InputError
        ``--out: ...`` saying what is wrong.
    """
    text = str(os.fspath(path))
    if not text.strip():
        raise InputError("--out", "expected a folder path, got ''")
    try:
        _check_report_dir(text)
    except OSError as exc:  # a name too long for the file system, a loop of links, ...
        raise InputError("--out", f"cannot write to {shown_path(text)!r} "
                         f"({exc.strerror or type(exc).__name__})") from None


def _check_report_dir(text):
    p = Path(text)
    if p.exists() and not p.is_dir():
        raise InputError("--out", f"expected a folder, got the file {text!r}")
    if p.is_dir() and any(p.iterdir()):
        if not (p / MARKER).is_file():
            raise InputError("--out", f"{text!r} exists and is not a verify report folder (it "
                             "has other files; give a new or empty folder, or an older "
                             "report's)")
        extra = _files_not_written_by_verify(p)
        if extra:
            raise InputError("--out", f"{text!r} is an older report, but {extra[0]!r} was not "
                             f"written by verify ({len(extra)} such file(s)); move them "
                             "away, or give another folder (a report replaces its folder "
                             "as a whole)")
    # the report is staged beside its place and renamed into it: a file must be creatable
    # there (root passes os.access on /proc and /sys, so a probe decides)
    probe_folder(p, text, "--out")


def _files_not_written_by_verify(folder):
    listed = set()
    for line in (folder / MARKER).read_text(encoding="utf-8", errors="replace").splitlines():
        if line.startswith("file: "):
            listed.add(line[len("file: "):])
    found = sorted(str(f.relative_to(folder)) for f in folder.rglob("*") if f.is_file())
    return [f for f in found if f != MARKER and f not in listed]


def staging_dir(path):
    """A new empty folder beside ``path`` to write the report into before it is renamed."""
    p = Path(os.fspath(path)).absolute()
    p.parent.mkdir(parents=True, exist_ok=True)
    return Path(tempfile.mkdtemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent))


@contextlib.contextmanager
def staged(path):
    """A staging folder for ``path`` (:func:`staging_dir`) to write into and then swap in
    (:func:`swap_folder`, within the block); removed when the block fails or is interrupted,
    so that no half-written folder is left behind."""
    stage = staging_dir(path)
    try:
        yield stage
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise


def swap_folder(stage, path, writer):
    """Mark ``stage`` as written by ``writer`` (listing its files) and put it in place of
    ``path``: an older folder there is renamed aside, the new one renamed to ``path``, the old
    one deleted; so ``path`` is at every moment either the old folder or the new one, never a
    mixture. Returns the absolute target path."""
    stage = Path(stage)
    written = sorted(str(f.relative_to(stage)) for f in stage.rglob("*") if f.is_file())
    (stage / MARKER).write_text(
        f"written by {writer}; the next one written here replaces the folder as a "
        "whole, and refuses to if it holds files not listed here\n"
        + "".join(f"file: {name}\n" for name in written), encoding="utf-8")
    # every file and figures/ already has a plain write's mode; only mkdtemp's folder is private
    os.chmod(stage, readable_mode() | 0o111)
    target = Path(os.fspath(path)).absolute()
    old = None
    if target.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".old", dir=target.parent))
        os.rmdir(old)
        os.replace(target, old)
    try:
        os.replace(stage, target)
    except BaseException:
        if old is not None:
            os.replace(old, target)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
    return target


def write_report_dir(path, content, stage):
    """Write the report files into ``stage`` (a folder from :func:`staging_dir` that already
    holds ``figures/``), then put it in place of ``path``.

    The swap: an older report at ``path`` is renamed aside, the new folder renamed to
    ``path``, the old one deleted; so ``path`` is at every moment either the old report or the
    new one, never a mixture. Returns the paths written.
    """
    stage = Path(stage)
    texts = {"results.json": to_json(content.doc), "report.md": markdown(content),
             "report.html": html_page(content), "claims.tex": latex_table(content)}
    for name, text in texts.items():
        (stage / name).write_text(text, encoding="utf-8")
    target = swap_folder(stage, path, "verify report")
    return {name: target / name for name in REPORT_FILES} | {"figures": target / "figures"}
