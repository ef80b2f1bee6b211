"""Ashikhmin's (2001) texture synthesis over a region (§4.2.2).

Each output pixel keeps the exemplar position it copies. Pixels are visited
in scan-line order; the candidates for a pixel are the positions its
already-synthesised neighbours copy, shifted by their offset (Ashikhmin's
coherence), plus the pixel's current position (random in the first pass).
The candidate whose exemplar neighbourhood best matches the output's
neighbourhood (sum of squared differences, the causal L-shaped half in the
first pass, the full square later) wins. Only allowed exemplar positions
(``allowed``, the M = 1 pixels of Eq. 4.3 for the fine shading) are ever
copied, so every synthesised value comes from the weathered region.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..errors import InputError
from ..progress import Progress, report
from ..specs.weathering import SPEC

__all__ = ["synthesize"]

BAND_PIXELS = 100_000  # pixels per compiled call between progress reports


@njit(cache=True, nogil=True)
def _cost(exemplar, out, target, y, x, cy, cx, half, full):  # pragma: no cover - compiled
    """Mean squared difference between the output around (y, x) and the exemplar around (cy, cx)."""
    height, width = target.shape
    ex_h, ex_w, channels = exemplar.shape
    total = 0.0
    count = 0
    for dy in range(-half, 1 if not full else half + 1):
        oy = y + dy
        ey = cy + dy
        if oy < 0 or oy >= height or ey < 0 or ey >= ex_h:
            continue
        for dx in range(-half, half + 1):
            if dy == 0 and (dx == 0 or (not full and dx > 0)):
                continue
            ox = x + dx
            ex = cx + dx
            if ox < 0 or ox >= width or ex < 0 or ex >= ex_w or not target[oy, ox]:
                continue
            for c in range(channels):
                diff = out[oy, ox, c] - exemplar[ey, ex, c]
                total += diff * diff
            count += 1
    return total / count if count > 0 else 0.0


@njit(cache=True, nogil=True)
def _synthesize_rows(exemplar, allowed, target, src_y, src_x, out, half, full, row0, row1
                     ):  # pragma: no cover - compiled
    """One pass over rows [row0, row1), updating ``src_y``, ``src_x`` and ``out`` in place."""
    height, width = target.shape
    ex_h, ex_w, channels = exemplar.shape
    side = 2 * half + 1
    seen_y = np.empty(side * side + 1, np.int32)
    seen_x = np.empty(side * side + 1, np.int32)
    for y in range(row0, row1):
        for x in range(width):
            if not target[y, x]:
                continue
            best_y = src_y[y, x]
            best_x = src_x[y, x]
            best = _cost(exemplar, out, target, y, x, best_y, best_x, half, full)
            # Coherent neighbours propose the same position: evaluate each once.
            seen_y[0] = best_y
            seen_x[0] = best_x
            seen = 1
            for dy in range(-half, 1 if not full else half + 1):
                qy = y + dy
                if qy < 0 or qy >= height:
                    continue
                for dx in range(-half, half + 1):
                    if dy == 0 and (dx == 0 or (not full and dx > 0)):
                        continue
                    qx = x + dx
                    if qx < 0 or qx >= width or not target[qy, qx]:
                        continue
                    cy = src_y[qy, qx] - dy
                    cx = src_x[qy, qx] - dx
                    if cy < 0 or cy >= ex_h or cx < 0 or cx >= ex_w or not allowed[cy, cx]:
                        continue
                    repeat = False
                    for k in range(seen):
                        if seen_y[k] == cy and seen_x[k] == cx:
                            repeat = True
                            break
                    if repeat:
                        continue
                    seen_y[seen] = cy
                    seen_x[seen] = cx
                    seen += 1
                    cost = _cost(exemplar, out, target, y, x, cy, cx, half, full)
                    if cost < best:
                        best = cost
                        best_y = cy
                        best_x = cx
            src_y[y, x] = best_y
            src_x[y, x] = best_x
            for c in range(channels):
                out[y, x, c] = exemplar[best_y, best_x, c]


def synthesize(exemplar: np.ndarray, allowed: np.ndarray, target: np.ndarray, *,
               neighbourhood: int = SPEC["neighbourhood"].default,
               passes: int = SPEC["passes"].default, seed: int | None = None,
               name: str = "sample_rect", progress: Progress = None
               ) -> tuple[np.ndarray, np.ndarray]:
    """Fill ``target`` with texture copied from the ``allowed`` pixels of ``exemplar``.

    Parameters
    ----------
    exemplar : (He, We) or (He, We, C) float ndarray
        The texture (for Eq. 4.3, the fine shading S_f).
    allowed : (He, We) bool ndarray
        Exemplar positions that may be copied (the mask M, or 1 - M).
    target : (H, W) bool ndarray
        Pixels to synthesise; the others are left 0 and keep source -1.
    neighbourhood : int
        Side of the square neighbourhood (odd).
    passes : int
        Number of passes (the first uses the causal half only).
    seed : int or None
        Seed of the random initial positions.
    name : str
        The argument to blame when ``allowed`` is empty.
    progress : callable (fraction, message), optional
        Called after each band of rows; may raise :class:`patina.Cancelled`.

    Returns
    -------
    values : (H, W[, C]) float32 ndarray
        The synthesised texture (0 outside ``target``).
    source : (H, W, 2) int32 ndarray
        The exemplar (y, x) each target pixel copies, -1 elsewhere.
    """
    texture = np.asarray(exemplar, dtype=np.float32)
    flat = texture.ndim == 2
    if flat:
        texture = texture[:, :, None]
    ys, xs = np.nonzero(allowed)
    if len(ys) == 0:
        raise InputError(name, "a sampling area with weathered pixels (degree >= threshold)",
                         "none in it")
    rng = np.random.default_rng(seed)
    pick = rng.integers(0, len(ys), size=target.shape)
    src_y, src_x = ys[pick].astype(np.int32), xs[pick].astype(np.int32)
    texture = np.ascontiguousarray(texture)
    out = np.where(target[:, :, None], texture[src_y, src_x], 0).astype(np.float32)
    allowed, target = np.ascontiguousarray(allowed), np.ascontiguousarray(target)
    # Bands of rows, so that long syntheses report progress and can be cancelled.
    height, width = target.shape
    band = max(1, BAND_PIXELS // max(1, width))
    for step in range(passes):
        for row0 in range(0, height, band):
            _synthesize_rows(texture, allowed, target, src_y, src_x, out, neighbourhood // 2,
                             step > 0, row0, min(height, row0 + band))
            report(progress, (step + min(height, row0 + band) / height) / passes,
                   "synthesising")
    source = np.stack([src_y, src_x], axis=-1)
    source[~target] = -1
    return (out[:, :, 0] if flat else out), source
