"""The angle-weighted bilateral filter for reflections on wavy surfaces (thesis §5.1.4).

A bilateral filter whose range weight compares the *directions* of
``I - T`` at two pixels (Eqs. 5.12-5.14). On a wavy surface ``I - T =
alpha (R - T)`` changes length with the waves but keeps the direction of the
true reflection ``R - T``, so the filter smooths the wave residuals left in
``R`` by a smooth alpha and keeps the reflection's own edges.
"""

from __future__ import annotations

import numpy as np

from ..specs.reflection import SPEC

__all__ = ["angle_bilateral", "wave_kernel_size"]

# exp(-beta^2 / sigma) (Eq. 5.13) as a table over the cosine of beta: arccos and exp per
# pixel pair would dominate the cost; below _COS_MIN the weight is under 1e-9.
_LUT_SIZE = 8192


def _weight_table(sigma: float) -> tuple[np.ndarray, float]:
    beta_max = np.sqrt(sigma * np.log(1e9))
    cos_min = float(np.cos(min(beta_max, np.pi)))
    cosines = np.linspace(cos_min, 1.0, _LUT_SIZE)
    table = np.exp(-np.arccos(np.clip(cosines, -1.0, 1.0)) ** 2 / sigma)  # Eqs. 5.13-5.14
    return table.astype(np.float32), cos_min


def spatial_gaussian(kernel: int) -> np.ndarray:
    """The K x K spatial weight G of Eq. 5.12, sigma = K / 3 (nearly flat over a wavelength)."""
    sigma = kernel / 3.0
    offsets = np.arange(kernel) - kernel // 2
    g = np.exp(-0.5 * (offsets / sigma) ** 2)
    return np.outer(g, g).astype(np.float32)


def angle_bilateral(
    reflection: np.ndarray,
    image: np.ndarray,
    transmission: np.ndarray,
    region: np.ndarray,
    kernel: int,
    sigma: float = SPEC["sigma"].default,
) -> np.ndarray:
    """Filter ``reflection`` inside ``region`` with Eqs. 5.12-5.14.

    Parameters
    ----------
    reflection, image : (H, W, 3) float32 ndarray
        The current R and the input I.
    transmission : (3,) array_like
        The uniform transmission colour T.
    region : (H, W) bool ndarray
        The reflection region Omega; only its pixels are read and written.
    kernel : int
        Odd kernel size K.
    sigma : float
        The variance of the angle weight (Eq. 5.13), radians squared.

    Returns
    -------
    (H, W, 3) float32 ndarray
        R*, equal to ``reflection`` outside the region.
    """
    region = np.asarray(region, bool)
    result = np.array(reflection[:, :, :3], np.float32)
    if not region.any():
        return result
    # Only the region's bounding box: pixels outside the region have no weight (Eq. 5.12
    # sums over Omega), so the crop, zero-padded by r, gives the same sums for less work.
    rows, cols = np.flatnonzero(region.any(axis=1)), np.flatnonzero(region.any(axis=0))
    box = (slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1))
    region, reflection, image = region[box], result[box], image[box]
    diff = image[:, :, :3].astype(np.float32) - np.asarray(transmission, np.float32)
    norm = np.linalg.norm(diff, axis=2, keepdims=True)
    # Where I = T there is no direction (Eq. 5.14 is undefined): such pixels get no weight,
    # and one at the centre of its window keeps its R.
    unit = np.where(norm > 1e-6, diff / np.maximum(norm, 1e-6), 0.0)
    table, cos_min = _weight_table(float(sigma))
    table[0] = 0.0  # the table's first cell also catches every cosine below cos_min
    r = int(kernel) // 2
    planes = np.concatenate([reflection[:, :, :3], unit], axis=2).astype(np.float32)
    planes = np.ascontiguousarray(np.pad(planes, ((r, r), (r, r), (0, 0))).transpose(2, 0, 1))
    inside = np.pad(region, r).astype(np.float32)
    out = np.ascontiguousarray(reflection.transpose(2, 0, 1))
    from ._kernel import angle_filter  # numba loads only when the filter runs

    angle_filter(planes, inside, spatial_gaussian(int(kernel)), table, np.float32(cos_min), r,
                 out)
    result[box] = out.transpose(1, 2, 0)
    return result


def wave_kernel_size(image: np.ndarray, transmission: np.ndarray, region: np.ndarray, *,
                     low: int = 3, high: int = 41) -> int:
    """Estimate K from the waves' dominant vertical wavelength inside ``region``.

    Waves change the length of ``I - T`` (through alpha) but not its
    direction, while the reflection's own edges turn it; so the signal is
    ``log |I - T|``, high-passed, and kept only where the direction is steady
    over a few rows. The peak of its mean vertical power spectrum between
    ``low`` and ``high`` pixels of wavelength is the waves' image-space
    wavelength, and K is the odd size nearest to it.
    """
    import cv2

    rows = np.flatnonzero(region.any(axis=1))
    cols = np.flatnonzero(region.any(axis=0))
    box = (slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1))
    diff = image[box][:, :, :3].astype(np.float32) - np.asarray(transmission, np.float32)
    norm = np.maximum(np.linalg.norm(diff, axis=2), 1e-4)
    unit = diff / norm[..., None]
    mask = region[box].astype(np.float32)
    steady = np.ones_like(mask, dtype=bool)
    for shift in (1, 2, 3):  # the direction may not turn by more than 0.05 rad within 3 rows
        cos = np.einsum("ijk,ijk->ij", unit[shift:], unit[:-shift])
        turn = cos < np.cos(0.05)
        steady[shift:] &= ~turn
        steady[:-shift] &= ~turn
    signal = np.log(norm) * mask
    sigma = high / 2.0
    smooth = cv2.GaussianBlur(signal, (0, 0), sigma) / np.maximum(
        cv2.GaussianBlur(mask, (0, 0), sigma), 1e-6)
    detail = (np.log(norm) - smooth) * mask * steady
    n = max(4 * high, int(2 ** np.ceil(np.log2(max(len(detail), 2)))))
    power = (np.abs(np.fft.rfft(detail, n=n, axis=0)) ** 2).mean(axis=1)
    freqs = np.fft.rfftfreq(n)
    power *= freqs  # half-whiten: the reflection's slow shading falls off as 1 / f^2
    band = (freqs >= 1.0 / high) & (freqs <= 1.0 / low)
    if not band.any() or power[band].max() <= 0:
        return low
    wavelength = 1.0 / freqs[band][np.argmax(power[band])]
    size = int(np.clip(round(wavelength), low, high))
    return size if size % 2 else size + 1
