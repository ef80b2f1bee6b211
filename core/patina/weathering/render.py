"""Degree evolution and the de/weathered image (§4.1, Eqs. 4.4-4.5, §4.3, §4.4).

The degree of a pixel moves by the weathering factor K_w (1 in the brush, 0
outside, or a Gaussian fall-off, §4.4) and the amount of time, faster where
the surroundings are already weathered (deweathered, for deweathering); the
pixel then takes the reflectance of its new degree from the appearance map
and its shading from Eq. 4.4 or 4.5. One compiled loop turns the result back
into sRGB for just the pixels asked for, so a brush dab costs only its box.
"""

from __future__ import annotations

import cv2
import numpy as np
from numba import njit

__all__ = ["blur", "brush_dab", "evolve", "growth_rate", "render_box"]

# scikit-image's CIE XYZ (D65, 2 degrees) -> linear sRGB, the inverse of its xyz_from_rgb.
_XYZ_FROM_RGB = np.array([[0.412453, 0.357580, 0.180423],
                          [0.212671, 0.715160, 0.072169],
                          [0.019334, 0.119193, 0.950227]])
RGB_FROM_XYZ = np.linalg.inv(_XYZ_FROM_RGB).astype(np.float64)
WHITE = np.array([0.95047, 1.0, 1.08883])
RATE_LOW, RATE_HIGH = 0.2, 2.0  # weathering speed far from and next to weathered pixels
# Two materials (issue 21): the speed next to the weathered material; the front's steepness
# is n = 6 (the progress p becomes p^6 / (p^6 + (1 - p)^6)).
FRONT_RATE_HIGH = 20.0


