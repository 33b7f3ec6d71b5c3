"""Sphinx configuration of the thrombosim documentation.

Build (warnings are errors)::

    sphinx-build -W --keep-going -b html docs docs/_build/html

Doctests of the documentation pages::

    sphinx-build -W --keep-going -b doctest docs docs/_build/doctest
"""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))
os.environ.setdefault("MPLBACKEND", "Agg")

import thrombosim  # noqa: E402  (installed package, or src/ on the path)

project = "thrombosim"
author = "The thrombosim authors"
copyright = "2020-2025, the thrombosim authors"  # noqa: A001
release = thrombosim.__version__
version = release

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.doctest",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "thrombosim_docs",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store"]

# MyST: $...$ and $$...$$ math, amsmath environments, ::: fences, definition lists
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3
myst_dmath_double_inline = True

# autodoc + numpydoc
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "none"  # the numpydoc sections carry the types and units
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

# doctest pages run in their own namespace; matplotlib without a display
doctest_global_setup = "import os\nos.environ.setdefault('MPLBACKEND', 'Agg')\n"

html_theme = "furo"
html_title = f"thrombosim {release}"
html_static_path: list[str] = []

# Narrow suppressions (each one a known docstring problem in the package, listed here so the
# rest of the build stays strict).
# - ``ref.citation``: the device presets cite their sources in data entries, not in the
#   docstring text, so numpydoc's renamed citations look unreferenced.
suppress_warnings = ["ref.citation"]

# Plain-text formulas in docstrings that reST would misread; escaped before parsing:
# ``|a - b|`` (a substitution reference to reST) and ``*KEYWORD`` (CalculiX keywords, an
# unterminated emphasis to reST). A docstring fixed in the package is left untouched.
_ABS = re.compile(r"(?<![\\`|\w])\|(?=[^\s|])([^|`\n]*?[^\s|\\])\|(?![\w|`])")
_KEYWORD = re.compile(r"(?<=[\s(])\*(?=[A-Z]{3,})")
_TABLE_FIXES = {  # (module, text in a simple table wider than its column) -> replacement
    ("thrombosim.suction.elements", "wall + fluid compliance  dV"):
        "wall+fluid compliance    dV",
}


def _escape_docstring(app, what, name, obj, options, lines):  # noqa: ANN001, ARG001
    if not name.startswith("thrombosim"):
        return
    for j, line in enumerate(lines):
        if line.lstrip().startswith("|"):
            continue  # a line block or a grid table
        line = _ABS.sub(r"\|\1\|", line)
        line = _KEYWORD.sub(r"\\*", line)
        for (module, old), new in _TABLE_FIXES.items():
            if name == module and old in line:
                line = line.replace(old, new)
        lines[j] = line


def setup(app):  # noqa: ANN001, ANN201
    app.connect("autodoc-process-docstring", _escape_docstring, priority=100)
