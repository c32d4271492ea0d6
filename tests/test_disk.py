"""The Kerr scene's thin disk against facts: the redshift of a face-on
Schwarzschild disk seen from the axis, g = sqrt(1 - 3M/r) / sqrt(1 - 2M/r_cam);
mirror symmetry of a = 0 images (prograde mirrored = retrograde); the n = 1
image of the disk next to the photon ring; an optically thin disk adds every
crossing; the ISCO edge follows the spin."""

import numpy as np
import pytest

import symgen
from symgen.errors import InputError
from symgen.tracing import kerr
from symgen.tracing.disk import ThinDisk
from symgen.tracing.scenes import kerr as kerr_scene

M = 1.0


def test_face_on_schwarzschild_redshift():
    """On the axis every ray has l_z = x p_y - y p_x = 0, so g = u^t_obs / u^t_em
    exactly; u^t_em = 1/sqrt(1 - 3M/r) on a Schwarzschild circular orbit."""
    z_cam = 2000.0
    cam = symgen.Camera(
        position=(0, 0, z_cam),
        look_at=(0, 0, 0),
        up=(1, 0, 0),
        fov_deg=2 * np.degrees(np.arctan(21 / z_cam)),
        width=24,
        height=24,
    )
    img = symgen.render(kerr_scene(a=0.0, camera=cam, sky_radius=1e4, disk=ThinDisk(outer=20.0)))
    hit = img.status == "disk"
    assert hit.sum() > 200
    r, g = img.maps["hit_radius"][hit], img.maps["redshift"][hit]
    assert np.all((r >= 6 - 1e-9) & (r <= 20 + 1e-9))
    expected = np.sqrt(1 - 3 * M / r) / np.sqrt(1 - 2 * M / z_cam)
    assert np.max(np.abs(g / expected - 1)) < 1e-10
    assert np.max(np.abs(g / np.sqrt(1 - 3 * M / r) - 1)) < 1e-3  # far along the axis: sqrt(1 - 3M/r)
    assert np.all(img.maps["image_order"][hit] == 0)


def _edge_on_ish(a, prograde, width=32):
    cam = symgen.Camera(position=(-30, 0, 4), look_at=(0, 0, 0), up=(0, 0, 1), fov_deg=50, width=width, height=20)
    return symgen.render(kerr_scene(a=a, camera=cam, disk=ThinDisk(prograde=prograde)))


def test_zero_spin_images_are_mirror_symmetric():
    """At a = 0 the scene is symmetric under y -> -y, which maps the image's
    columns c -> W-1-c and a prograde disk to a retrograde one."""
    pro, retro = _edge_on_ish(0.0, True), _edge_on_ish(0.0, False)
    assert np.array_equal(pro.status, pro.status[:, ::-1])
    assert np.array_equal(pro.status, retro.status[:, ::-1])
    hit = pro.status == "disk"
    assert hit.sum() > 100
    mirrored = retro.maps["redshift"][:, ::-1]
    assert np.max(np.abs(pro.maps["redshift"][hit] - mirrored[hit])) < 1e-9
    # the approaching side (the left, +y, for a counter-clockwise disk seen from -x) is blueshifted
    g = pro.maps["redshift"]
    assert np.nanmax(g[:, :16]) > 1 > np.nanmin(g[:, 16:])


def test_image_order_and_thin_disk():
    """Order-1 pixels (one equatorial crossing before the disk) exist and lie just
    outside the shadow; a thin disk adds every crossing (at least the opaque light)."""
    cam = symgen.Camera(position=(-30, 0, 5), look_at=(0, 0, 0), up=(0, 0, 1), fov_deg=30, width=60, height=40)
    thick = symgen.render(kerr_scene(a=0.5, camera=cam, disk=True))
    thin = symgen.render(kerr_scene(a=0.5, camera=cam, disk=ThinDisk(opaque=False)))
    order = thick.maps["image_order"]
    assert {0, 1} <= set(order[np.isfinite(order)].astype(int))
    assert "disk" not in thin.counts() and np.nanmax(thin.maps["disk_crossings"]) >= 2
    both = np.isfinite(thick.maps["intensity"]) & np.isfinite(thin.maps["intensity"])
    assert np.all(thin.maps["intensity"][both] >= thick.maps["intensity"][both] * (1 - 1e-9))
    more = thin.maps["disk_crossings"] >= 2
    assert np.any(thin.maps["intensity"][more & both] > thick.maps["intensity"][more & both] * 1.001)


def test_isco_edge_follows_the_spin_and_bad_disks_are_refused():
    sc = kerr_scene(a=0.0, disk=True)
    assert sc.parameters()["r_in"] == pytest.approx(6.0)
    assert sc.with_params(a=0.9).parameters()["r_in"] == pytest.approx(kerr.isco(M, 0.9))
    with pytest.raises(InputError, match="photon orbit"):
        sc.with_params(r_in=2.5)
    for bad, match in (
        (dict(outer=-1.0), "outer"),
        (dict(inner="edge"), "inner"),
        (dict(prograde=1), "prograde"),
        (dict(emissivity="bright"), "emissivity"),
        (dict(inner=30.0), "must exceed"),
    ):
        with pytest.raises(InputError, match=match):
            kerr_scene(disk=ThinDisk(**bad))


