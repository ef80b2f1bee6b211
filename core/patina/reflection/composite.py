"""Compositing objects with their reflections into a matted surface (thesis §5.2).

Each object is a billboard: a vertical plane facing the camera, standing on
the surface where the object's bottom (its contact point) touches it. For
every pixel of the reflection region the viewing ray meets the surface, is
reflected at the incident angle the matte's alpha gives (Eq. 5.16, so waves
bend it) and is traced to the billboard; the point it hits is projected back
into the image, where the (Gaussian-prefiltered) object layer gives its
colour, and Eq. 5.15 blends it with the transmission colour.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..specs.reflection import COMPOSITE
from ..validate import as_image, as_mask, check_number, check_parameters
from .camera import fresnel_angle

__all__ = ["ReflectionObject", "composite_objects"]

#: Default sigma (pixels) of the Gaussian prefilter on reflected object colours (§5.2).
BLUR = COMPOSITE["blur"].default
# Largest wave tilt taken from alpha (Eq. 5.16 is ill-conditioned where alpha nears alpha_0).
MAX_TILT = np.radians(10.0)


@dataclass(frozen=True)
class ReflectionObject:
    """An object to composite: an RGBA layer and where it stands.

    Attributes
    ----------
    layer : (h, w, 4) array_like
        The object on transparency. A layer of the image's size stands where
        it is drawn; a smaller cut-out needs ``at``.
    at : (x, y), optional
        Pixel where the object's contact point goes. A layer of the image's
        size moved this way is scaled with depth (nearer is larger).
    height : float
        How far above the surface the contact point floats, in pixels of the
        image below it (the thesis's height adjustment, Fig. 5.7).
    contact : (h, w) array_like, optional
        A stroke over the part of the object that touches the surface; its
        lowest opaque row inside the stroke is the contact (Fig. 5.6). By
        default the object's lowest opaque row.
    """

    layer: np.ndarray
    at: tuple[float, float] | None = None
    height: float = COMPOSITE["height"].default
    contact: np.ndarray | None = None


@dataclass(frozen=True)
class _Placed:
    layer: np.ndarray  # the object's bounding box of an image-size RGBA layer, straight alpha
    box: tuple[int, int, int, int]  # its rows y0:y1 and columns x0:x1 in the image
    ground: np.ndarray  # world point of the surface under the contact point
    depth: float


def contact_point(alpha: np.ndarray, contact: np.ndarray | None, name: str
                  ) -> tuple[float, float]:
    """The lowest opaque row of the object (inside the contact stroke) and its mean column."""
    opaque = alpha > 0.5
    if contact is not None:
        opaque = opaque & (contact > 0.5)
    rows = np.flatnonzero(opaque.any(axis=1))
    if rows.size == 0:
        what = "a contact stroke over the object's opaque bottom" if contact is not None \
            else "an object with opaque pixels (alpha > 0.5)"
        raise InputError(f"{name}.contact" if contact is not None else name, what,
                         "no opaque pixel" + (" under the stroke" if contact is not None else ""))
    bottom = rows[-1]
    return float(np.flatnonzero(opaque[bottom]).mean()), float(bottom)


def _ground(camera, x: float, y: float, name: str) -> np.ndarray:
    point = camera.ground(np.array(y), np.array(x))
    if not np.all(np.isfinite(point)):
        raise InputError(name, "a contact point below the horizon "
                         f"(row > {camera.horizon_row:.0f})", f"row {y:.0f}")
    return point


def _box(alpha: np.ndarray) -> tuple[int, int, int, int] | None:
    """Rows y0:y1 and columns x0:x1 of the pixels with alpha > 0; None if there are none."""
    present = alpha > 0
    rows = np.flatnonzero(present.any(axis=1))
    if rows.size == 0:
        return None
    cols = np.flatnonzero(present.any(axis=0))
    return int(rows[0]), int(rows[-1]) + 1, int(cols[0]), int(cols[-1]) + 1


def place(item: ReflectionObject | np.ndarray, camera, shape: tuple[int, int], index: int
          ) -> _Placed:
    """The object's box in the image, its pixels and the surface point it stands on."""
    import cv2

    name = f"objects[{index}]"
    if not isinstance(item, ReflectionObject):
        item = ReflectionObject(item)
    raw = np.asarray(item.layer)
    if raw.ndim != 3 or raw.shape[2] != 4:
        raise InputError(name, "an RGBA layer (the object on transparency)", item.layer)
    box = _box(raw[:, :, 3])
    if box is None:
        raise InputError(name, "an object with opaque pixels", "a transparent layer")
    y0, y1, x0, x1 = box
    # Only the object's box is validated and carried: re-compositing stays cheap.
    layer = as_image(raw[y0:y1, x0:x1], name, channels=(4,))
    contact = None
    if item.contact is not None:
        contact = as_mask(item.contact, f"{name}.contact", shape=raw.shape[:2])[y0:y1, x0:x1]
    spec = COMPOSITE["height"]
    height = check_number(item.height, f"{name}.height", spec.low, spec.high)
    cx, cy = contact_point(layer[:, :, 3], contact, name)
    cx, cy = cx + x0, cy + y0
    h, w = shape
    full = raw.shape[:2] == (h, w)
    if item.at is None and not full:
        raise InputError(f"{name}.at", f"where to stand a {raw.shape[1]} x {raw.shape[0]} "
                         f"cut-out in the {w} x {h} image", None)
    if item.at is not None:
        ax, ay = (float(v) for v in item.at)
        if not (0 <= ax < w and 0 <= ay < h):
            raise InputError(f"{name}.at", f"a pixel inside the {w} x {h} image", item.at)
        scale = 1.0
        if full:
            # Perspective: size falls as 1 / depth along the camera's horizontal gaze.
            before = _ground(camera, cx, cy + height, name)[1]
            scale = before / _ground(camera, ax, ay + height, name)[1]
        # The box's corners land at ax + scale (x - cx), ay + scale (y - cy).
        bx0 = max(int(np.floor(ax + scale * (x0 - cx))) - 1, 0)
        bx1 = min(int(np.ceil(ax + scale * (x1 - cx))) + 1, w)
        by0 = max(int(np.floor(ay + scale * (y0 - cy))) - 1, 0)
        by1 = min(int(np.ceil(ay + scale * (y1 - cy))) + 1, h)
        if bx1 <= bx0 or by1 <= by0:
            raise InputError(f"{name}.at", "a place where the object stays inside the image",
                             item.at)
        matrix = np.array([[scale, 0.0, ax + scale * (x0 - cx) - bx0],
                           [0.0, scale, ay + scale * (y0 - cy) - by0]])
        layer = cv2.warpAffine(layer, matrix, (bx1 - bx0, by1 - by0), flags=cv2.INTER_LINEAR,
                               borderMode=cv2.BORDER_CONSTANT, borderValue=(0, 0, 0, 0))
        layer = np.clip(layer, 0.0, 1.0)
        box, (cx, cy) = (by0, by1, bx0, bx1), (ax, ay)
    else:
        box = (y0, y1, x0, x1)
    ground = _ground(camera, cx, cy + height, name)
    return _Placed(layer, box, ground, float(ground[1]))


class RayCache:
    """The reflected rays of a matte's region, computed once for many composites.

    Reflection keeps a ray's horizontal direction, so a reflected ray can only
    hit a billboard whose azimuth range (seen from the camera) contains its
    own: the rays are kept sorted by azimuth and each object reads the slice
    its range selects.
    """

    def __init__(self, matte) -> None:
        camera = matte.camera
        rows, cols = np.nonzero(matte.region)
        rays = camera.rays(rows, cols)
        ground = camera.ground(rows, cols)
        theta_geom = np.arccos(np.clip(-rays[:, 2], -1.0, 1.0))
        _, y = camera.centred(rows.astype(float), cols.astype(float))
        # Eq. 5.16 gives the angle alpha implies; against Eq. 5.7's smooth angle it is the wave
        # tilt, added to the pinhole's exact angle (Eq. 5.7 ignores the column).
        tilt = fresnel_angle(matte.alpha[rows, cols], matte.alpha0) \
            - np.clip(camera.incident_angle(y), 0.0, 0.5 * np.pi)
        theta = np.clip(theta_geom + np.clip(tilt, -MAX_TILT, MAX_TILT), 0.0, 0.5 * np.pi)
        horizontal = rays[:, :2] / np.maximum(np.linalg.norm(rays[:, :2], axis=1,
                                                             keepdims=True), 1e-12)
        azimuth = np.arctan2(rays[:, 0], rays[:, 1])
        keep = np.flatnonzero(np.isfinite(ground).all(axis=1))
        order = keep[np.argsort(azimuth[keep], kind="stable")]
        self.azimuth = azimuth[order]
        self.rows, self.cols = rows[order], cols[order]
        f32 = np.float32
        self.px, self.py = ground[order, 0].astype(f32), ground[order, 1].astype(f32)
        sin = np.sin(theta[order])
        self.dx = (horizontal[order, 0] * sin).astype(f32)
        self.dy = (horizontal[order, 1] * sin).astype(f32)
        self.dz = np.cos(theta[order]).astype(f32)
        self.alpha = matte.alpha[self.rows, self.cols].astype(f32)

    def span(self, camera, box: tuple[int, int, int, int]) -> slice:
        """The rays whose azimuth lies within that of the image box's pixels."""
        y0, y1, x0, x1 = box
        corners = camera.rays(np.array([y0, y0, y1, y1], float) - 0.5,
                              np.array([x0, x1, x0, x1], float) - 0.5)
        az = np.arctan2(corners[:, 0], corners[:, 1])
        lo, hi = np.searchsorted(self.azimuth, [az.min(), az.max()])
        return slice(int(lo), int(hi))


def _fetch(layer: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Bilinear samples of ``layer`` at (x, y), transparent outside; (N, C)."""
    import cv2

    n = len(x)
    side = 1024  # cv2.remap takes maps shorter than 32767 pixels a side
    rows = max(1, -(-n // side))
    maps = np.full((2, rows * side), -1.0, np.float32)
    maps[0, :n], maps[1, :n] = x, y
    out = cv2.remap(layer, maps[0].reshape(rows, side), maps[1].reshape(rows, side),
                    cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=(0, 0, 0, 0))
    return out.reshape(rows * side, -1)[:n]


def _reflect_one(out: np.ndarray, cache: RayCache, camera, obj: _Placed,
                 transmission: np.ndarray, blur: float) -> None:
    """Blend one billboard's reflection into ``out`` (H, W, 3) in place (Eq. 5.15)."""
    import cv2

    pad = int(np.ceil(3 * blur)) + 1
    y0, y1, x0, x1 = obj.box
    premult = np.concatenate([obj.layer[:, :, :3] * obj.layer[:, :, 3:], obj.layer[:, :, 3:]],
                             axis=2)
    premult = cv2.copyMakeBorder(premult, pad, pad, pad, pad, cv2.BORDER_CONSTANT,
                                 value=(0, 0, 0, 0))
    if blur > 0:  # §5.2: the prefilter against aliasing at silhouettes
        premult = cv2.GaussianBlur(premult, (0, 0), blur)
    y0, x0 = y0 - pad, x0 - pad
    rays = cache.span(camera, (y0, y1 + pad, x0, x1 + pad))
    if rays.stop <= rays.start:
        return
    # The billboard: the vertical plane through the contact point, facing the camera.
    nx, ny = -obj.ground[0], -obj.ground[1]
    norm = np.hypot(nx, ny)
    nx, ny = np.float32(nx / norm), np.float32(ny / norm)
    px, py = cache.px[rays], cache.py[rays]
    dx, dy, dz = cache.dx[rays], cache.dy[rays], cache.dz[rays]
    denom = nx * dx + ny * dy
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (np.float32(nx * obj.ground[0] + ny * obj.ground[1]) - nx * px - ny * py) / denom
    t = np.where(np.isfinite(t) & (t > 0), t, np.float32(-1.0))
    qx, qy, qz = px + t * dx, py + t * dy, t * dz  # qz < 0: no hit (or under the surface)
    # Project the hit points (camera at height 1, see Camera.project).
    _, up, forward = (a.astype(np.float32) for a in camera.axes)
    vz = qz - np.float32(1.0)
    depth = qy * forward[1] + vz * forward[2]
    f = np.float32(camera.focal)
    with np.errstate(divide="ignore", invalid="ignore"):
        col = f * qx / depth + np.float32(0.5 * camera.width - 0.5)
        row = np.float32(0.5 * camera.height - 0.5) - f * (qy * up[1] + vz * up[2]) / depth
    ok = (qz >= 0) & (depth > 0)
    col = np.where(ok, col - x0, -10.0)
    row = np.where(ok, row - y0, -10.0)
    sample = _fetch(premult, col, row)
    hit = np.flatnonzero(sample[:, 3] > 0)
    if hit.size == 0:
        return
    sample = sample[hit]
    a_obj = sample[:, 3:4]
    index = rays.start + hit
    r, c = cache.rows[index], cache.cols[index]
    alpha = cache.alpha[index, None]
    current = out[r, c]
    # Eq. 5.15 with R_new = the object's colour where it covers, the old R elsewhere:
    # I_new = (1 - a) I + a (alpha C + (1 - alpha) T), which leaves I as it is where a = 0.
    out[r, c] = current + alpha * sample[:, :3] + a_obj * ((1.0 - alpha) * transmission - current)


def composite_objects(matte, image: np.ndarray, objects, *, blur: float = BLUR) -> np.ndarray:
    """Composite objects and their reflections into ``image`` (see ReflectionMatte.composite)."""
    from ..validate import join_alpha, split_alpha

    picture = as_image(image, "image", channels=(3, 4))
    if picture.shape[:2] != matte.alpha.shape:
        raise InputError("image", f"an image of the matte's size {matte.alpha.shape[1]} x "
                         f"{matte.alpha.shape[0]}", image)
    if isinstance(objects, (ReflectionObject, np.ndarray)):
        objects = [objects]
    # An anti-aliasing prefilter (§5.2) is a few pixels; one of an eighth of the image blurs
    # the object away, and a huge sigma would ask OpenCV for gigabytes: bound it there.
    blur = check_parameters(COMPOSITE, {"blur": blur})["blur"]
    blur = check_number(blur, "blur", 0, max(picture.shape[:2]) / 8)
    colour, alpha = split_alpha(picture)
    camera = matte.camera
    placed = sorted((place(o, camera, colour.shape[:2], i) for i, o in enumerate(objects)),
                    key=lambda p: -p.depth)
    out = np.array(colour, dtype=np.float32)
    cache = matte.rays()
    transmission = np.asarray(matte.transmission, np.float32)
    for obj in placed:  # far to near: nearer billboards hide farther ones, also in reflection
        _reflect_one(out, cache, camera, obj, transmission, float(blur))
    for obj in placed:
        y0, y1, x0, x1 = obj.box
        a = obj.layer[:, :, 3:]
        out[y0:y1, x0:x1] = out[y0:y1, x0:x1] * (1.0 - a) + obj.layer[:, :, :3] * a
    np.clip(out, 0.0, 1.0, out=out)
    return join_alpha(out, alpha)
