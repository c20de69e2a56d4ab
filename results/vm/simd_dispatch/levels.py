import time, sys, numpy as np, motes
import motes.bench
from motes.bench.peer_motes import Runner
motes.set_num_threads(1)
levels = motes.simd_levels() if hasattr(motes, "simd_levels") else [None]
scenes = sys.argv[1].split(",")
reps = int(sys.argv[2]) if len(sys.argv) > 2 else 5
for scene in scenes:
    for case in motes.bench.cases(scene, False):
        if scene in motes.bench.VARIANTS:
            r = motes.bench.VARIANTS[scene]["motes"][0](case)
        else:
            r = Runner(case)
        t = {lv: [] for lv in levels}
        for rep in range(reps):
            for lv in levels:
                if lv: motes.set_simd_level(lv)
                r.reset(); c = time.process_time(); r.run(); t[lv].append(time.process_time() - c)
        print(f"{case.label:22s} " + "  ".join(f"{lv or 'native-old'}: min {min(v)*1e3:7.1f} med {sorted(v)[len(v)//2]*1e3:7.1f} ms" for lv, v in t.items()), flush=True)
