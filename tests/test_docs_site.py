"""The documentation site builds with warnings as errors, and its API
reference says what the stubs say (not the compiled module's own docstrings)."""

from __future__ import annotations

import ast
import html
import re
import subprocess
import sys
from pathlib import Path

import pytest

import motes

ROOT = Path(__file__).resolve().parent.parent

pytest.importorskip("sphinx", reason="the docs extra is not installed (pip install -e '.[docs]')")
pytest.importorskip("autoapi", reason="the docs extra is not installed (pip install -e '.[docs]')")


def _stub_docstrings(path: Path) -> dict[str, str]:
    """The first line of the docstring of each top-level class of a stub, read with ast."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out = {}
    for node in tree.body:
        if isinstance(node, ast.ClassDef) and not node.name.startswith("_"):
            doc = ast.get_docstring(node)
            if doc:
                out[node.name] = doc.split("\n\n")[0]
    return out


def _text(page: Path) -> str:
    """The page's text: tags dropped, entities decoded, white space collapsed."""
    raw = re.sub(r"<[^>]+>", "", page.read_text(encoding="utf-8"))
    return " ".join(html.unescape(raw).split())


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("site")
    r = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html", "docs", out],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert r.returncode == 0, r.stderr[-4000:]
    return out


def test_the_reference_is_made_from_the_stubs(site):
    page = _text(site / "reference" / "motes" / "index.html")
    stubs = _stub_docstrings(ROOT / "python" / "motes" / "_motes.pyi")
    stubs.update(_stub_docstrings(ROOT / "python" / "motes" / "_kinds.pyi"))
    public = [name for name in stubs if name in motes.__all__]
    assert {"ParticleSystem", "State", "Gravity", "Plane", "Emitter"} <= set(public)
    for name in public:
        first = " ".join(stubs[name].split())
        # the page writes ``code`` as code: compare the words around it
        words = re.sub(r"``|`", "", first)
        assert words in page, name
    # the compiled module's own docstring differs from the stub's: the page has the stub's
    runtime = " ".join((motes.ParticleSystem.__doc__ or "").split("\n\n")[0].split())
    if runtime and runtime not in stubs["ParticleSystem"]:
        assert runtime not in page


def test_the_signatures_come_from_the_stubs_constructors(site):
    page = _text(site / "reference" / "motes" / "index.html")
    assert "ParticleSystem(dim: int = 3" in page
    assert "Gravity(g: _Vector | None = None)" in page


def test_the_guides_are_in_the_site(site):
    for guide in ("scenes", "bakes", "viewer", "architecture"):
        assert (site / f"{guide}.html").is_file(), guide
