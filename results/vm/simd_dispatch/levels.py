"""Every SIMD level of each scene's motes runner, in turn, in one process:
CPU time of one run, min and median over the repeats (ms).

    python results/vm/simd_dispatch/levels.py SCENES [REPEATS]

``SCENES`` is a comma-separated list of ``motes bench`` scene names. A
build without ``motes.simd_levels`` (the native builds from before the
dispatch) runs once, as ``native-old``.
"""

from __future__ import annotations

import sys
import time

import motes
import motes.bench
from motes.bench.peer_motes import Runner


def main() -> None:
    motes.set_num_threads(1)
    levels = motes.simd_levels() if hasattr(motes, "simd_levels") else [None]
    scenes = sys.argv[1].split(",")
    repeats = int(sys.argv[2]) if len(sys.argv) > 2 else 5
    for scene in scenes:
        for case in motes.bench.cases(scene, False):
            if scene in motes.bench.VARIANTS:
                runner = motes.bench.VARIANTS[scene]["motes"][0](case)
            else:
                runner = Runner(case)
            times: dict[str | None, list[float]] = {level: [] for level in levels}
            for _ in range(repeats):
                for level in levels:
                    if level:
                        motes.set_simd_level(level)
                    runner.reset()
                    start = time.process_time()
                    runner.run()
                    times[level].append(time.process_time() - start)
            cells = (
                f"{level or 'native-old'}: min {min(v) * 1e3:7.1f} "
                f"med {sorted(v)[len(v) // 2] * 1e3:7.1f} ms"
                for level, v in times.items()
            )
            print(f"{case.label:22s} " + "  ".join(cells), flush=True)


if __name__ == "__main__":
    main()
