"""Reflection matting and compositing on flat and wavy surfaces (thesis chapter 5).

:func:`reflection_matte` separates a photographed water (or glossy) surface
into a uniform transmission colour T, a reflection R and a Fresnel alpha
(``I = alpha R + (1 - alpha) T``, Eq. 5.2) from a region and two scribbles,
and fits the camera; the :class:`ReflectionMatte` it returns composites new
objects with plausible reflections (:meth:`ReflectionMatte.composite`) and
is saved and loaded as a folder.

- :mod:`.matting`: Algorithm 1 (§5.1), with :mod:`.transfer` (Reinhard et al.'s
  colour transfer) and :mod:`.filter` (the angle-weighted bilateral filter,
  §5.1.4; its numba kernel in :mod:`._kernel`).
- :mod:`.camera`: the camera above the plane and Schlick's Fresnel term.
- :mod:`.matte`: :class:`ReflectionMatte`, what matting gives and compositing needs.
- :mod:`.composite`: objects composited with their reflections (§5.2).

>>> import numpy as np, patina
>>> matte = patina.ReflectionMatte(np.zeros((4, 4), np.float32), np.zeros((4, 4, 3), np.float32),
...                                np.zeros(3, np.float32), 80.0, 30.0, 1.33, None)
>>> round(matte.alpha0, 4)
0.0201
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from ..errors import InputError
from ..inputs import Scribbles, read_mask, read_scribbles
from ..progress import Progress, check_progress, report
from ..specs.reflection import SPEC
from ..validate import as_image, check_options, check_parameters, split_alpha
from .camera import Camera, fresnel_angle, reflectance_at_normal, schlick
from .composite import ReflectionObject
from .matte import ReflectionMatte
from .matting import (
    Strokes,
    check_samples,
    fit_camera,
    fit_transmission,
    mirror_rows,
    mirrored_windows,
    refine,
    reflection_from_alpha,
    shrink_mask,
    smooth_alpha,
    stroke_samples,
    top_rows,
    training_samples,
)
from .matting import downsample as downsample_image

__all__ = [
    "Camera",
    "MattingParameters",
    "ReflectionMatte",
    "ReflectionObject",
    "fresnel_angle",
    "reflection_matte",
    "schlick",
]

_GREEN = np.array([0.0, 1.0, 0.0])
_RED = np.array([1.0, 0.0, 0.0])


@dataclass(frozen=True)
class MattingParameters:
    """Options of :func:`reflection_matte`; defaults and ranges are those of
    :mod:`patina.specs.reflection`.

    Attributes
    ----------
    ior : float
        Index of refraction n of the surface (water's by default); fixes alpha_0 (Eq. 5.6).
    fit_ior : bool
        Also fit n in Eq. 5.8.
    phi_deg : float or None
        The vertical view angle, when known (from EXIF); fitted otherwise.
    flat : bool
        Flat (mirror-like) water: skip the filter and the alpha update.
    kernel : int or None
        Odd kernel size K of the filter (Eq. 5.12); None estimates it from the
        waves' wavelength.
    sigma : float
        Variance of the filter's angle weight (Eq. 5.13), radians squared.
    downsample : int or None
        Downsampling factor for the T and camera steps; None chooses one that
        brings the longer side near 150 pixels (the thesis's 1/4 for 600 x 400).
    window : int
        Side of the mirrored search window of Eq. 5.11.
    keep : float
        Fraction of the region's pixels kept as training samples (the best by Eq. 5.9).
    transmission : (r, g, b) or None
        The transmission colour T when the user picks it; None estimates it
        from the scribbles (§5.1.2) and the whole region, jointly with the
        camera (see :func:`patina.reflection.matting.fit_transmission`), which
        also holds where the strokes lie at grazing angles (alpha ~ 1).
    gradient_min : float
        Gradient samples with ``|grad R|^2`` below this are skipped (§5.1.2);
        values in [0, 1] per pixel of the downsampled image. Lower it for a
        dark or misty photo whose strokes find no edge.
    """

    ior: float = SPEC["ior"].default
    fit_ior: bool = SPEC["fit_ior"].default
    phi_deg: float | None = SPEC["phi_deg"].default
    flat: bool = SPEC["flat"].default
    kernel: int | None = SPEC["kernel"].default
    sigma: float = SPEC["sigma"].default
    downsample: int | None = SPEC["downsample"].default
    window: int = SPEC["window"].default
    keep: float = SPEC["keep"].default
    transmission: tuple[float, float, float] | None = SPEC["transmission"].default
    gradient_min: float = SPEC["gradient_min"].default

    def __post_init__(self) -> None:
        # The spec's checks; the values are kept as given (a transmission as its triple).
        check_parameters(SPEC, {f.name: getattr(self, f.name) for f in fields(self)})


WORKING_SET_BYTES_PER_PIXEL = 240


def _strokes(scribbles: object, region: np.ndarray) -> Strokes:
    """The green (object) and red (reflection) strokes, checked against the region."""
    h, w = region.shape
    if not isinstance(scribbles, Scribbles):
        scribbles = read_scribbles(scribbles)
    if scribbles.shape != (h, w):
        raise InputError("scribbles", f"a stroke layer of the image's size {w} x {h}",
                         f"{scribbles.shape[1]} x {scribbles.shape[0]}",
                         "strokes outside the image")
    colors = scribbles.colors.astype(float)

    def pick(target: np.ndarray, what: str) -> np.ndarray:
        dist = np.abs(colors - target).max(axis=1)
        if dist.size == 0 or dist.min() > 0.5:
            raise InputError("scribbles", f"a {what} stroke", "strokes of colours " + ", ".join(
                "#" + "".join(f"{round(float(v) * 255):02x}" for v in c) for c in colors),
                "draw one green stroke on a real object and one red stroke on its reflection")
        return scribbles.mask(int(np.argmin(dist)))

    obj = pick(_GREEN, "green (real object)")
    reflection = pick(_RED, "red (reflection)")
    if (obj & region).any():
        raise InputError("scribbles", "the green stroke on the real object, outside the "
                         "water region", f"{int((obj & region).sum())} green pixels inside it")
    if (reflection & ~region).any():
        raise InputError("scribbles", "the red stroke on the reflection, inside the water "
                         "region", f"{int((reflection & ~region).sum())} red pixels outside it")
    rows, cols = np.nonzero(reflection)
    mirror = mirror_rows(rows, cols, top_rows(region))
    if mirror.min() < 0:
        raise InputError("scribbles", "a red stroke whose mirror image (about the region's top "
                         "edge) lies inside the image", f"mirror row {int(mirror.min())}",
                         "move the red stroke nearer the region's top edge")
    return Strokes(obj, reflection)


def reflection_matte(
    image: np.ndarray,
    region: object,
    scribbles: object,
    *,
    ior: float | None = None,
    fit_ior: bool | None = None,
    phi_deg: float | None = None,
    flat: bool | None = None,
    kernel: int | None = None,
    sigma: float | None = None,
    downsample: int | None = None,
    window: int | None = None,
    keep: float | None = None,
    transmission: tuple[float, float, float] | None = None,
    gradient_min: float | None = None,
    params: MattingParameters | None = None,
    progress: Progress = None,
) -> ReflectionMatte:
    """Matte the reflection in a photograph (Algorithm 1 of the thesis).

    Parameters
    ----------
    image : (H, W, 3 or 4) array_like
        The photograph, values in [0, 1]; an alpha channel is ignored.
    region : (H, W) array_like or path
        The reflecting surface Omega (mask > 0.5). It must leave room above it
        for the real objects it mirrors.
    scribbles : Scribbles, (H, W, 4) array_like or path
        A green stroke on a real object above the surface and a red stroke on
        its reflection.
    ior, fit_ior, phi_deg, flat, kernel, sigma, downsample, window, keep, transmission, \
gradient_min
        The fields of :class:`MattingParameters`; each one given overrides ``params``.
    params : MattingParameters, optional
        All options at once (default: the dataclass's defaults).
    progress : callable, optional
        ``progress(fraction, message)``; may raise :class:`patina.Cancelled`.

    Returns
    -------
    ReflectionMatte

    Raises
    ------
    InputError
        A region touching the top edge, strokes missing, outside the region or
        the image, a red stroke whose mirror leaves the image, a region too
        flat for gradient or training samples.

    Examples
    --------
    A flat lake: a row of coloured posts on the shore (rows < 20) and their
    mirror image, seen through Schlick's alpha, over a dark-blue water colour.

    >>> import numpy as np, patina
    >>> h, w = 40, 64
    >>> image = np.full((h, w, 3), 0.8, np.float32)
    >>> posts = np.array([[0.9, 0.2, 0.1], [0.1, 0.7, 0.2], [0.9, 0.9, 0.2]], np.float32)
    >>> for k in range(8):
    ...     image[8:20, 4 + 7 * k: 8 + 7 * k] = posts[k % 3]
    >>> camera = patina.reflection.Camera(np.radians(80), np.radians(40), w, h)
    >>> rows = np.arange(20, h)
    >>> theta = camera.incident_angle(camera.centred(rows, rows * 0)[1])
    >>> alpha = patina.reflection.schlick(theta, 0.0201)[:, None, None]
    >>> image[20:] = alpha * image[19::-1] + (1 - alpha) * np.float32([0.05, 0.1, 0.2])
    >>> region = np.zeros((h, w), np.float32); region[20:] = 1
    >>> strokes = np.zeros((h, w, 4), np.float32)
    >>> strokes[16:18, 4:60] = (0, 1, 0, 1); strokes[22:24, 4:60] = (1, 0, 0, 1)
    >>> matte = patina.reflection_matte(image, region, strokes, flat=True, downsample=1)
    >>> [round(float(v), 2) for v in matte.transmission], round(matte.theta_o_deg)
    ([0.05, 0.1, 0.2], 80)
    """
    params = check_options(MattingParameters, params, "params", {
        "ior": ior, "fit_ior": fit_ior, "phi_deg": phi_deg, "flat": flat, "kernel": kernel,
        "sigma": sigma, "downsample": downsample, "window": window, "keep": keep,
        "transmission": transmission, "gradient_min": gradient_min})
    progress = check_progress(progress)
    # Measured peak growth of a wavy-water matte at 1000 x 1000: about 215 bytes a pixel
    # (pyramid, gradients, samples, filter): refuse up front what cannot fit.
    picture, _ = split_alpha(as_image(image, "image", channels=(3, 4), min_size=8,
                                      working_set=WORKING_SET_BYTES_PER_PIXEL))
    h, w = picture.shape[:2]
    mask = read_mask(region, like=(h, w), name="region") > 0.5
    if not mask.any():
        raise InputError("region", "a water region (mask > 0.5)", "an empty mask")
    if mask[0].any():
        raise InputError("region", "a water region below the real objects it reflects, not "
                         "touching the image's top edge", "a region that reaches row 0",
                         "paint the region only over the surface")
    strokes = _strokes(scribbles, mask)
    report(progress, 0.05, "downsampling")
    factor = params.downsample or max(1, round(max(h, w) / 150))
    small = downsample_image(picture, factor)
    shape = small.shape[:2]
    small_strokes = Strokes(shrink_mask(strokes.obj, shape, 0.2),
                            shrink_mask(strokes.reflection, shape, 0.2))
    small_region = shrink_mask(mask, shape, 0.5)
    mirrored = mirrored_windows(small, small_region, h, window=params.window, keep=params.keep)
    phi = None if params.phi_deg is None else np.radians(params.phi_deg)
    report(progress, 0.15, "transmission colour")
    if params.transmission is None:
        # Eq. 5.5 from the strokes, where it is well conditioned, starts the joint fit of T
        # with the camera over the whole region; at grazing angles (alpha ~ 1 under the
        # strokes) the region's darkest water relative to its mirror starts it alone.
        samples = stroke_samples(small, small_strokes, gradient_min=params.gradient_min)
        from_strokes = None if samples is None else np.clip(samples.transmission, 0.0, 1.0)
        check_samples(len(mirrored.y), 10)
        joint = fit_transmission(mirrored, h, from_strokes, ior=params.ior, phi=phi)
        # n and T trade off (alpha_0 shifts alpha almost uniformly where it is small), so n
        # is fitted (Eq. 5.8) against the strokes' T, as in the thesis, where they give one.
        transmission = from_strokes if params.fit_ior and from_strokes is not None \
            else joint.transmission
        start = joint.theta_o, joint.phi
    else:
        start = np.radians(70.0), np.radians(30.0)
        transmission = np.asarray(params.transmission, dtype=np.float64)
    report(progress, 0.25, "training samples")
    y, alpha = training_samples(mirrored, transmission)
    report(progress, 0.35, "camera")
    fit = fit_camera(y, alpha, h, ior=params.ior, fit_ior=params.fit_ior, phi=phi,
                     start=start)
    alpha0 = reflectance_at_normal(fit.ior)
    camera = Camera(fit.theta_o, fit.phi, w, h)
    report(progress, 0.45, "alpha and reflection")
    smooth = smooth_alpha(camera, mask, alpha0)
    if params.transmission is None and smooth[mask].min() >= 0.98:
        raise InputError("region", "water that shows its own colour somewhere (a reflection "
                         "fainter than its object)", f"alpha >= {smooth[mask].min():.3f} over "
                         "the whole region", "the whole region is a mirror at grazing angles, "
                         "where T cannot be told from R: extend the region toward the camera, "
                         "or give transmission=")
    image3 = picture[:, :, :3] if picture.shape[2] >= 3 else np.repeat(picture, 3, axis=2)
    reflection = reflection_from_alpha(image3, smooth, transmission.astype(np.float32), mask)
    kernel = None
    final_alpha = smooth
    if not params.flat:
        report(progress, 0.55, "filtering the waves")
        reflection, final_alpha, kernel = refine(
            image3, reflection, transmission.astype(np.float32), mask, smooth, alpha0,
            params.kernel, params.sigma)
    report(progress, 1.0, "done")
    return ReflectionMatte(final_alpha, np.clip(reflection, 0.0, 1.0).astype(np.float32),
                           transmission.astype(np.float32), float(np.degrees(fit.theta_o)),
                           float(np.degrees(fit.phi)), float(fit.ior), kernel)