def blur(image: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian blur of a wide ``sigma``, computed at a resolution of sigma / 4 per pixel."""
    height, width = image.shape
    factor = max(1.0, sigma / 4.0)
    small = (max(1, round(width / factor)), max(1, round(height / factor)))
    reduced = cv2.resize(image, small, interpolation=cv2.INTER_AREA)
    blurred = cv2.GaussianBlur(reduced, (0, 0), sigma / factor, borderType=cv2.BORDER_REFLECT)
    return cv2.resize(blurred, (width, height), interpolation=cv2.INTER_LINEAR)


def growth_rate(degree: np.ndarray, region: np.ndarray, spread: float, *,
                high: float = RATE_HIGH) -> np.ndarray:
    """Speed of weathering per pixel, in [0.2, high]: faster where the surroundings are weathered.

    ``0.2 + (high - 0.2) * m / max(m)`` with ``m`` the local mean degree, so
    weathering spreads from what is already weathered (rust and moss grow in
    patches) while clean areas still follow slowly.

    The local mean is a Gaussian of ``spread`` pixels, normalised over the
    region (pixels outside it do not count). For deweathering pass
    ``1 - degree``.
    """
    inside = region.astype(np.float32)
    mean = blur(np.where(region, degree, 0).astype(np.float32), spread) / \
        np.maximum(blur(inside, spread), 1e-6)
    top = float(mean[region].max()) if region.any() else 0.0
    rate = RATE_LOW + (high - RATE_LOW) * (mean / top if top > 0 else 0.0 * mean)
    return rate.astype(np.float32)


def evolve(degree: np.ndarray, rate: np.ndarray, factor: np.ndarray | float, amount: float,
           weathering: bool, *, front: bool = False) -> np.ndarray:
    """New degrees after ``amount`` of weathering time with factor K_w (§4.1, §4.4).

    Weathering: d' = d + (1 - d) p with the progress p = K_w amount^(1 / rate);
    deweathering moves d towards 0 the same way. The power keeps ``amount = 0``
    the identity and ``amount = 1`` with K_w = 1 full weathering (deweathering)
    at any rate.

    ``front``: for a surface of two materials (issue 21) the progress becomes
    p^6 / (p^6 + (1 - p)^6), the same at 0, 1/2 and 1:
    one material advances into the other as a front a few pixels wide, as
    the photo's own boundary is, instead of every clean pixel turning part-way
    (a wide ring of blended colour, and a tint over the whole region).
    """
    step = np.power(np.float32(amount), 1.0 / rate) * factor
    if front:  # n = 6 as products: a pow per pixel would double a new amount's time
        ahead, behind = step * step, (1.0 - step) * (1.0 - step)
        ahead, behind = ahead * ahead * ahead, behind * behind * behind
        step = ahead / np.maximum(ahead + behind, 1e-30)
    if weathering:
        out = degree + (1.0 - degree) * step
    else:
        out = degree - degree * step
    return np.clip(out, 0.0, 1.0).astype(np.float32)


def brush_dab(shape: tuple[int, int], x: float, y: float, radius: float, falloff: str
              ) -> tuple[tuple[int, int, int, int], np.ndarray]:
    """K_w of one round dab: its box (y0, y1, x0, x1) in ``shape`` and the factor inside it.

    ``falloff='gaussian'``: exp(-r^2 / (2 (radius/2)^2)) inside the radius;
    ``'constant'``: 1 inside the radius (§4.4).
    """
    height, width = shape
    y0, y1 = max(0, int(np.floor(y - radius))), min(height, int(np.ceil(y + radius)) + 1)
    x0, x1 = max(0, int(np.floor(x - radius))), min(width, int(np.ceil(x + radius)) + 1)
    y1, x1 = max(y0, y1), max(x0, x1)  # a dab off the window: an empty box
    yy, xx = np.mgrid[y0:y1, x0:x1]
    r2 = ((xx - x) ** 2 + (yy - y) ** 2).astype(np.float32)
    inside = r2 <= radius * radius
    if falloff == "gaussian":
        sigma = radius / 2.0
        factor = np.exp(-r2 / (2.0 * sigma * sigma)) * inside
    else:
        factor = inside.astype(np.float32)
    return (y0, y1, x0, x1), factor.astype(np.float32)


@njit(cache=True, nogil=True, inline="always")
def _lookup(table, degree, channel):  # pragma: no cover - compiled
    """Linear interpolation of an appearance map between bin centres (np.interp's rule)."""
    bins = table.shape[0]
    pos = degree * bins - 0.5
    if pos <= 0.0:
        return table[0, channel]
    if pos >= bins - 1:
        return table[bins - 1, channel]
    i = int(pos)
    t = pos - i
    return table[i, channel] * (1.0 - t) + table[i + 1, channel] * t


@njit(cache=True, nogil=True, inline="always")
def _finv(f):  # pragma: no cover - compiled
    return f * f * f if f > 0.2068966 else (f - 16.0 / 116.0) / 7.787


def _srgb_encode(linear: np.ndarray) -> np.ndarray:
    return np.where(linear > 0.0031308, 1.055 * np.power(linear, 1 / 2.4) - 0.055,
                    12.92 * linear)


# sRGB encoding tabulated on a square-root grid (dense near black, where the curve is
# steep): linear interpolation in it is within 2e-6 of the formula, and avoids a pow
# per channel in the loop that re-renders a megapixel per edit.
GAMMA_SIZE = 4096
GAMMA_TABLE = _srgb_encode(np.linspace(0.0, 1.0, GAMMA_SIZE + 1) ** 2)


@njit(cache=True, nogil=True, inline="always")
def _gamma(c, table):  # pragma: no cover - compiled
    if c >= 1.0:
        return 1.0
    pos = np.sqrt(c) * (table.shape[0] - 1)
    i = int(pos)
    t = pos - i
    return table[i] * (1.0 - t) + table[i + 1] * t


@njit(cache=True, nogil=True)
def lab_to_srgb(lab_l, lab_a, lab_b, rgb_from_xyz, white, table):  # pragma: no cover
    """One L*a*b* colour to sRGB, as scikit-image's lab2rgb computes it (clipped)."""
    fy = (lab_l + 16.0) / 116.0
    fx = lab_a / 500.0 + fy
    fz = max(0.0, fy - lab_b / 200.0)
    x = _finv(fx) * white[0]
    y = _finv(fy) * white[1]
    z = _finv(fz) * white[2]
    r = rgb_from_xyz[0, 0] * x + rgb_from_xyz[0, 1] * y + rgb_from_xyz[0, 2] * z
    g = rgb_from_xyz[1, 0] * x + rgb_from_xyz[1, 1] * y + rgb_from_xyz[1, 2] * z
    b = rgb_from_xyz[2, 0] * x + rgb_from_xyz[2, 1] * y + rgb_from_xyz[2, 2] * z
    return _gamma(max(r, 0.0), table), _gamma(max(g, 0.0), table), _gamma(max(b, 0.0), table)


@njit(cache=True, nogil=True)
def _render(rgb, lab, weight, d0, d1, shading, coarse, fine_w, fine_dw, chroma, chroma_w,
            chroma_dw, own_d0, new, transfer, details, blend, threshold, y0, y1, x0, x1,
            rgb_from_xyz,
            white, table, out, detail_state):  # pragma: no cover - compiled
    for y in range(y0, y1):
        for x in range(x0, x1):
            w = weight[y, x]
            if w <= 0.0:
                continue
            before = d0[y, x]
            after = d1[y, x]
            delta = after - before
            if delta == 0.0:  # identity, also in transfer (mix = 0)
                detail_state[y, x] = 0
                for c in range(3):
                    out[y, x, c] = rgb[y, x, c]
                continue
            s = shading[y, x]
            state = 0
            ra = chroma[y, x, 0]
            rb = chroma[y, x, 1]
            relief = 0.0
            look = after  # the degree whose appearance W the pixel takes
            if details and blend:
                # Two materials: the way travelled towards the clean material brings its
                # fine shading and chroma in proportion (Eq. 4.5 at full travel), so the
                # boundary's blended pixels leave no outline of the patch behind.
                if delta > 0.0:
                    # Weathering keeps Eq. 4.4's switch, on the way travelled: a part-way
                    # pixel with part of the rust's relief on white reads as a speckle.
                    # S'_f takes the place of the pixel's own fine shading (S_c + S'_f,
                    # as Eq. 4.5 does): added to it, the pits of a boundary pixel that is
                    # part rust already were doubled into black. The rust's relief is
                    # S'_f times the rust's W_l (Eq. 4.1), added in L* as it is, not
                    # scaled by a front pixel's lighter W_l(d'), which lit its pits and
                    # bumps into white speckles on white siding. A switched pixel is
                    # the rust, W(1) with the rust's relief and chroma residuals (those
                    # are relative to W(1)): on W(d')'s weaker chroma at the front's
                    # edge, the dark pits' residuals were blue-black dots.
                    m = 1.0 if delta / max(1.0 - before, 1e-6) >= threshold else 0.0
                    s = shading[y, x] + m * (coarse[y, x] - shading[y, x])
                    relief = m * fine_w[y, x] * _lookup(new, 1.0, 0)
                    look = after + m * (1.0 - after)
                    ta = chroma_w[y, x, 0]
                    tb = chroma_w[y, x, 1]
                else:
                    m = -delta / max(before, 1e-6)
                    s = shading[y, x] + m * (coarse[y, x] + fine_dw[y, x] - shading[y, x])
                    ta = chroma_dw[y, x, 0]
                    tb = chroma_dw[y, x, 1]
                ra += m * (ta - ra)
                rb += m * (tb - rb)
                if m >= threshold:
                    state = 1 if delta > 0.0 else -1
            elif details and delta >= threshold:  # Eq. 4.4
                s = shading[y, x] + fine_w[y, x]
                state = 1
                ra = chroma_w[y, x, 0]
                rb = chroma_w[y, x, 1]
            elif details and -delta >= threshold:  # Eq. 4.5, with d - d' >= t
                s = coarse[y, x] + fine_dw[y, x]
                state = -1
                ra = chroma_dw[y, x, 0]
                rb = chroma_dw[y, x, 1]
            detail_state[y, x] = state
            if transfer:
                # The source's appearance replaces the target's in proportion to the
                # way travelled towards full weathering (§4.3).
                mix = min(1.0, max(0.0, delta / max(1.0 - before, 1e-6)))
                refl = (1.0 - mix) * own_d0[y, x, 0] + mix * _lookup(new, after, 0)
                a = (1.0 - mix) * lab[y, x, 1] + mix * _lookup(new, after, 1)
                b = (1.0 - mix) * lab[y, x, 2] + mix * _lookup(new, after, 2)
            else:
                refl = _lookup(new, look, 0)
                a = _lookup(new, look, 1) + ra
                b = _lookup(new, look, 2) + rb
            lum = min(100.0, max(0.0, refl * s + relief))  # Eq. 4.1: I_l = W_l * S
            r, g, bl = lab_to_srgb(lum, a, b, rgb_from_xyz, white, table)
            out[y, x, 0] = rgb[y, x, 0] + w * (r - rgb[y, x, 0])
            out[y, x, 1] = rgb[y, x, 1] + w * (g - rgb[y, x, 1])
            out[y, x, 2] = rgb[y, x, 2] + w * (bl - rgb[y, x, 2])


def render_box(state, box: tuple[int, int, int, int], out: np.ndarray,
               detail_state: np.ndarray) -> None:
    """Render the pixels of ``box`` (window coordinates) of a session ``state`` into ``out``."""
    y0, y1, x0, x1 = box
    _render(state.rgb, state.lab, state.weight, state.d0, state.degree, state.shading,
            state.coarse, state.fine_weather, state.fine_deweather, state.chroma,
            state.chroma_weather, state.chroma_deweather, state.own_at_start,
            state.new_table, state.transfer, state.details, state.blend,
            np.float32(state.threshold),
            y0, y1, x0, x1, RGB_FROM_XYZ, WHITE, GAMMA_TABLE, out, detail_state)
