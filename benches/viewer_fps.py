"""Frames per second the viewer receives and draws, live and from a bake.

    .venv/bin/python benches/viewer_fps.py [--sizes 10000,100000,1000000] [--seconds 6]

For each size, a rain scene (gravity, drag, a ground plane) is (1) baked,
30 frames, and played in headless Chromium (Debian's, software rendering)
at 1x, and (2) run live on the server. The page counts frames received
(from the worker) and frames drawn (new frames that reached the screen);
the live server counts the frames it produced. Medians over the window,
read from the page's counters once a second.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import motes
from motes.viewer import server as viewer_server
from motes.viewer import session as viewer_session

SCENE = """
title = "rain, {n} particles"
[simulation]
integrator = "symplectic_euler"
dt = 1e-3
duration = {duration}
fps = 30
seed = 1
[[particles]]
name = "rain"
shape = "box"
min = [0.0, 0.0, 0.0]
max = [1.0, 1.0, 1.0]
count = {n}
velocity_spread = 0.1
[[forces]]
type = "gravity"
[[forces]]
type = "drag"
k = 0.1
[[colliders]]
type = "plane"
point = [0, 0, 0]
normal = [0, 1, 0]
restitution = 0.5
"""

ARGS = viewer_server.CHROMIUM_ARGS


def measure(browser, server, seconds: float, play: bool) -> tuple[float, float, float]:
    page = browser.new_page(viewport={"width": 1024, "height": 768})
    page.goto(server.url)
    page.wait_for_function("window.__motes && window.__motes.ready", timeout=120_000)
    if play:
        page.click("#play")
    time.sleep(1.5)  # settle
    received, drawn, produced = [], [], []
    session = server.session
    r0, d0 = page.evaluate("[__motes.received, __motes.drawn]")
    f0, t0 = getattr(session, "frame_index", 0), time.monotonic()
    for _ in range(int(seconds)):
        time.sleep(1.0)
        r1, d1 = page.evaluate("[__motes.received, __motes.drawn]")
        f1, t1 = getattr(session, "frame_index", 0), time.monotonic()
        dt = t1 - t0
        received.append((r1 - r0) / dt)
        drawn.append((d1 - d0) / dt)
        produced.append((f1 - f0) / dt)
        r0, d0, f0, t0 = r1, d1, f1, t1
    page.close()
    return statistics.median(received), statistics.median(drawn), statistics.median(produced)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", default="10000,100000,1000000")
    parser.add_argument("--seconds", type=float, default=6)
    parser.add_argument("--chromium", default="/usr/bin/chromium")
    args = parser.parse_args()
    from playwright.sync_api import sync_playwright

    rows = []
    with sync_playwright() as p, tempfile.TemporaryDirectory() as d:
        browser = p.chromium.launch(executable_path=args.chromium, args=ARGS, headless=True)
        for n in (int(s) for s in args.sizes.split(",")):
            bake = motes.bake(
                motes.Scene.from_toml(SCENE.format(n=n, duration=1.0)), Path(d) / f"rain{n}"
            )
            server = viewer_server.Server(viewer_session.BakeSession(bake)).start()
            rec, drw, _ = measure(browser, server, args.seconds, play=True)
            server.stop()
            rows.append((n, "bake", rec, drw, float("nan")))
            scene = motes.Scene.from_toml(SCENE.format(n=n, duration=1000.0))
            server = viewer_server.Server(viewer_session.live_session_for_scene(scene)).start()
            rec, drw, prod = measure(browser, server, args.seconds, play=False)
            server.stop()
            rows.append((n, "live", rec, drw, prod))
            print(rows[-2], rows[-1], flush=True)
        browser.close()
    print(f"threads {motes.get_num_threads()}")
    print("| particles | source | frames/s received | frames/s drawn | frames/s produced (live) |")
    print("|---|---|---|---|---|")
    for n, src, rec, drw, prod in rows:
        shown = "" if src == "bake" else f"{prod:.1f}"
        print(f"| {n:,} | {src} | {rec:.1f} | {drw:.1f} | {shown} |")


if __name__ == "__main__":
    main()
