"""Per-pixel maps with provenance: .npz and FITS (astropy) round trips, the FITS
world coordinates against the camera's own pixel directions, and a scene's maps."""

import math

import numpy as np
import pytest
import sympy as sp

import symgen
from symgen.errors import InputError
from symgen.render.output import load_npz
from symgen.tracing import scenes

CAM = symgen.Camera(position=(-30, 0, 2), look_at=(0, 0, 0), fov_deg=30, width=10, height=6)


@pytest.fixture(scope="module")
def image():
    return symgen.render(scenes.kerr(a=0.7, camera=CAM).with_params(a=0.6))


def test_npz_round_trip(tmp_path, image):
    path = image.save_npz(tmp_path / "k.npz")
    maps, prov = load_npz(path)
    names = prov["status_codes"]
    assert np.array_equal(np.array(names)[maps["status"]], image.status)
    assert np.array_equal(maps["evaluations"], image.evaluations)
    assert np.array_equal(maps["energy_error"], image.energy_error)
    assert np.array_equal(np.stack([maps[f"exit_{c}"] for c in "xyz"], axis=-1), image.exit)
    assert prov["parameters"] == {"M": 1.0, "a": 0.6, "p_t": 1.0}  # the runtime value, not the default
    assert (prov["scheme"], prov["dt"], prov["tolerance"], prov["max_steps"]) == ("gl8", 0.75, 1e-9, 4000)
    assert prov["symgen_version"] == symgen.__version__
    assert prov["camera"]["position"] == [-30.0, 0.0, 2.0] and prov["camera"]["fov_deg"] == 30.0
    assert "KerrSchildR" in prov["hamiltonian"] and prov["time_transform"]
    assert set(prov["objects"]) == {"sky", "captured"}


def test_fits_maps_header_and_angles(tmp_path, image):
    from astropy.io import fits
    from astropy.wcs import WCS

    path = image.save_fits(tmp_path / "k.fits")
    with fits.open(path) as f:
        hdr = f[0].header
        assert hdr["SCHEME"] == "gl8" and hdr["SGVERS"] == symgen.__version__
        assert hdr["HIERARCH SG PAR a"] == 0.6 and hdr["HIERARCH SG DT"] == 0.75
        assert "KerrSchildR" in hdr["HAMILTON"]
        assert np.array_equal(f["EVALUATIONS"].data[::-1], image.evaluations)  # FITS row 1 = bottom
        assert np.array_equal(f["ENERGY_ERROR"].data[::-1], image.energy_error)
        # world coordinates: the angle of every pixel from the optical axis, as the camera has it
        w = WCS(f["STATUS"].header)
        f_, right, up = CAM.basis
        for row, col in ((0, 0), (5, 9), (2, 7)):
            d = CAM.pixel_direction(row, col)
            x, y = np.dot(d, right) / np.dot(d, f_), np.dot(d, up) / np.dot(d, f_)
            lon, lat = w.pixel_to_world_values(col, CAM.height - 1 - row)  # 0-based, FITS rows flipped
            lon = (lon + 180) % 360 - 180
            # TAN projection: the direction (cos lat cos lon, cos lat sin lon, sin lat) about the axis
            dx = math.cos(math.radians(lat)) * math.sin(math.radians(lon))
            dz = math.sin(math.radians(lat))
            dn = math.cos(math.radians(lat)) * math.cos(math.radians(lon))
            assert dx / dn == pytest.approx(x, abs=1e-12) and dz / dn == pytest.approx(y, abs=1e-12)


def test_fits_without_astropy_names_the_extra(tmp_path, image, monkeypatch):
    import builtins

    real = builtins.__import__

    def no_astropy(name, *a, **kw):
        if name.startswith("astropy"):
            raise ImportError("no astropy")
        return real(name, *a, **kw)

    monkeypatch.setattr(builtins, "__import__", no_astropy)
    with pytest.raises(InputError, match=r"symgen\[fits\]"):
        image.save_fits(tmp_path / "k.fits")


def test_scene_maps_reach_the_image_and_files(tmp_path):
    """A scene's own per-pixel maps (info["maps"]) are assembled per tile and saved."""
    x, y, z, px, py, pz = sp.symbols("x y z px py pz")
    H = symgen.Hamiltonian((px**2 + py**2 + pz**2) / 2, [x, y, z], [px, py, pz])
    r = sp.sqrt(x**2 + y**2 + z**2)
    sc = scenes.Scene(
        "flat",
        "flat",
        H,
        H,
        symgen.Camera(position=(0, 0, 0), look_at=(1, 0, 0), fov_deg=60, width=5, height=4),
        [scenes.SceneObject("sky", 2 - r, None)],
        scenes.optical_start(H),
        dt=0.3,
        info={"maps": lambda scene, rays: {"exit_height": rays.position[:, 2]}},
    )
    img = symgen.render(sc, scheme="rk4", tile_rows=1)
    assert np.allclose(img.maps["exit_height"], img.exit[..., 2])
    maps, _ = load_npz(img.save_npz(tmp_path / "f.npz"))
    assert np.array_equal(maps["exit_height"], img.maps["exit_height"])
    img.save_map("exit_height", tmp_path / "h.png")
    assert (tmp_path / "h.png").stat().st_size > 0
