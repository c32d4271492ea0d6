"""A thin Novikov-Thorne disk around a Kerr hole (a = 0.9) seen at inclination
80 deg: the intensity picture and the redshift map g = nu_obs / nu_em, with
the per-pixel maps as FITS (if astropy is installed) and .npz.

    python examples/kerr_disk.py [SIZE] [OUTDIR]      # docs: python examples/kerr_disk.py 480 docs
"""

import sys
from pathlib import Path

import numpy as np

import symgen
from symgen.tracing.disk import ThinDisk

size = int(sys.argv[1]) if len(sys.argv) > 1 else 400
out = Path(sys.argv[2]) if len(sys.argv) > 2 else Path(".")
inc = np.radians(80)
cam = symgen.Camera(
    position=(-45 * np.sin(inc), 0, 45 * np.cos(inc)),
    look_at=(0, 0, 0),
    up=(0, 0, 1),
    fov_deg=50,
    width=size,
    height=size * 5 // 8,
)
scene = symgen.scenes.kerr(a=0.9, camera=cam, disk=ThinDisk(inner="isco", outer=15.0))
img = symgen.render(scene)
img.save(out / "kerr_disk.png")
img.save_map(
    "redshift", out / "kerr_disk_redshift.png", cmap="coolwarm_r", center=1.0, label="redshift g = nu_obs / nu_em"
)
img.save_npz(out / "kerr_disk.npz")
try:
    img.save_fits(out / "kerr_disk.fits")
except symgen.InputError as e:  # astropy not installed
    print(e)
g = img.maps["redshift"]
print(
    img.counts(),
    f"g from {np.nanmin(g):.3f} to {np.nanmax(g):.3f};",
    "image orders",
    sorted(set(img.maps["image_order"][np.isfinite(img.maps["image_order"])].astype(int))),
)
