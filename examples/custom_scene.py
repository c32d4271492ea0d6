"""A black-hole scene built by hand from symgen's public pieces (docs/guide/scenes.md):
Hamiltonian, traced system, start rule, objects, time transformation.

    python examples/custom_scene.py [SIZE] [OUTDIR]
"""

import sys
from pathlib import Path

import sympy as sp

import symgen
from symgen.model.hamiltonian import reduce_cyclic
from symgen.tracing.scenes import Scene, SceneObject, shade_sky, time_transformed
from symgen.tracing.start import null_start

size = int(sys.argv[1]) if len(sys.argv) > 1 else 240
out = Path(sys.argv[2]) if len(sys.argv) > 2 else Path(".")

x, y, z, t = sp.symbols("x y z t")
px, py, pz, pt = sp.symbols("p_x p_y p_z p_t")
rg = sp.Symbol("r_g")
r = sp.sqrt(x**2 + y**2 + z**2)
H = (px**2 + py**2 + pz**2 - pt**2) / 2 - rg / (2 * r) * (pt + (x * px + y * py + z * pz) / r) ** 2
full = symgen.Hamiltonian(H, [x, y, z, t], [px, py, pz, pt], params={rg: 1.0})
reduced, _ = reduce_cyclic(full, {3: 1.0})  # t is cyclic; p_t = +1: into the past
g = r**2 / (r + 3 * rg)  # the step: small near the hole
traced = time_transformed(reduced, g)
start = null_start(full, time="t", orientation=-1)
objects = [SceneObject("sky", 500 - r, shade_sky), SceneObject("captured", r - rg, None)]
camera = symgen.Camera(position=(-20, 0, 2), look_at=(0, 0, 0), fov_deg=50, width=size, height=size * 3 // 4)
scene = Scene(
    "my hole",
    "Schwarzschild, by hand",
    full,
    traced,
    camera,
    objects,
    start,
    dt=0.75,
    scheme="gl8",
    newton_tol=1e-9,
    max_steps=4000,
    sky_lookup="position",
    time_transform=g,
)
img = symgen.render(scene)
img.save(out / "my_hole.png")
print(img.counts())
