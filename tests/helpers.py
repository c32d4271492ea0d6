"""Helpers shared by the tests (kept here, not in the package)."""

import numpy as np

import symgen
from symgen.tools.bench import impact_rays
from symgen.tools.exact import critical_impact_parameter

RG = 1.0
BC = critical_impact_parameter(RG)  # rays with b < BC are captured


def with_size(scene, n):
    """The scene seen by its own camera at n x n pixels."""
    c = scene.camera
    return scene.with_camera(symgen.Camera(c.position, c.look_at, c.up, c.fov_deg, n, n))


def black_hole_rays(scene, n, seed=7, b_max=20.0):
    """n rays from the camera with impact parameters log-uniform in [1.05 BC, b_max],
    in random orbit planes: (origins, directions)."""
    rng = np.random.default_rng(seed)
    b = BC * np.exp(rng.uniform(np.log(1.05), np.log(b_max / BC), n))
    origins, directions, _ = impact_rays(scene, b, rng.uniform(0, np.pi, n))
    return origins, directions