def test_cli_renders_the_disk_with_its_maps(tmp_path):
    from symgen.cli import main
    from symgen.render.output import load_npz

    out = tmp_path / "m.npz"
    assert (
        main(
            [
                "render",
                "kerr",
                "--disk",
                "--size",
                "12x8",
                "--param",
                "a=0.5",
                "-q",
                "--npz",
                str(out),
                "-o",
                str(tmp_path / "d.png"),
            ]
        )
        == 0
    )
    maps, prov = load_npz(out)
    assert {"intensity", "redshift", "hit_radius", "image_order", "status"} <= set(maps)
    assert prov["parameters"]["a"] == 0.5 and prov["parameters"]["r_in"] == pytest.approx(kerr.isco(M, 0.5))
    assert main(["render", "mirage", "--disk", "-o", str(tmp_path / "x.png")]) == 2


def test_supersampled_maps_follow_their_rules(tmp_path):
    """A supersampled pixel's values are its s x s rays' combined by the rules of
    symgen.render.samples: intensity averaged with misses as 0, redshift averaged over
    the hits, image order and status (with exit) of the majority, a tie to the sample
    nearest the centre; evaluations summed. The FITS/npz provenance states the rules."""
    from collections import Counter

    from symgen.tracing.trace import trace

    inc = np.radians(80)
    s, w, h = 3, 8, 5
    cam = symgen.Camera((-30 * np.sin(inc), 0, 30 * np.cos(inc)), (0, 0, 0), (0, 0, 1), 44, w, h)
    sc = kerr_scene(a=0.9, camera=cam, disk=ThinDisk(opaque=False, outer=12.0))
    img = symgen.render(sc, supersample=s)
    d = cam.directions(supersample=s)  # the rays render traces, pixel after pixel
    rays = trace(sc, cam.origins(len(d)), d)
    per = {k: v.reshape(h, w, s * s) for k, v in sc.info["maps"](sc, rays).items()}
    I, g, order = per["intensity"], per["redshift"], per["image_order"]
    hit = np.isfinite(I)
    assert 0 < hit.sum() < hit.size and np.any(hit.any(axis=2) & ~hit.all(axis=2))  # partly covered pixels
    with np.errstate(invalid="ignore"):
        want_I = np.where(hit.any(axis=2), np.where(hit, I, 0).sum(axis=2) / (s * s), np.nan)
        want_g = np.where(hit.any(axis=2), np.where(hit, g, 0).sum(axis=2) / hit.sum(axis=2), np.nan)
    np.testing.assert_allclose(img.maps["intensity"], want_I, rtol=1e-14, equal_nan=True)
    np.testing.assert_allclose(img.maps["redshift"], want_g, rtol=1e-14, equal_nan=True)
    np.testing.assert_array_equal(img.evaluations, rays.evaluations.reshape(h, w, s * s).sum(axis=2))
    # nearest the centre first: the centre, then the edge midpoints, then the corners
    near = [4, 1, 3, 5, 7, 0, 2, 6, 8]
    st, ex = rays.status.reshape(h, w, s * s), rays.position.reshape(h, w, s * s, 3)

    def majority(vals):
        ok = [k for k in near if not (isinstance(vals[k], float) and np.isnan(vals[k]))]
        if not ok:
            return None, None
        c = Counter(vals[k] for k in ok)
        k = next(k for k in ok if c[vals[k]] == max(c.values()))
        return vals[k], k

    mixed = 0
    for i in range(h):
        for j in range(w):
            want, k = majority(list(st[i, j]))
            assert img.status[i, j] == want and np.array_equal(img.exit[i, j], ex[i, j, k]), (i, j)
            mixed += len(set(st[i, j])) > 1
            want, _ = majority([float(v) for v in order[i, j]])
            got = img.maps["image_order"][i, j]
            assert (np.isnan(got) and want is None) or got == want, (i, j)
    assert mixed > 0  # pixels whose samples end on different objects
    rules = img.meta["provenance"]["supersample_rules"]
    assert rules["intensity"].startswith("mean over the pixel's samples, samples without a value counting 0")
    assert rules["redshift"].startswith("mean over the pixel's samples that have a value")
    assert rules["status"].startswith("of the representative sample")
    from symgen.render.output import load_npz

    _, prov = load_npz(img.save_npz(tmp_path / "maps.npz"))
    assert prov["supersample"] == 3 and prov["supersample_rules"] == rules
    from astropy.io import fits

    with fits.open(img.save_fits(tmp_path / "maps.fits")) as f:
        text = " ".join(str(c) for c in f[0].header["COMMENT"])
    assert "supersample intensity: mean over the pixel's samples" in text.replace("  ", " ")
