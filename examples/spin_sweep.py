"""Images of a Kerr hole for several spins with one compiled kernel: M and a are
runtime parameters, and with_params changes them for the kernel and the start
rule alike. Writes spin-<a>.png (and spin-sweep.npz with the shadow sizes).

    python examples/spin_sweep.py [SIZE] [OUTDIR]
"""

import sys
from pathlib import Path

import numpy as np

import symgen

size = int(sys.argv[1]) if len(sys.argv) > 1 else 200
out = Path(sys.argv[2]) if len(sys.argv) > 2 else Path(".")
cam = symgen.Camera(position=(-30, 0, 0), look_at=(0, 0, 0), fov_deg=30, width=size, height=size)
base = symgen.scenes.kerr(a=0.0, camera=cam)
spins = (0.0, 0.5, 0.9, 0.998)
images = symgen.render_many([base.with_params(a=a) for a in spins])
captured = []
for a, img in zip(spins, images):
    img.save(out / f"spin-{a}.png")
    captured.append(img.counts().get("captured", 0))
    print(f"a = {a}: {img.counts()}")
np.savez(out / "spin-sweep.npz", spins=np.array(spins), captured=np.array(captured))
