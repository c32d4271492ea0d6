"""Rendering building blocks for symplectic ray tracing: camera, skies, shading, images.

The ray integration itself lives elsewhere; these parts only turn pixels into primary
rays and ray end states into colours and files.
"""

from symgen.files import atomic_write
from symgen.render.image import RenderImage, linear_to_srgb, srgb_to_linear
from symgen.tracing.camera import Camera, average_samples
from symgen.tracing.shading import STATUS_COLOURS, apply_status_colours, checker
from symgen.tracing.sky import ImageSky, ProceduralSky, sky_from_spec

__all__ = [
    "Camera",
    "average_samples",
    "ProceduralSky",
    "ImageSky",
    "sky_from_spec",
    "RenderImage",
    "checker",
    "STATUS_COLOURS",
    "apply_status_colours",
    "atomic_write",
    "linear_to_srgb",
    "srgb_to_linear",
]
