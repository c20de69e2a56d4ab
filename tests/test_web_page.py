"""The viewer's page ships in every install: it is committed (``python/motes/_web``,
built from ``web/`` by ``npm run build``), so the package has it without node.

These tests check the page the package loads is whole, that the committed
build is the build of the sources in ``web/`` (the hashes ``npm run build``
records, recomputed here by a second implementation), and that git does not
ignore it. CI also rebuilds the page from a fresh clone and fails when any
byte differs from the committed one, and installs the wheel into a fresh
virtual environment without Rust or node (``scripts/wheel_check.sh``)."""

from __future__ import annotations

import hashlib
import re
import shutil
import subprocess
from pathlib import Path

import pytest

import motes
from motes.viewer import server as vserver

ROOT = Path(__file__).resolve().parents[1]
WEB_SOURCES = ROOT / "web"
COMMITTED = ROOT / "python" / "motes" / "_web"
REBUILD = "run `npm ci && npm run build` in web/ (node >= 20) and commit python/motes/_web"


def _referenced_assets(text: str) -> set[str]:
    """The names of vite's built files (``name-HASH.js``, 8 characters of
    hash) that ``text`` names: as ``./assets/...`` in the page, and as a
    quoted name beside the script in the scripts."""
    return set(
        re.findall(r"[`\"'](?:\./assets/)?([A-Za-z0-9_]+-[A-Za-z0-9_-]{8}\.(?:js|css))[`\"']", text)
    )


@pytest.mark.smoke
def test_the_installed_package_has_the_whole_page():
    """The page the server serves is in the imported package (a wheel's
    install, or the tree of an editable one), and every asset that the page
    and its scripts name (the main script, the style sheet, the frame
    worker) is there."""
    web = vserver.WEB
    assert web == Path(motes.__file__).resolve().parent / "_web"
    index = web / "index.html"
    assert index.is_file(), f"{index} is missing: {REBUILD}"
    named = _referenced_assets(index.read_text(encoding="utf-8"))
    assert any(name.endswith(".js") for name in named) and any(n.endswith(".css") for n in named)
    seen: set[str] = set()
    while named - seen:
        name = sorted(named - seen)[0]
        seen.add(name)
        path = web / "assets" / name
        assert path.is_file(), f"the page names assets/{name}, which is missing: {REBUILD}"
        if name.endswith(".js"):
            named |= _referenced_assets(path.read_text(encoding="utf-8"))
    assert any(name.startswith("worker") for name in seen), sorted(seen)
    # nothing stale beside them: the assets folder holds what the page names
    assert sorted(p.name for p in (web / "assets").iterdir()) == sorted(seen)
    assert vserver._page_missing() is None


def _source_hashes(web: Path) -> dict[str, str]:
    """sha256 of each file of ``web`` the page is built from: every file but
    those under ``tests/`` and ``node_modules/`` and dot files, CRLF read as LF
    (as web/scripts/stamp.mjs does)."""
    hashes = {}
    for path in sorted(web.rglob("*")):
        rel = path.relative_to(web)
        if rel.parts[0] in ("tests", "node_modules") or any(p.startswith(".") for p in rel.parts):
            continue
        if path.is_file():
            data = path.read_bytes().replace(b"\r\n", b"\n")
            hashes[rel.as_posix()] = hashlib.sha256(data).hexdigest()
    return hashes


def _recorded_hashes(stamp: Path) -> dict[str, str]:
    recorded = {}
    for line in stamp.read_text(encoding="utf-8").splitlines():
        if line and not line.startswith("#"):
            digest, name = line.split("  ", 1)
            recorded[name] = digest
    return recorded


@pytest.mark.skipif(not WEB_SOURCES.is_dir(), reason="not a clone: web/ is not here")
def test_the_committed_page_is_built_from_the_sources_in_web():
    stamp = COMMITTED / "sources.sha256"
    assert stamp.is_file(), f"{stamp} is missing: {REBUILD}"
    recorded = _recorded_hashes(stamp)
    now = _source_hashes(WEB_SOURCES)
    changed = sorted(n for n in recorded.keys() & now.keys() if recorded[n] != now[n])
    added = sorted(now.keys() - recorded.keys())
    removed = sorted(recorded.keys() - now.keys())
    assert not (changed or added or removed), (
        f"the committed page is older than web/ (changed {changed}, new {added}, "
        f"gone {removed}): {REBUILD}"
    )
    # the sources the page needs are among those hashed
    assert {"index.html", "package-lock.json", "src/main.ts"} <= now.keys()


def test_the_source_hashes_see_every_change(tmp_path):
    """The recomputation notices an edited, an added and a removed file, and
    ignores the tests, node's modules and CRLF line endings."""
    web = tmp_path / "web"
    (web / "src").mkdir(parents=True)
    (web / "tests").mkdir()
    (web / "src" / "a.ts").write_bytes(b"let a = 1;\n")
    (web / "index.html").write_bytes(b"<html>\n")
    base = _source_hashes(web)
    assert sorted(base) == ["index.html", "src/a.ts"]
    assert base["src/a.ts"] == hashlib.sha256(b"let a = 1;\n").hexdigest()
    (web / "tests" / "a.test.ts").write_text("x")
    (web / "node_modules").mkdir()
    (web / "node_modules" / "m.js").write_text("x")
    (web / ".cache").write_text("x")
    (web / "src" / "a.ts").write_bytes(b"let a = 1;\r\n")
    assert _source_hashes(web) == base
    (web / "src" / "a.ts").write_bytes(b"let a = 2;\n")
    assert _source_hashes(web)["src/a.ts"] != base["src/a.ts"]
    (web / "src" / "b.ts").write_text("x")
    assert "src/b.ts" in _source_hashes(web)
    (web / "index.html").unlink()
    assert "index.html" not in _source_hashes(web)


@pytest.mark.skipif(
    shutil.which("git") is None or not (ROOT / ".git").exists(), reason="not a git clone"
)
def test_git_does_not_ignore_the_page():
    """The page is committed: an ignore rule for it would leave clones (and
    so every `pip install` of one) without it again."""
    files = [p.relative_to(ROOT).as_posix() for p in COMMITTED.rglob("*") if p.is_file()]
    assert files
    ignored = subprocess.run(
        ["git", "check-ignore", "--no-index", *files],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert ignored.returncode == 1, f"git ignores {ignored.stdout.split()}"
