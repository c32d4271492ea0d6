"""The paper's pictures: the renders (Fig. 3, 4), the error map (Fig. 6), a cost
map, and Fig. 2 (H along one ray, RK4 against a symplectic scheme at the same
step). `symgen figures --out docs` regenerates the documentation's images."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from symgen.files import atomic_write
from symgen.render.render import render
from symgen.runtime.kernel import Kernel
from symgen.tracing import scenes
from symgen.tracing.camera import Camera


def energy_along_ray(scene, direction, schemes=("rk4", "gl4"), dt=0.1, steps=3000):
    """H(t) along one ray of the scene for each scheme, all at the same step:
    {scheme: (t, H(t) - H(0))}. The ray is integrated without objects, so that
    every scheme covers the same stretch of path parameter."""
    o = np.array(scene.camera.position, dtype=float)[None]
    d = np.asarray(direction, dtype=float)[None]
    q0, p0 = scene.start(scene, o, d / np.linalg.norm(d))
    out = {}
    for name in schemes:
        k = Kernel(scene.traced, scheme=name)
        r = k.integrate(q0, p0, dt=dt, steps=steps, save_every=10)
        n = int(r.steps[0]) // 10 + 1  # a failed ray: only the states it reached
        e = k.energy(r.q_traj[0, :n], r.p_traj[0, :n])
        out[name] = (r.t[:n], e - e[0])
    return out


def plot_energy_along_ray(curves, path, title):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 4.0), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    styles = {"rk4": "--"}
    for name, (t, de) in curves.items():
        ax.plot(t, de, styles.get(name, "-"), label=name)
    ax.set_xlabel("path parameter")
    ax.set_ylabel("H(t) - H(0)")
    ax.set_title(title)
    ax.legend()
    fig.tight_layout()
    atomic_write(path, lambda tmp: fig.savefig(tmp, format="png"))
    return str(path)


def make_all(out="docs", size=400):
    """Render the documentation's pictures into `out`; returns the files written."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    bh = scenes.schwarzschild(rg=1.0, camera=Camera((-30, 0, 0), (0, 0, 0), (0, 0, 1), 60, size, size))
    img = render(bh)
    written += [
        img.save(out / "bh.png"),
        img.save_error_map(out / "bh_error_map.png"),
        img.save_cost_map(out / "bh_cost_map.png"),
    ]
    near = scenes.schwarzschild(rg=1.0, camera=Camera((-4, 0, 0), (-10, 0, 0), (0, 0, 1), 90, size, size))
    written.append(render(near).save(out / "bh_looking_away.png"))
    mir = scenes.mirage()
    mir = mir.with_camera(
        Camera(mir.camera.position, mir.camera.look_at, mir.camera.up, mir.camera.fov_deg, size, size * 3 // 4)
    )
    written.append(render(mir).save(out / "mirage.png"))
    fish = scenes.fisheye()
    written.append(
        render(
            fish.with_camera(
                Camera(
                    fish.camera.position, fish.camera.look_at, fish.camera.up, fish.camera.fov_deg, size // 2, size // 2
                )
            )
        ).save(out / "fisheye.png")
    )
    # Fig. 2 on the fish-eye, whose rays are closed circles: a ray can be followed
    # for many turns (the mirage's rays leave the medium after a few units)
    curves = energy_along_ray(scenes.fisheye(), direction=(1.0, 0.6, 0.2), dt=0.2, steps=4000)
    written.append(
        plot_energy_along_ray(curves, out / "fig2_energy.png", "fish-eye: H along one ray, dt = 0.2 (paper Fig. 2)")
    )
    return written
