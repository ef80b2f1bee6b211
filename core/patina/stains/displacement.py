"""Displacement from luminance variations (thesis §3.2.2, Eqs. 3.5-3.7).

Cracks and mortar joints show as sharp luminance changes, so the horizontal
and vertical variations of the photograph's luminance, M_x and M_y, act as
the wall's displacement map: they slow particles down and scatter them
sideways, scaled by the Surface Roughness r.
"""

from __future__ import annotations

import cv2
import numpy as np
from numba import njit

from .mesh import ParameterGrid
from .params import DIFFUSE_B, GRAVITY, MAX_SPEED, ROUGHNESS_MAX, VARIATION_GAIN

__all__ = ["luminance_variation", "velocity_step"]


def luminance_variation(luminance: np.ndarray, grid: ParameterGrid
                        ) -> tuple[np.ndarray, np.ndarray]:
    """M_x and M_y of Eqs. 3.5-3.7 on the parameter grid.

    The luminance is resampled into parameter space first (thesis: "we
    generate a displacement map in a parameter space"), lightly smoothed
    (Gaussian, sigma 1 cell) so JPEG noise does not count as roughness, and
    differentiated with a Sobel filter along the grid's axes.

    Parameters
    ----------
    luminance : (H, W) float32 ndarray
        Luminance in [0, 1].
    grid : ParameterGrid

    Returns
    -------
    M_x, M_y : (Hu, Wu) float32 ndarray
        ``min(1, VARIATION_GAIN * |dY/dpu|)`` and the same for pv, in [0, 1].
    """
    plane = grid.resample(np.ascontiguousarray(luminance, dtype=np.float32))
    plane = cv2.GaussianBlur(plane, (0, 0), 1.0, borderType=cv2.BORDER_REPLICATE)
    out = []
    for dx, dy in ((1, 0), (0, 1)):
        d = cv2.Sobel(plane, cv2.CV_32F, dx, dy, ksize=3, scale=VARIATION_GAIN / 8.0,
                      borderType=cv2.BORDER_REPLICATE)
        np.abs(d, out=d)
        np.minimum(d, 1.0, out=d)
        out.append(d)
    return out[0], out[1]


@njit(cache=True, nogil=True)
def velocity_step(vx: float, vy: float, mx: float, my: float, xi: float, r: float
                  ) -> tuple[float, float]:
    """One time step of Eqs. 3.5-3.7 for one particle (cells per step).

    ``xi`` is the random value in [-1, 1] of Eq. 3.5, ``mx``, ``my`` the
    luminance variations at the particle, ``r`` the roughness.

    Eq. 3.7 as printed has no gravity, although the text says gravity is
    the only force kept; it is added here as a constant acceleration
    ``GRAVITY`` along +v. Without friction the speed would grow without
    bound, so it is limited to ``MAX_SPEED`` (one cell per step), which also
    keeps each particle's track free of gaps.
    """
    damping = 1.0 / (ROUGHNESS_MAX - r + 1.0)
    vx_diffuse = DIFFUSE_B * r * xi * my                   # Eq. 3.5
    vx = vx + vx_diffuse - vx * mx * damping               # Eq. 3.6
    vy = vy + GRAVITY - vy * my * damping                  # Eq. 3.7 (+ gravity)
    speed = np.sqrt(vx * vx + vy * vy)
    if speed > MAX_SPEED:
        vx *= MAX_SPEED / speed
        vy *= MAX_SPEED / speed
    return vx, vy
