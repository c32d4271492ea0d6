"""Tests of the renderer's building blocks (camera, skies, shading, image output)."""

import dataclasses
import math
import os

import numpy as np
import pytest
from PIL import Image

from symgen.errors import InputError
from symgen.render import (
    STATUS_COLOURS,
    Camera,
    ImageSky,
    ProceduralSky,
    RenderImage,
    apply_status_colours,
    atomic_write,
    average_samples,
    checker,
    linear_to_srgb,
    sky_from_spec,
    srgb_to_linear,
)
from symgen.tracing.sky import AXIS_COLOURS


def angle(a, b):
    """Angle between two vectors, accurate also for small and large angles."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    return math.atan2(np.linalg.norm(np.cross(a, b)), float(np.dot(a, b)))


ODD_CAMERAS = [
    Camera((0, 0, 0), (1, 0, 0), fov_deg=60, width=5, height=3),
    Camera((1.0, -2.0, 0.5), (-3.0, 4.0, 2.0), up=(0.2, 0.1, 1.0), fov_deg=90, width=41, height=21),
    Camera((0, 0, 10), (0, 0, 0), up=(0, 1, 0), fov_deg=17.5, width=7, height=99),
    Camera((3, 3, 3), (0, 0, 0), fov_deg=150, width=101, height=1),
]


# ---------------------------------------------------------------------------------- camera
@pytest.mark.parametrize("cam", ODD_CAMERAS)
def test_centre_pixel_looks_at_target(cam):
    view = np.subtract(cam.look_at, cam.position)
    view /= np.linalg.norm(view)
    d = cam.pixel_direction(cam.height // 2, cam.width // 2)
    np.testing.assert_allclose(d, view, rtol=0, atol=1e-15)
    # and the same pixel of the full direction array
    full = cam.directions()
    np.testing.assert_allclose(full[(cam.height // 2) * cam.width + cam.width // 2], view, rtol=0, atol=1e-15)


@pytest.mark.parametrize("fov", [1.0, 30.0, 60.0, 90.0, 120.0, 170.0])
@pytest.mark.parametrize("width", [3, 4, 11, 400])
def test_horizontal_angle_between_outer_pixel_centres(fov, width):
    # Pinhole camera, fov measured between the outer pixel *edges*: the outer pixel
    # centres sit at x = +-tan(fov/2) (W-1)/W on the unit-distance image plane, so the
    # angle between them is 2 atan(tan(fov/2) (W-1)/W).
    cam = Camera((0, 0, 0), (0, 1, 0), fov_deg=fov, width=width, height=5)
    mid = 2  # odd height: the middle row contains the optical axis
    left, right = cam.pixel_direction(mid, 0), cam.pixel_direction(mid, width - 1)
    h = math.radians(fov) / 2
    expected = 2 * math.atan(math.tan(h) * (width - 1) / width)
    assert abs(angle(left, right) - expected) < 1e-12
    # A pinhole is not equiangular: the naive fov*(W-1)/W is wrong except for tiny fov.
    if fov >= 30:
        assert abs(angle(left, right) - math.radians(fov) * (width - 1) / width) > 1e-6


@pytest.mark.parametrize("s", [2, 3, 5])
def test_outer_subsamples_and_vertical_extent(s):
    fov, w, h = 80.0, 6, 5
    cam = Camera((0, 0, 0), (1, 0, 0), fov_deg=fov, width=w, height=h)
    t = math.tan(math.radians(fov) / 2)
    d = cam.directions(supersample=s).reshape(h, w, s, s, 3)
    # sub-sample grid points sit at (i + 1/2)/s inside the pixel; with odd s the middle
    # sub-row of the middle pixel row lies on the optical axis' row
    if s % 2:
        c = s // 2
        left, right = d[h // 2, 0, c, 0], d[h // 2, w - 1, c, s - 1]
        expected = 2 * math.atan(t * (w - 1.0 / s) / w)
        assert abs(angle(left, right) - expected) < 1e-12
    # square pixels: vertical angle between outer row centres (odd width, middle column)
    cam2 = Camera((0, 0, 0), (1, 0, 0), fov_deg=fov, width=7, height=4)
    top, bottom = cam2.pixel_direction(0, 3), cam2.pixel_direction(3, 3)
    assert abs(angle(top, bottom) - 2 * math.atan(t * 3 / 7)) < 1e-12
    assert abs(cam2.vertical_fov_deg - math.degrees(2 * math.atan(t * 4 / 7))) < 1e-12


def test_up_points_to_row_zero_and_image_not_mirrored():
    cam = Camera((0, 0, 0), (1, 0, 0), up=(0, 0, 1), fov_deg=60, width=9, height=7)
    top, bottom = cam.pixel_direction(0, 4), cam.pixel_direction(6, 4)
    assert top[2] > 0.3 and bottom[2] < -0.3
    # looking along +x with z up, +y is on the left (right-handed world)
    left, right = cam.pixel_direction(3, 0), cam.pixel_direction(3, 8)
    assert left[1] > 0.3 and right[1] < -0.3
    # a non-orthogonal up vector still points to row 0
    cam = Camera((1, 2, 3), (4, -1, 2), up=(0.5, 0.5, 1.0), width=11, height=11)
    up = np.asarray(cam.up) / np.linalg.norm(cam.up)
    dirs = cam.directions().reshape(11, 11, 3)
    heights = dirs[:, 5] @ up
    assert np.all(np.diff(heights) < 0)  # strictly decreasing from row 0 downwards


def test_unit_norms_and_shapes():
    cam = ODD_CAMERAS[1]
    for s in (1, 2, 3):
        d = cam.directions(supersample=s)
        assert d.shape == (cam.height * cam.width * s * s, 3) and d.dtype == np.float64
        np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, rtol=0, atol=1e-15)
    f, r, u = cam.basis
    np.testing.assert_allclose(np.array([f, r, u]) @ np.array([f, r, u]).T, np.eye(3), atol=1e-15)


def test_directions_order_rows_and_pixel_direction_agree():
    cam = Camera((0, 0, 0), (0, 0, -1), up=(0, 1, 0), fov_deg=70, width=6, height=4)
    full = cam.directions()
    for r in range(cam.height):
        for c in range(cam.width):
            np.testing.assert_array_equal(full[r * cam.width + c], cam.pixel_direction(r, c))
    np.testing.assert_array_equal(cam.directions(rows=slice(1, 3)), full[6:18])
    np.testing.assert_array_equal(cam.directions(rows=range(2, 4)), full[12:24])
    np.testing.assert_array_equal(cam.directions(rows=[3, 0]), np.concatenate([full[18:24], full[0:6]]))
    s = 3
    sub = cam.directions(supersample=s, rows=range(1, 2))
    assert sub.shape == (cam.width * s * s, 3)
    np.testing.assert_array_equal(sub, cam.directions(supersample=s)[cam.width * s * s : 2 * cam.width * s * s])
    with pytest.raises(ValueError):
        cam.directions(rows=[4])
    with pytest.raises(ValueError):
        cam.directions(supersample=0)


def test_supersamples_contiguous_and_average_to_centre():
    cam = Camera((0, 0, 0), (1, 0.2, -0.1), fov_deg=50, width=8, height=6)
    s = 4
    d = cam.directions(supersample=s)
    _, right, up = cam.basis
    per_pixel = d.reshape(cam.height * cam.width, s * s, 3)
    # within a pixel: first sample top-left, last bottom-right; sub-rows then sub-columns
    assert np.all(per_pixel[:, 0] @ up > per_pixel[:, -1] @ up)
    assert np.all(per_pixel[:, 0] @ right < per_pixel[:, -1] @ right)
    assert np.all(per_pixel[:, 0] @ right < per_pixel[:, 1] @ right)
    centres = cam.directions()
    mean = average_samples(d, s)
    mean /= np.linalg.norm(mean, axis=1, keepdims=True)
    pix = math.radians(cam.fov_deg) / cam.width
    err = np.array([angle(a, b) for a, b in zip(mean, centres)])
    assert err.max() < 0.01 * pix  # tiny compared with a pixel
    # every sample lies within its pixel's footprint (< pixel diagonal from the centre)
    spread = np.array([angle(a, centres[i // (s * s)]) for i, a in enumerate(d)])
    assert spread.max() < 0.75 * pix


def test_average_samples():
    v = np.arange(8.0).reshape(8, 1) * np.array([[1.0, 10.0]])
    np.testing.assert_array_equal(average_samples(v, 2), [[1.5, 15.0], [5.5, 55.0]])
    np.testing.assert_array_equal(average_samples(np.arange(9.0), 3), [4.0])
    np.testing.assert_array_equal(average_samples(v, 1), v)
    with pytest.raises(ValueError):
        average_samples(np.zeros((6, 3)), 2)


def test_origins():
    cam = Camera((1.5, -2, 3), (0, 0, 0))
    o = cam.origins(4)
    assert o.shape == (4, 3) and o.dtype == np.float64
    np.testing.assert_array_equal(o, [[1.5, -2, 3]] * 4)
    o[0, 0] = 99
    assert cam.origins(1)[0, 0] == 1.5
    assert cam.origins(0).shape == (0, 3)


BAD = [
    ("position", dict(position=(0, 0)), "position"),
    ("position", dict(position=(0, 0, float("nan"))), "position"),
    ("position", dict(position="abc"), "position"),
    ("position", dict(position=(0, 0, None)), "position"),
    ("look_at", dict(look_at=(float("inf"), 0, 0)), "look_at"),
    ("look_at", dict(look_at=(0, 0, 0, 0)), "look_at"),
    ("look_at", dict(look_at=(1.0, 2.0, 3.0), position=(1.0, 2.0, 3.0)), "look_at"),
    ("up", dict(up=(0, 0, 0)), "up"),
    ("up", dict(up=(5, 0, 0)), "up"),  # parallel to the view direction +x
    ("up", dict(up=(-1e-3, 0, 0)), "up"),  # antiparallel
    ("up", dict(up=(0, 0, float("nan"))), "up"),
    ("fov_deg", dict(fov_deg=0), "fov_deg"),
    ("fov_deg", dict(fov_deg=180), "fov_deg"),
    ("fov_deg", dict(fov_deg=-10), "fov_deg"),
    ("fov_deg", dict(fov_deg=float("nan")), "fov_deg"),
    ("fov_deg", dict(fov_deg="60"), "fov_deg"),
    ("fov_deg", dict(fov_deg=True), "fov_deg"),
    ("width", dict(width=0), "width"),
    ("width", dict(width=-3), "width"),
    ("width", dict(width=10.0), "width"),
    ("width", dict(width=16385), "width"),
    ("width", dict(width=True), "width"),
    ("height", dict(height=0), "height"),
    ("height", dict(height=2.5), "height"),
    ("height", dict(height=100000), "height"),
    ("height", dict(height="400"), "height"),
]


@pytest.mark.parametrize("field,kwargs,word", BAD, ids=[f"{b[0]}-{i}" for i, b in enumerate(BAD)])
def test_camera_rejects_bad_values(field, kwargs, word):
    args = dict(position=(0, 0, 0), look_at=(1, 0, 0))
    args.update(kwargs)
    with pytest.raises(ValueError, match=word):
        Camera(**args)


def test_camera_is_frozen_hashable_and_normalises_types():
    cam = Camera(np.array([0, 0, 0]), [1, 0, 0], up=np.array([0, 0, 1]), fov_deg=45, width=np.int64(8), height=4)
    assert cam.position == (0.0, 0.0, 0.0) and isinstance(cam.width, int) and cam.fov_deg == 45.0
    assert cam == Camera((0, 0, 0), (1, 0, 0), fov_deg=45, width=8, height=4)
    assert len({cam, Camera((0, 0, 0), (1, 0, 0), fov_deg=45, width=8, height=4)}) == 1
    with pytest.raises(dataclasses.FrozenInstanceError):
        cam.width = 10
    with pytest.raises(ValueError):
        cam.pixel_direction(4, 0)
    # 16384 is the largest allowed size
    assert Camera((0, 0, 0), (1, 0, 0), width=16384, height=1).width == 16384


# ------------------------------------------------------------------------------------ skies
def _write_png(path, arr):
    Image.fromarray(np.asarray(arr, dtype=np.uint8)).save(path, format="PNG")


def _lonlat(lon, lat):
    return np.array([math.cos(lat) * math.cos(lon), math.cos(lat) * math.sin(lon), math.sin(lat)])


TEX = np.array(
    [
        [[255, 0, 0], [0, 255, 0], [0, 0, 255], [255, 255, 255]],
        [[0, 0, 0], [255, 255, 0], [0, 255, 255], [128, 0, 255]],
    ],
    dtype=np.uint8,
)


def test_image_sky_texel_centres_wrap_and_poles(tmp_path):
    p = tmp_path / "sky.png"
    _write_png(p, TEX)
    sky = ImageSky(p)
    lin = srgb_to_linear(TEX / 255.0)
    assert abs(lin[1, 3, 0] - 0.21586050011389926) < 1e-12  # sRGB 128 -> linear
    # texel (r, c) centre: lon = pi - 2 pi (c + 1/2)/4, lat = pi/2 - pi (r + 1/2)/2
    dirs, expect = [], []
    for r in range(2):
        for c in range(4):
            dirs.append(_lonlat(math.pi - 2 * math.pi * (c + 0.5) / 4, math.pi / 2 - math.pi * (r + 0.5) / 2))
            expect.append(lin[r, c])
    got = sky(np.array(dirs))
    np.testing.assert_allclose(got, expect, rtol=0, atol=1e-12)
    # the direction of +x (lon 0) at lat +45 deg is halfway between columns 1 and 2 of row 0
    np.testing.assert_allclose(sky(_lonlat(0.0, math.pi / 4)[None] * 7.0)[0], 0.5 * (lin[0, 1] + lin[0, 2]), atol=1e-12)
    # wrap-around: lon = +-180 deg is halfway between the last and the first column
    for y in (1e-300, -1e-300):
        d = np.array([[-1.0, y, 1.0]])
        np.testing.assert_allclose(sky(d)[0], 0.5 * (lin[0, 0] + lin[0, 3]), atol=1e-12)
    # poles clamp: straight up gives the mean of the two row-0 texels around that longitude
    up = np.array([[1e-9, 0.0, 1.0]])
    np.testing.assert_allclose(sky(up)[0], 0.5 * (lin[0, 1] + lin[0, 2]), atol=1e-6)
    # invalid directions give black; output shape and range
    out = sky(np.array([[0.0, 0.0, 0.0], [np.nan, 1.0, 0.0]]))
    np.testing.assert_array_equal(out, 0.0)
    assert sky.colour(np.array(dirs)).shape == (8, 3)
    # linear (non-sRGB) interpretation
    np.testing.assert_allclose(ImageSky(p, srgb=False)(np.array(dirs)), (TEX / 255.0).reshape(8, 3), atol=1e-12)


def test_image_sky_errors(tmp_path):
    with pytest.raises(InputError, match="cannot read sky image .*does not exist or is not a readable regular"):
        ImageSky(tmp_path / "missing.png")
    bad = tmp_path / "notes.png"
    bad.write_text("this is not an image\n")
    with pytest.raises(ValueError):
        ImageSky(bad)
    with pytest.raises(ValueError):
        ImageSky(tmp_path)


def test_sky_from_spec(tmp_path):
    assert isinstance(sky_from_spec(None), ProceduralSky)
    assert isinstance(sky_from_spec("procedural"), ProceduralSky)
    sky = sky_from_spec({"type": "procedural", "grid_deg": 10, "stars": 5, "seed": 2})
    assert isinstance(sky, ProceduralSky) and sky.grid_deg == 10 and sky.stars == 5
    p = tmp_path / "s.png"
    _write_png(p, TEX)
    assert isinstance(sky_from_spec(str(p)), ImageSky)
    assert isinstance(sky_from_spec(p), ImageSky)
    assert isinstance(sky_from_spec({"type": "image", "path": str(p)}), ImageSky)
    assert sky_from_spec(sky) is sky
    with pytest.raises(InputError, match="cannot read sky image"):
        sky_from_spec(str(tmp_path / "nope.jpg"))
    with pytest.raises(ValueError):
        sky_from_spec({"type": "fractal"})
    with pytest.raises(TypeError):
        sky_from_spec(42)


def _random_dirs(n, seed=0):
    d = np.random.default_rng(seed).normal(size=(n, 3))
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def test_procedural_sky_deterministic_range_and_seed():
    d = _random_dirs(20000)
    a = ProceduralSky()(d)
    b = ProceduralSky(grid_deg=15, stars=4000, seed=1)(d)
    assert a.shape == (20000, 3) and a.dtype == np.float64
    np.testing.assert_array_equal(a, b)
    assert a.min() >= 0.0 and a.max() <= 1.0
    c = ProceduralSky(seed=2)(d)
    assert not np.array_equal(a, c)
    # leading shape is kept, invalid rows are black
    img = ProceduralSky()(d[:12].reshape(3, 4, 3))
    assert img.shape == (3, 4, 3)
    np.testing.assert_array_equal(img.reshape(12, 3), a[:12])
    np.testing.assert_array_equal(ProceduralSky()(np.array([[0.0, 0, 0], [np.inf, 0, 0]])), 0.0)


def test_procedural_sky_tells_directions_apart():
    sky = ProceduralSky(stars=0)
    axes = {"+x": (1, 0, 0), "-x": (-1, 0, 0), "+y": (0, 1, 0), "-y": (0, -1, 0), "+z": (0, 0, 1), "-z": (0, 0, -1)}
    got = sky(np.array(list(axes.values()), dtype=float))
    np.testing.assert_allclose(got, [AXIS_COLOURS[k] for k in axes], atol=1e-12)
    assert len({tuple(np.round(c, 6)) for c in got}) == 6
    # hemispheres: between grid lines the north is blue-ish, the south red-ish
    g = math.radians(15)
    north = sky(_lonlat(g * 1.5, g * 0.5)[None])[0]
    south = sky(_lonlat(g * 1.5, -g * 0.5)[None])[0]
    assert north[2] > north[0] and south[0] > south[2]
    # grid lines are much brighter than the cells between them
    on_lat = sky(_lonlat(g * 1.5, g)[None])[0]
    on_lon = sky(_lonlat(g * 2, g * 0.5)[None])[0]
    assert on_lat.sum() > 5 * north.sum() and on_lon.sum() > 5 * north.sum()
    # the meridian through +y is green, the one through -x cyan (not hemisphere-coloured)
    m = sky(_lonlat(math.pi / 2, 0.3)[None])[0]
    assert m[1] > 0.9 and m[0] < 0.4
    m = sky(_lonlat(math.pi, -0.3)[None])[0]
    assert m[2] > 0.9 and m[1] > 0.7 and m[0] < 0.3


def test_procedural_sky_stars():
    with_stars = ProceduralSky(stars=300, seed=5)
    stars = with_stars.star_directions
    assert stars.shape == (300, 3)
    np.testing.assert_allclose(np.linalg.norm(stars, axis=1), 1.0, atol=1e-14)
    dark = ProceduralSky(stars=0, seed=5)
    gain = (with_stars(stars) - dark(stars)).sum(axis=1)
    # every star brightens its centre (except the few hidden under an axis marker)
    assert np.mean(gain > 0.04) > 0.95
    assert np.all(gain >= -1e-12)
    # away from stars the two skies agree (the band does not depend on the star count)
    d = _random_dirs(5000, seed=3)
    far = np.min(np.arccos(np.clip(d @ stars.T, -1, 1)), axis=1) > math.radians(1.0)
    np.testing.assert_array_equal(with_stars(d[far]), dark(d[far]))
    with pytest.raises(ValueError):
        ProceduralSky(grid_deg=0)
    with pytest.raises(ValueError):
        ProceduralSky(stars=-1)


# ---------------------------------------------------------------------------------- shading
def test_checker_and_status_colours():
    pts = np.array([[0.5, 0.5, -1], [1.5, 0.5, -1], [-0.5, 0.5, -1], [-0.5, -0.5, -1], [2.0, 3.0, 0], [np.nan, 0, 0]])
    c = checker(pts)
    a, b = (0.85, 0.8, 0.7), (0.25, 0.22, 0.2)
    np.testing.assert_array_equal(c, [a, b, b, a, b, (0, 0, 0)])
    c2 = checker(pts[:5] * 3.0, size=3.0, colours=((1, 1, 1), (0, 0, 0)))
    np.testing.assert_array_equal(c2[:, 0], [1, 0, 0, 1, 0])
    with pytest.raises(ValueError):
        checker(pts, size=0)
    assert STATUS_COLOURS["max_steps"] == (1.0, 0.0, 1.0)
    assert STATUS_COLOURS["newton_failed"] == (1.0, 0.0, 0.0)
    assert STATUS_COLOURS["non_finite"] == (1.0, 1.0, 0.0)
    assert STATUS_COLOURS["captured"] == (0.0, 0.0, 0.0)
    rgb = np.full((2, 2, 3), 0.5)
    out = apply_status_colours(rgb, np.array([["sky", "max_steps"], ["non_finite", "ground"]]))
    np.testing.assert_array_equal(out[0, 0], 0.5)
    np.testing.assert_array_equal(out[0, 1], (1, 0, 1))
    np.testing.assert_array_equal(out[1, 0], (1, 1, 0))
    np.testing.assert_array_equal(rgb, 0.5)  # input untouched


# ------------------------------------------------------------------------------------ image
def _image(h=3, w=4):
    rgb = np.zeros((h, w, 3))
    rgb[0, 0] = (1.0, 0.0, 0.5)  # top-left
    rgb[0, w - 1] = (0.0, 1.0, 0.0)  # top-right
    rgb[h - 1, 0] = (2.0, -1.0, np.nan)  # out of range / non-finite -> clipped / 0
    rgb[h - 1, w - 1] = (0.0031308, 0.21586050011389926, 0.5)
    status = np.full((h, w), "sky", dtype=object)
    status[1, 1] = "captured"
    status[1, 2] = "max_steps"
    status[2, 1] = "captured"
    err = np.logspace(-16, -3, h * w).reshape(h, w)
    err[0, 1] = 0.0
    err[0, 2] = np.nan
    err[1, 0] = np.inf
    ev = np.arange(h * w).reshape(h, w) * 100
    return RenderImage(
        rgb=rgb,
        status=status,
        exit=np.zeros((h, w, 3)),
        energy_error=err,
        evaluations=ev,
        meta={"scene": "test", "scheme": "gauss4"},
    )


def test_render_image_fields_and_counts():
    img = _image()
    assert img.rgb.dtype == np.float64 and img.evaluations.dtype == np.int64
    assert img.status.dtype.kind == "U" and img.status.shape == (3, 4)
    assert (img.height, img.width) == (3, 4)
    assert img.counts() == {"sky": 9, "captured": 2, "max_steps": 1}
    with pytest.raises(ValueError):
        RenderImage(
            rgb=np.zeros((3, 4, 3)),
            status=np.full((3, 5), "sky"),
            exit=np.zeros((3, 4, 3)),
            energy_error=np.zeros((3, 4)),
            evaluations=np.zeros((3, 4), int),
        )
    flat = RenderImage.from_flat(
        3,
        4,
        img.rgb.reshape(-1, 3),
        img.status.ravel(),
        img.exit.reshape(-1, 3),
        img.energy_error.ravel(),
        img.evaluations.ravel(),
    )
    np.testing.assert_array_equal(flat.status, img.status)
    assert RenderImage.empty(2, 5).rgb.shape == (2, 5, 3)


def test_srgb_round_trip():
    x = np.linspace(0, 1, 101)
    np.testing.assert_allclose(srgb_to_linear(linear_to_srgb(x)), x, atol=1e-12)
    assert abs(linear_to_srgb(0.5) - 0.7353569830524495) < 1e-12


def test_save_png_round_trip(tmp_path):
    img = _image()
    path = tmp_path / "out.png"
    assert img.save(path) == str(path)
    with Image.open(path) as im:
        assert im.format == "PNG" and im.mode == "RGB" and im.size == (4, 3)
        px = np.asarray(im)
    np.testing.assert_array_equal(px[0, 0], (255, 0, 188))  # sRGB(0.5) = 0.7354 -> 188
    np.testing.assert_array_equal(px[0, 3], (0, 255, 0))
    np.testing.assert_array_equal(px[2, 0], (255, 0, 0))  # 2 -> 255, -1 -> 0, NaN -> 0
    np.testing.assert_array_equal(px[2, 3], (10, 128, 188))  # 0.0031308 -> 0.04045 -> 10; linear(128/255) -> 128
    np.testing.assert_array_equal(px, img.to_srgb8())
    assert os.listdir(tmp_path) == ["out.png"]  # no temporary files left


def test_failed_save_leaves_no_file(tmp_path, monkeypatch):
    img = _image()
    path = tmp_path / "out.png"

    def broken_save(self, fp, *args, **kwargs):
        with open(fp, "wb") as fh:
            fh.write(b"\x89PNG half")
        raise OSError("disk full")

    monkeypatch.setattr(Image.Image, "save", broken_save)
    with pytest.raises(OSError, match="disk full"):
        img.save(path)
    assert os.listdir(tmp_path) == []
    # an existing file is left untouched by a failed write
    path.write_bytes(b"old")
    with pytest.raises(OSError):
        img.save(path)
    assert path.read_bytes() == b"old" and os.listdir(tmp_path) == ["out.png"]


def test_atomic_write_modes(tmp_path):
    p = tmp_path / "a.txt"
    atomic_write(p, lambda fh: fh.write("hello"), pass_file=True, text=True)
    assert p.read_text() == "hello" and (os.stat(p).st_mode & 0o777) == 0o644

    def fail(fh):
        fh.write(b"partial")
        raise RuntimeError("boom")

    with pytest.raises(RuntimeError):
        atomic_write(p, fail, pass_file=True)
    assert p.read_text() == "hello" and os.listdir(tmp_path) == ["a.txt"]
    with pytest.raises(FileNotFoundError):
        atomic_write(tmp_path / "no_dir" / "x.png", lambda t: None)
    with pytest.raises(KeyboardInterrupt):
        atomic_write(tmp_path / "b.bin", lambda t: (_ for _ in ()).throw(KeyboardInterrupt()))
    assert os.listdir(tmp_path) == ["a.txt"]


def test_error_and_cost_maps(tmp_path):
    img = _image(20, 30)
    for name, call in (
        ("err.png", img.save_error_map),
        ("cost.png", img.save_cost_map),
        ("cost_log.png", lambda p: img.save_cost_map(p, log=True)),
    ):
        path = tmp_path / name
        call(path)
        with Image.open(path) as im:
            assert im.format == "PNG" and im.size[0] > 100 and im.size[1] > 100
            px = np.asarray(im.convert("RGB"))
        assert px.std() > 5  # not a blank canvas
    # degenerate inputs: all-zero errors and all-equal costs still work
    z = RenderImage(
        rgb=np.zeros((4, 4, 3)),
        status=np.full((4, 4), "sky"),
        exit=np.zeros((4, 4, 3)),
        energy_error=np.zeros((4, 4)),
        evaluations=np.full((4, 4), 7),
    )
    z.save_error_map(tmp_path / "z_err.png")
    z.save_cost_map(tmp_path / "z_cost.png")
    assert sorted(os.listdir(tmp_path)) == ["cost.png", "cost_log.png", "err.png", "z_cost.png", "z_err.png"]
