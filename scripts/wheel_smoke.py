"""Run by scripts/wheel_check.sh inside a fresh virtual environment holding
the wheel: checks that nothing there can build (no cargo, no node on the
PATH), that ``motes`` is the installed wheel and not the clone, then runs
``motes run``, serves a bake with ``motes view`` (fetching the page, its
assets and the bake's info with urllib, then stopping the server by its pid,
as Ctrl-C does) and the smoke subset of the tests (``pytest -m smoke``)."""

from __future__ import annotations

import json
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

ROOT = Path(sys.argv[1]).resolve()


def check(ok: bool, what: str) -> None:
    if not ok:
        sys.exit(f"wheel smoke: {what}")


def run(*args: str) -> str:
    print("$", " ".join(args), flush=True)
    done = subprocess.run(args, capture_output=True, text=True, timeout=300)
    check(done.returncode == 0, f"{args} exited {done.returncode}: {done.stderr[-2000:]}")
    return done.stdout


def fetch(url: str) -> bytes:
    with urllib.request.urlopen(url, timeout=30) as response:
        check(response.status == 200, f"GET {url}: {response.status}")
        body: bytes = response.read()
        return body


def main() -> None:
    for tool in ("cargo", "rustc", "node", "npm"):
        check(shutil.which(tool) is None, f"{tool} is on the PATH: {shutil.which(tool)}")
    import motes

    where = Path(motes.__file__).resolve()
    check(where.is_relative_to(Path(sys.prefix).resolve()), f"motes imported from {where}")
    check(not where.is_relative_to(ROOT), f"motes imported from the clone: {where}")
    print(f"motes {motes.__version__} from {where.parent}")

    print(run("motes", "run", "--no-progress"))
    with tempfile.TemporaryDirectory() as tmp:
        bake = Path(tmp) / "chain.bake"
        run(
            "motes", "run", str(ROOT / "scenes" / "chain.toml"), "--out", str(bake), "--no-progress"
        )
        view = subprocess.Popen(
            ["motes", "view", str(bake), "--no-browser"],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        try:
            assert view.stdout is not None
            lines = [view.stdout.readline() for _ in range(1)]
            while "serving" not in lines[-1] and lines[-1] and len(lines) < 10:
                lines.append(view.stdout.readline())
            found = re.search(r"serving (http://\S+\?token=(\S+))", lines[-1])
            check(found is not None, f"motes view printed {lines!r}")
            assert found is not None
            url, token = found.group(1), found.group(2)
            base = url.split("?")[0]
            page = fetch(url).decode()
            assets = re.findall(r'(?:src|href)="\./(assets/[^"]+)"', page)
            check(len(assets) >= 2, f"the page names no script and style sheet: {page[:300]!r}")
            for asset in assets:
                check(len(fetch(f"{base}{asset}?token={token}")) > 0, f"{asset} is empty")
            info = json.loads(fetch(f"{base}api/info?token={token}"))
            check(info["mode"] == "bake" and info["frames"] > 1, f"/api/info: {info}")
            print(f"motes view served the page, {len(assets)} assets and {info['frames']} frames")
        finally:
            view.send_signal(signal.SIGINT)
            try:
                code = view.wait(timeout=20)
            except subprocess.TimeoutExpired:
                view.kill()
                sys.exit("wheel smoke: motes view did not stop within 20 s of SIGINT")
        check(code in (0, 130, -signal.SIGINT), f"motes view exited {code} on SIGINT")

    files = sorted(
        str(p) for p in (ROOT / "tests").glob("test_*.py") if "pytest.mark.smoke" in p.read_text()
    )
    check(bool(files), "no test carries the smoke marker")
    started = time.monotonic()
    tests = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-m", "smoke", "-p", "no:cacheprovider", *files]
    )
    check(tests.returncode == 0, f"pytest -m smoke exited {tests.returncode}")
    print(f"the smoke subset passed in {time.monotonic() - started:.0f} s")


if __name__ == "__main__":
    main()
