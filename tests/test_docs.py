"""The docs (issue 21): the API reference builds from the numpydoc docstrings with warnings as
errors, and the tutorial notebook runs top to bottom (its own asserts: python-control's H2
norm of the exported loop equals the toolkit's)."""

from pathlib import Path

import pytest

DOCS = Path(__file__).resolve().parents[1] / "docs"


def test_api_reference_builds_without_a_warning(tmp_path):
    from sphinx.cmd.build import build_main

    code = build_main(["-W", "--keep-going", "-q", "-b", "html", str(DOCS), str(tmp_path)])
    assert code == 0
    page = (tmp_path / "api.html").read_text(encoding="utf-8")
    for name in ("closed_loop", "load_model", "make_report", "simulate", "AgentModel"):
        assert name in page
    assert (tmp_path / "tutorial.ipynb").is_file()


def test_a_broken_docstring_fails_the_build(tmp_path, monkeypatch):
    # negative control: the same extra function documented, well-formed then with an
    # unclosed emphasis: only the second fails the -W build
    import shutil

    from sphinx.cmd.build import build_main

    src = tmp_path / "src"
    shutil.copytree(DOCS, src)
    (src / "index.rst").write_text((src / "index.rst").read_text()
                                   + "\n.. autofunction:: extra_doc.f\n")
    monkeypatch.syspath_prepend(str(src))
    codes = []
    for k, summary in enumerate(("A well-formed *emphasis*.", "A bad *emphasis.")):
        (src / "extra_doc.py").write_text(f'def f(x):\n    """{summary}\n\n    Parameters\n'
                                          '    ----------\n    x : int\n    """\n')
        import sys

        sys.modules.pop("extra_doc", None)
        codes.append(build_main(["-W", "-q", "-E", "-b", "html", str(src),
                                 str(tmp_path / f"out{k}")]))
    assert codes[0] == 0 and codes[1] != 0


def test_tutorial_notebook_runs(tmp_path):
    nbformat = pytest.importorskip("nbformat")
    from nbclient import NotebookClient

    nb = nbformat.read(DOCS / "tutorial.ipynb", as_version=4)
    NotebookClient(nb, timeout=600, kernel_name="python3",
                   resources={"metadata": {"path": str(tmp_path)}}).execute()
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs
              if o.output_type == "error"]
    assert errors == []
    printed = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code"
                      for o in c.outputs)
    assert "cond.spanning_tree" in printed and "report written to" in printed
