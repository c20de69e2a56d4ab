"""Sphinx configuration of the documentation site: the guides of docs/ and
the API reference, made from the docstrings of the package and of the stubs
of its compiled core (python/motes/*.pyi), read as source (nothing is
imported). Build: .venv/bin/sphinx-build -W --keep-going -b html docs target/site
(warnings are errors; scripts/test.sh does it)."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _version() -> str:
    text = (ROOT / "Cargo.toml").read_text(encoding="utf-8")
    m = re.search(r'^version\s*=\s*"([^"]+)"', text, re.M)
    return m.group(1) if m else "unknown"


project = "motes"
author = "the motes authors"
copyright = "the motes authors"
release = version = _version()

extensions = [
    "autoapi.extension",  # the API reference, from the source and stubs
    "sphinx.ext.napoleon",  # the docstrings' "Args:" and "Returns:" sections
    "myst_parser",  # the guides are Markdown
]
napoleon_google_docstring = True
napoleon_numpy_docstring = False
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build"]

# -- the API reference -------------------------------------------------------
autoapi_type = "python"
autoapi_dirs = [str(ROOT / "python" / "motes")]
# a stub (.pyi) wins over the module beside it: _motes has no Python source,
# and _kinds.pyi documents the classes _kinds.py makes at import
autoapi_file_patterns = ["*.pyi", "*.py"]
autoapi_root = "reference"
autoapi_add_toctree_entry = False  # index.md places it
autoapi_keep_files = False
autoapi_member_order = "groupwise"
autoapi_options = [
    "members",
    "show-inheritance",
    "show-module-summary",
    "imported-members",  # motes' names are re-exported from its private modules
]
autoapi_ignore = [
    "*/bench/*",  # the benchmarks and their peers' kernels: a tool, not the API
    "*/__main__.py",
]
autoapi_python_class_content = "both"  # the class's docstring and its __init__'s
# names a module makes at import (motes.scene.models' unions of the declared
# kinds) cannot be followed by reading the source; every other warning stands
suppress_warnings = ["autoapi.python_import_resolution"]

# -- the guides -------------------------------------------------------------
myst_heading_anchors = 4
myst_enable_extensions = ["colon_fence"]

# -- HTML -------------------------------------------------------------------
html_theme = "furo"
html_title = f"motes {release}"


# -- the docstrings' mathematics ---------------------------------------------
# |v|, |b - a| are norms in the docstrings, not reST substitutions: escaped
# before the docstring is read (outside ``literals``)
_NORM = re.compile(r"``.*?``|\|(?=[^|\n]*\|)")


def _escape_norms(app, what, name, obj, options, lines) -> None:  # type: ignore[no-untyped-def]
    for i, line in enumerate(lines):
        lines[i] = _NORM.sub(lambda m: m.group() if m.group().startswith("``") else "\\|", line)


# the compiled classes are made by ``__new__`` (PyO3), which is where their
# stubs give the arguments; sphinx-autoapi reads a class's signature from
# ``__init__`` only: take ``__new__``'s where a class has no ``__init__``
def _patch_autoapi_signatures() -> None:
    from autoapi import _objects

    own = _objects.PythonClass.args

    def args(self):  # type: ignore[no-untyped-def]
        if self.constructor is None:
            for child in self.children:
                if child.short_name == "__new__" and child.type == "method":
                    return _objects._format_args(child.obj["args"], True, ignore_self="cls")
        return own.fget(self)

    _objects.PythonClass.args = property(args)


_patch_autoapi_signatures()


def setup(app):  # type: ignore[no-untyped-def]
    app.connect("autodoc-process-docstring", _escape_norms, priority=100)
