"""An image's per-pixel arrays filled band by band (local tiles or Dask tasks),
and the provenance that goes with it."""

from __future__ import annotations

import numpy as np

from symgen.render.image import RenderImage
from symgen.render.samples import described


class Assembler:
    """The per-pixel arrays of an image, filled band by band."""

    def __init__(self, h, w):
        self.rgb = np.zeros((h, w, 3))
        self.status = np.empty((h, w), dtype=object)  # shared str objects: 8 bytes a pixel
        self.exit = np.zeros((h, w, 3))
        self.energy = np.zeros((h, w))
        self.evals = np.zeros((h, w), dtype=np.int64)
        self.maps = {}
        self.shape = (h, w)

    def put(self, r0, r1, out):
        self.rgb[r0:r1], self.status[r0:r1], self.exit[r0:r1] = out["rgb"], out["status"], out["exit"]
        self.energy[r0:r1], self.evals[r0:r1] = out["energy_error"], out["evaluations"]
        for k, v in out.get("maps", {}).items():
            self.maps.setdefault(k, np.full(self.shape, np.nan))[r0:r1] = v

    def image(self, meta):
        return RenderImage(
            rgb=self.rgb,
            status=self.status.astype(str),
            exit=self.exit,
            energy_error=self.energy,
            evaluations=self.evals,
            meta=meta,
            maps=self.maps,
        )


def provenance(scene, scheme=None, mode="symbolic", dt=None, max_steps=None, newton_tol=None):
    """What made an image, as text and numbers: the Hamiltonian, the traced one,
    the parameters, the camera, the objects, the integrator and symgen's version."""
    from symgen._version import __version__

    name, scene_dt, tol = scene.integration(scheme)
    cam = scene.camera
    text = scene.texts()
    return {
        "symgen_version": __version__,
        "scene": scene.name,
        "description": scene.description,
        **{k: text[k] for k in ("hamiltonian", "coordinates", "momenta", "traced", "time_transform")},
        "parameters": {k: float(v) for k, v in scene.parameters().items()},
        "objects": text["objects"],
        "camera": {
            "position": list(cam.position),
            "look_at": list(cam.look_at),
            "up": list(cam.up),
            "fov_deg": cam.fov_deg,
            "width": cam.width,
            "height": cam.height,
        },
        "scheme": name,
        "mode": mode,
        "dt": float(scene_dt if dt is None else dt),
        "tolerance": float(tol if newton_tol is None else newton_tol),
        "max_steps": int(scene.max_steps if max_steps is None else max_steps),
        "supersample_rules": described(scene),
    }
