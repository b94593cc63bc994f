"""Sphinx configuration: the API reference from the numpydoc docstrings, and the tutorial
notebook (executed by the tests, not by the build: ``tests/test_docs.py``)."""

import os
import sys

sys.path.insert(0, os.path.abspath(".."))

project = "verify"
author = "the verify maintainers"
extensions = ["sphinx.ext.autodoc", "numpydoc"]
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
autodoc_member_order = "bysource"
exclude_patterns = ["_build"]
html_theme = "alabaster"
# the notebook is shown as a file to download and run (its cells are run by the tests);
# no notebook extension is needed to build the docs
html_extra_path = ["tutorial.ipynb"]
