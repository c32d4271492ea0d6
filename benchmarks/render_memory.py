"""Peak memory of symgen.render against the estimate of symgen.runtime.checks
(render_memory_estimate): each size renders in a fresh process, whose peak RSS
(getrusage ru_maxrss) less its RSS before the render (after a 4x4 warm-up render
that loads the kernel) is the render's own peak. Prints a markdown table.

    python benchmarks/render_memory.py [SIZE ...]      (default 256 512 1024 2048)
"""

import json
import subprocess
import sys

CHILD = r"""
import json, resource, sys, os
import numpy as np, symgen
from symgen.runtime.checks import render_memory_estimate
size = int(sys.argv[1])
def scene(n):
    cam = symgen.Camera(position=(-30, 0, 0), look_at=(0, 0, 0), up=(0, 0, 1), fov_deg=30, width=n, height=n)
    return symgen.scenes.schwarzschild(camera=cam)
symgen.render(scene(4))
def rss():
    with open("/proc/self/status") as fh:
        return next(int(l.split()[1]) * 1024 for l in fh if l.startswith("VmRSS:"))
base = rss()
img = symgen.render(scene(size))
import tempfile
with tempfile.TemporaryDirectory() as d:
    img.save(os.path.join(d, "render.png"))   # saving is part of the peak (the 8-bit sRGB copy)
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
print(json.dumps({"size": size, "peak": peak - base, "estimate": render_memory_estimate(size, size, 1, None)}))
"""


def main(sizes):
    print("| size | pixels | measured peak (MB) | bytes per pixel | estimate (MB) | estimate / measured |")
    print("|---:|---:|---:|---:|---:|---:|")
    for n in sizes:
        out = subprocess.run([sys.executable, "-c", CHILD, str(n)], capture_output=True, text=True, check=True)
        r = json.loads(out.stdout.strip().splitlines()[-1])
        px = n * n
        print(
            f"| {n}x{n} | {px:,} | {r['peak'] / 1e6:.1f} | {r['peak'] / px:.0f} | {r['estimate'] / 1e6:.1f} | "
            f"{r['estimate'] / r['peak']:.2f} |",
            flush=True,
        )


if __name__ == "__main__":
    main([int(a) for a in sys.argv[1:]] or [256, 512, 1024, 2048])
