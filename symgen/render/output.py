"""Per-pixel maps for other tools: FITS (astropy) and numpy .npz, with provenance.

Both files hold the same maps, each (H, W), row 0 at the top of the picture:

    intensity, redshift, hit_radius, image_order, ...   the scene's own maps (RenderImage.maps)
    status        integer code per pixel; the names are in the provenance ("status_codes")
    evaluations   Hamiltonian evaluations spent on the pixel
    energy_error  |H_end - H_start| along the ray
    exit_x, exit_y, exit_z   where the ray ended

and the provenance: the Hamiltonian, the traced Hamiltonian and time
transformation, the parameters, the camera, the objects, the integrator
(scheme, dt, tolerance, max_steps), symgen's version, the render's wall time,
and how a supersampled pixel combines its rays ("supersample_rules",
symgen.render.samples; in FITS also as COMMENT cards of the primary header).

FITS: one image HDU per map (EXTNAME the map's name), data flipped so that FITS
row 1 is the bottom of the picture (FITS convention: y grows upwards, as in the
PNG seen the right way up). Every HDU carries the same world coordinates: the
angular position of each pixel on the camera's sky, as a gnomonic (TAN)
projection centred on the optical axis (CTYPE 'RA---TAN' / 'DEC--TAN', CRVAL
(0, 0) at the image centre, CDELT = (180/pi) times a pixel's side on the unit
image plane), which is exactly the pinhole camera's projection; the first
angle grows to the right of the picture, the second upwards. The primary HDU's
header has the provenance as keywords (the Hamiltonians as long-string
CONTINUE cards) and all of it as JSON in the 'PROVJSON' extension.
astropy is the optional extra `symgen[fits]`.
"""

from __future__ import annotations

import json
import math
import os

import numpy as np

from symgen.errors import InputError
from symgen.files import atomic_write


def _provenance(img):
    prov = dict(img.meta.get("provenance", {}))
    prov["seconds"] = img.meta.get("seconds")
    prov["supersample"] = img.meta.get("supersample", 1)
    return prov


def maps(img):
    """(maps {name: (H, W) array}, status names in code order)."""
    names, codes = np.unique(img.status, return_inverse=True)
    out = dict(img.maps)
    out["status"] = codes.reshape(img.status.shape).astype(np.int16)
    out["evaluations"] = img.evaluations
    out["energy_error"] = img.energy_error
    for i, axis in enumerate("xyz"):
        out[f"exit_{axis}"] = img.exit[..., i]
    return out, [str(n) for n in names]


def save_npz(img, path):
    """The maps and the provenance (a JSON string under 'provenance') in an .npz file."""
    data, names = maps(img)
    prov = _provenance(img)
    prov["status_codes"] = names
    payload = {k: np.asarray(v) for k, v in data.items()}
    payload["provenance"] = np.array(json.dumps(prov, default=str))
    return atomic_write(path, lambda f: np.savez_compressed(f, **payload), pass_file=True)


def _angles(img):
    cam = img.meta.get("provenance", {}).get("camera")
    if cam is None:
        return None
    w = cam["width"]
    pix = 2 * math.tan(math.radians(cam["fov_deg"]) / 2) / w  # pixel side on the unit image plane
    return math.degrees(pix)  # TAN projection: plane coordinate (deg) = (180/pi) tan(angle)


def save_fits(img, path):
    """The maps as FITS image HDUs with angular axes and the provenance in the header."""
    try:
        from astropy.io import fits
    except ImportError as e:
        raise InputError("FITS output needs astropy: pip install 'symgen[fits]'") from e
    data, names = maps(img)
    prov = _provenance(img)
    prov["status_codes"] = names
    primary = fits.PrimaryHDU()
    hdr = primary.header
    hdr["ORIGIN"] = "symgen"
    hdr["SGVERS"] = str(prov.get("symgen_version", ""))
    hdr["SCENE"] = str(prov.get("scene", ""))
    hdr["SCHEME"] = str(prov.get("scheme", ""))
    hdr["MODE"] = str(prov.get("mode", ""))
    for key in ("dt", "tolerance", "max_steps", "seconds", "supersample"):
        if prov.get(key) is not None:
            hdr[f"HIERARCH SG {key.upper()}"] = prov[key]
    for k, v in prov.get("parameters", {}).items():
        hdr[f"HIERARCH SG PAR {k}"] = v
    cam = prov.get("camera", {})
    for k in ("position", "look_at", "up"):
        if k in cam:
            hdr[f"HIERARCH SG CAM {k.upper()}"] = " ".join(repr(float(x)) for x in cam[k])
    if "fov_deg" in cam:
        hdr["HIERARCH SG CAM FOV_DEG"] = cam["fov_deg"]
    for key, text in (
        ("HAMILTON", prov.get("hamiltonian")),
        ("TRACED", prov.get("traced")),
        ("TIMETRAN", prov.get("time_transform")),
    ):
        if text:
            hdr[key] = str(text)  # long strings: astropy writes CONTINUE cards
    hdr["STATUS"] = ",".join(f"{i}={n}" for i, n in enumerate(names))
    for name, rule in prov.get("supersample_rules", {}).items():  # how a pixel's samples combine
        hdr.add_comment(f"supersample {name}: {rule}")
    hdus = [primary]
    step = _angles(img)
    for name, arr in data.items():
        a = np.asarray(arr)
        a = a.astype(np.float64) if a.dtype.kind == "f" else a.astype(np.int32)
        h = fits.ImageHDU(np.ascontiguousarray(a[::-1]), name=name.upper()[:68])
        if step is not None:
            ny, nx = a.shape
            for ax, n in ((1, nx), (2, ny)):
                h.header[f"CTYPE{ax}"] = "RA---TAN" if ax == 1 else "DEC--TAN"
                h.header[f"CUNIT{ax}"] = "deg"
                h.header[f"CRPIX{ax}"] = (n + 1) / 2
                h.header[f"CRVAL{ax}"] = 0.0
                h.header[f"CDELT{ax}"] = step
            h.header["COMMENT"] = "world coordinates: directions on the camera's sky, TAN about the optical axis"
        hdus.append(h)
    hdus.append(fits.ImageHDU(np.frombuffer(json.dumps(prov, default=str).encode(), dtype=np.uint8), name="PROVJSON"))
    out = fits.HDUList(hdus)
    return atomic_write(path, lambda tmp: out.writeto(tmp, overwrite=True, output_verify="fix"))


def load_npz(path):
    """(maps, provenance) from a file written by save_npz."""
    with np.load(os.fspath(path), allow_pickle=False) as f:
        prov = json.loads(str(f["provenance"]))
        return {k: f[k] for k in f.files if k != "provenance"}, prov
