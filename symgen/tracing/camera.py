"""Pinhole camera: one primary ray direction per pixel (or per sub-pixel sample).

Conventions
-----------
* ``forward = normalize(look_at - position)``, ``right = normalize(forward x up)``,
  ``true_up = right x forward``.  For a camera looking along +x with ``up = +z`` the
  right-hand side of the image is -y, i.e. the picture is not mirrored.
* Rectilinear (pinhole) projection onto the plane at unit distance in front of the
  camera.  ``fov_deg`` is the *horizontal* field of view measured between the outer
  edges of the left-most and right-most pixels, so the image plane spans
  ``[-tan(fov/2), tan(fov/2)]`` horizontally; pixels are square with side
  ``p = 2 tan(fov/2) / width``.
* Continuous pixel coordinates ``(px, py)`` start at the top-left corner of the image
  (``px`` to the right, ``py`` downwards, in pixel units); the centre of pixel
  ``(row, col)`` is ``(col + 1/2, row + 1/2)``.  The image-plane point is
  ``x = (px - width/2) p`` along ``right`` and ``y = (height/2 - py) p`` along
  ``true_up``: row 0 is the top of the image and ``up`` points to it.
* Consequently the angle between the centre directions of the left-most and
  right-most pixels of a row through the optical axis is
  ``2 atan(tan(fov/2) (width-1)/width)`` (not ``fov (width-1)/width``: a pinhole
  camera is not equiangular).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from symgen.errors import InputError

__all__ = ["Camera", "average_samples", "MAX_IMAGE_SIZE"]

MAX_IMAGE_SIZE = 16384
_PARALLEL_TOL = 1e-9  # |sin(angle)| between up and the view direction below this is "parallel"


def _vector3(name: str, value) -> tuple[float, float, float]:
    if isinstance(value, (str, bytes)):
        raise InputError(f"Camera.{name} must be a 3-vector of finite numbers, got {value!r}")
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(f"Camera.{name} must be a 3-vector of finite numbers, got {value!r}") from exc
    if arr.shape != (3,):
        raise InputError(f"Camera.{name} must be a 3-vector (shape (3,)), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"Camera.{name} must be finite, got {tuple(arr.tolist())}")
    return (float(arr[0]), float(arr[1]), float(arr[2]))


def _size(name: str, value) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise InputError(f"Camera.{name} must be a positive int, got {value!r}")
    value = int(value)
    if not 0 < value <= MAX_IMAGE_SIZE:
        raise InputError(f"Camera.{name} must be in 1..{MAX_IMAGE_SIZE}, got {value}")
    return value


def _supersample(value) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or int(value) < 1:
        raise InputError(f"supersample must be a positive int, got {value!r}")
    value = int(value)
    if value > 64:
        raise InputError(f"supersample must be <= 64, got {value}")
    return value


@dataclass(frozen=True)
class Camera:
    """Pinhole camera.  ``Camera(position, look_at, up=(0,0,1), fov_deg=60, width=400, height=400)``.

    Vectors are stored as tuples of floats; the dataclass is frozen and hashable.
    """

    position: tuple = field()
    look_at: tuple = field()
    up: tuple = (0.0, 0.0, 1.0)
    fov_deg: float = 60.0
    width: int = 400
    height: int = 400

    def __post_init__(self):
        pos = _vector3("position", self.position)
        look = _vector3("look_at", self.look_at)
        up = _vector3("up", self.up)
        with np.errstate(over="ignore", invalid="ignore"):
            view = np.subtract(look, pos)
            view_norm = float(np.linalg.norm(view))
        if not np.all(np.isfinite(view)) or not math.isfinite(view_norm):
            raise InputError("Camera.look_at - Camera.position overflows; use smaller coordinates")
        if view_norm == 0.0:
            raise InputError(f"Camera.look_at must differ from Camera.position (both are {pos})")
        up_norm = float(np.linalg.norm(up))
        if up_norm == 0.0:
            raise InputError("Camera.up must be a non-zero vector")
        sin_angle = float(np.linalg.norm(np.cross(view / view_norm, np.asarray(up) / up_norm)))
        if not sin_angle > _PARALLEL_TOL:
            raise InputError(
                f"Camera.up {up} is parallel to the view direction {tuple((view / view_norm).tolist())}; "
                "choose an up vector that is not"
            )

        fov = self.fov_deg
        if isinstance(fov, bool) or not isinstance(fov, numbers.Real):
            raise InputError(f"Camera.fov_deg must be a number, got {fov!r}")
        fov = float(fov)
        if not (math.isfinite(fov) and 0.0 < fov < 180.0):
            raise InputError(f"Camera.fov_deg must satisfy 0 < fov_deg < 180, got {fov}")

        width = _size("width", self.width)
        height = _size("height", self.height)

        object.__setattr__(self, "position", pos)
        object.__setattr__(self, "look_at", look)
        object.__setattr__(self, "up", up)
        object.__setattr__(self, "fov_deg", fov)
        object.__setattr__(self, "width", width)
        object.__setattr__(self, "height", height)

    # -- geometry -----------------------------------------------------------------
    @property
    def basis(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(forward, right, true_up)``, orthonormal; ``(right, true_up, -forward)`` is right-handed."""
        f = np.subtract(self.look_at, self.position)
        f = f / np.linalg.norm(f)
        r = np.cross(f, np.asarray(self.up, dtype=np.float64))
        r = r / np.linalg.norm(r)
        u = np.cross(r, f)
        u = u / np.linalg.norm(u)
        return f, r, u

    @property
    def forward(self) -> np.ndarray:
        return self.basis[0]

    @property
    def pixel_size(self) -> float:
        """Side of a pixel on the image plane at unit distance."""
        return 2.0 * math.tan(math.radians(self.fov_deg) / 2.0) / self.width

    @property
    def vertical_fov_deg(self) -> float:
        """Vertical field of view between the outer pixel edges."""
        return math.degrees(2.0 * math.atan(math.tan(math.radians(self.fov_deg) / 2.0) * self.height / self.width))

    @property
    def shape(self) -> tuple[int, int]:
        return (self.height, self.width)

    def _plane_to_world(self, px: np.ndarray, py: np.ndarray) -> np.ndarray:
        """Unit directions for continuous pixel coordinates (broadcast), shape (..., 3)."""
        f, r, u = self.basis
        p = self.pixel_size
        x = (np.asarray(px, dtype=np.float64) - self.width / 2.0) * p
        y = (self.height / 2.0 - np.asarray(py, dtype=np.float64)) * p
        d = f + x[..., None] * r + y[..., None] * u
        return d / np.linalg.norm(d, axis=-1, keepdims=True)

    def _row_indices(self, rows) -> np.ndarray:
        if rows is None:
            return np.arange(self.height)
        if isinstance(rows, slice):
            return np.arange(self.height)[rows]
        if isinstance(rows, numbers.Integral) and not isinstance(rows, bool):
            rows = [rows]
        try:
            idx = np.asarray(list(rows) if not isinstance(rows, np.ndarray) else rows)
        except TypeError as exc:
            raise InputError(f"rows must be None, a slice, a range or a sequence of ints, got {rows!r}") from exc
        if idx.size == 0:
            return np.zeros(0, dtype=np.int64)
        if idx.ndim != 1 or not np.issubdtype(idx.dtype, np.integer):
            raise InputError(f"rows must be a 1-D sequence of ints, got {rows!r}")
        if idx.min() < 0 or idx.max() >= self.height:
            raise InputError(f"rows must lie in 0..{self.height - 1}, got {idx.min()}..{idx.max()}")
        return idx.astype(np.int64)

    def directions(self, supersample: int = 1, rows: slice | range | Iterable[int] | None = None) -> np.ndarray:
        """Unit ray directions, shape ``(len(rows) * width * supersample**2, 3)``, float64.

        Order: pixel rows (top first, in the order given by ``rows``), then columns left
        to right, then the ``s x s`` sub-samples of that pixel (contiguous; sub-rows top
        first, then sub-columns).  Sub-samples sit on the regular grid
        ``((i + 1/2)/s, (j + 1/2)/s)`` inside the pixel, so ``s = 1`` gives pixel centres.
        """
        s = _supersample(supersample)
        ridx = self._row_indices(rows)
        sub = (np.arange(s, dtype=np.float64) + 0.5) / s
        cols = np.arange(self.width, dtype=np.float64)
        py = ridx.astype(np.float64)[:, None, None, None] + sub[None, None, :, None]
        px = cols[None, :, None, None] + sub[None, None, None, :]
        py, px = np.broadcast_arrays(py, px)  # (R, W, s, s)
        return np.ascontiguousarray(self._plane_to_world(px, py).reshape(-1, 3))

    def origins(self, n: int) -> np.ndarray:
        """``(n, 3)`` float64 copies of the camera position."""
        if isinstance(n, bool) or not isinstance(n, numbers.Integral) or int(n) < 0:
            raise InputError(f"n must be a non-negative int, got {n!r}")
        return np.tile(np.asarray(self.position, dtype=np.float64), (int(n), 1))

    def pixel_direction(self, row: int, col: int) -> np.ndarray:
        """Unit direction (3,) through the centre of pixel ``(row, col)``."""
        for name, v, n in (("row", row, self.height), ("col", col, self.width)):
            if isinstance(v, bool) or not isinstance(v, numbers.Integral) or not 0 <= int(v) < n:
                raise InputError(f"{name} must be an int in 0..{n - 1}, got {v!r}")
        return self._plane_to_world(np.array([int(col) + 0.5]), np.array([int(row) + 0.5]))[0]


def average_samples(values, supersample: int) -> np.ndarray:
    """Mean over each pixel's ``supersample**2`` contiguous samples.

    ``values`` has shape ``(N * s * s, k)`` (or ``(N * s * s,)``); the result has shape
    ``(N, k)`` (or ``(N,)``), float64.
    """
    s = _supersample(supersample)
    arr = np.asarray(values)
    if arr.ndim not in (1, 2):
        raise InputError(f"values must have shape (N*s*s,) or (N*s*s, k), got {arr.shape}")
    m = s * s
    if arr.shape[0] % m:
        raise InputError(f"number of samples {arr.shape[0]} is not a multiple of supersample**2 = {m}")
    arr = arr.astype(np.float64, copy=False)
    return arr.reshape((arr.shape[0] // m, m) + arr.shape[1:]).mean(axis=1)
