"""The statue scene at about 1e3, 1e4, 1e5 and 1e6 triangles: motes' cost
per particle-step as the triangle count grows.

    python scripts/statue_scaling.py [--n 1000000] [--steps 20] [--repeats 3]
        [--threads 2] [--dtype float64] [--json out.json]

The same statue (``motes.bench.statue``: the head's cube-sphere cut into
``k × k`` cells a face, ``k`` from ``statue.SIZES``) and the same rain;
each detection (continuous, discrete) is built once per size, warmed up
by a step, then timed ``--repeats`` times from the same start (the
median is the figure). Prints a table with the growth factor per decade
of triangles, and the particles left inside (the bench's independent
test; none for continuous detection).
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time


def main(argv: list[str] | None = None) -> int:
    import motes
    from motes.bench import statue

    ap = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0])
    ap.add_argument("--n", type=int, default=1_000_000)
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--dtype", default="float64", choices=("float32", "float64"))
    ap.add_argument("--sizes", default=",".join(statue.SIZES), help="of " + ",".join(statue.SIZES))
    ap.add_argument("--json", default=None, help="also write the figures here")
    args = ap.parse_args(argv)
    if args.threads:
        motes.set_num_threads(args.threads)
    rows = []
    for size in args.sizes.split(","):
        k = statue.SIZES[size]
        case = statue.statue(args.dtype, args.n, args.steps, k)
        row: dict[str, object] = dict(size=size, k=k, triangles=case.params["triangles"])
        for runner_type in statue.MOTES_VARIANTS:
            start = time.perf_counter()
            runner = runner_type(case)
            build = time.perf_counter() - start
            times = []
            for _ in range(args.repeats):
                runner.reset()
                start = time.perf_counter()
                runner.run()
                times.append(time.perf_counter() - start)
            t = statistics.median(times)
            name = runner_type.detection
            row[f"{name} ns per particle-step"] = 1e9 * t / case.work
            row[f"{name} runs s"] = times
            row[f"{name} build s"] = build
            row[f"{name} inside"] = statue.inside(case, runner.positions())
            del runner
        rows.append(row)
        print(f"  {size}: {row['triangles']} triangles done", file=sys.stderr)
    print(
        f"statue scaling: {args.n} particles, {args.steps} steps, {args.dtype}, "
        f"threads {motes.get_num_threads()}, medians of {args.repeats}"
    )
    head = (
        f"{'triangles':>10} {'continuous ns':>14} {'x/decade':>9} {'discrete ns':>12} "
        f"{'x/decade':>9} {'inside c/d':>11} {'build s':>8}"
    )
    print(head)
    print("-" * len(head))
    prev: dict[str, float] = {}
    for row in rows:
        cells = []
        for name in ("continuous", "discrete"):
            ns = float(row[f"{name} ns per particle-step"])  # type: ignore[arg-type]
            tri = float(row["triangles"])  # type: ignore[arg-type]
            if name in prev:
                p_ns, p_tri = prev[name]
                growth = (ns / p_ns) ** (1.0 / math.log10(tri / p_tri))
                cells.append(f"{ns:>{14 if name == 'continuous' else 12}.1f} {growth:>9.2f}")
            else:
                cells.append(f"{ns:>{14 if name == 'continuous' else 12}.1f} {'-':>9}")
            prev[name] = (ns, tri)  # type: ignore[assignment]
        inside = f"{row['continuous inside']}/{row['discrete inside']}"
        print(
            f"{row['triangles']:>10} {cells[0]} {cells[1]} {inside:>11} "
            f"{float(row['continuous build s']):>8.2f}"  # type: ignore[arg-type]
        )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(
                dict(args=vars(args), threads=motes.get_num_threads(), rows=rows), fh, indent=1
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
