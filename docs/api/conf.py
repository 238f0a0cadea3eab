"""Sphinx configuration of the cablerobot API reference (``docs/api``).

Build: ``pip install -e ".[docs]"`` then ``sphinx-build -W --keep-going -b html docs/api build/api``
(``tests/test_docs.py`` does exactly this and fails on any warning).
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "src"))  # the package itself when not installed

import cablerobot  # noqa: E402

project = "cablerobot"
author = "cablerobot developers"
release = version = cablerobot.__version__
copyright = "cablerobot developers"

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
]

# numpydoc: the docstrings are numpydoc; class members are listed by autodoc, not by numpydoc's tables
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
numpydoc_attributes_as_param_list = False

autodoc_default_options = {"members": True, "show-inheritance": True, "member-order": "bysource"}
autodoc_typehints = "none"  # the numpydoc sections give the types, with shapes and units
autodoc_preserve_defaults = True

templates_path: list[str] = []
exclude_patterns = ["_build"]
html_theme = "alabaster"
html_static_path: list[str] = []
html_title = f"cablerobot {release} API"

# importing the package for autodoc must not print plausibility or build warnings into the log
warnings.filterwarnings("ignore", category=UserWarning, module=r"cablerobot\..*")
