"""The interactive weathering session: preprocess once, then amounts and brush dabs (§4.4)."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..errors import InputError
from ..image import rgb_to_lab
from ..progress import Progress, check_progress, report, subrange
from ..specs.weathering import DETAILS, SPEC
from ..validate import (
    as_image,
    as_mask,
    check_choice,
    check_number,
    check_options,
    check_parameters,
    check_seed,
    join_alpha,
    split_alpha,
)
from .appearance import (
    POINT_RADIUS,
    THIN,
    AppearanceMap,
    degree_map,
    inside_by,
    like_the_samples,
    material_degree,
    region_mask,
    sample_color,
    sample_pixels,
)
from .decompose import decompose, split_materials
from .params import WeatheringParameters
from .render import (
    FRONT_RATE_HIGH,
    RATE_HIGH,
    brush_dab,
    evolve,
    growth_rate,
    render_box,
)
from .synthesis import synthesize

__all__ = ["WeatheringResult", "WeatheringSession"]

MARGIN = 16          # pixels around the region that the decomposition also sees
AUTO_RECT = 1 / 3    # "auto" sampling square: this fraction of the region's larger side
AUTO_MIN_PIXELS = 64  # ... widened to the whole region when it holds fewer M = 1 pixels
CLIP_LOW, CLIP_HIGH = 5.0, 95.0  # percentiles of the fine shading kept as texture
MODES = ("weather", "deweather")
FALLOFFS = ("gaussian", "constant")
PURE = 0.99  # two materials: a pixel of this degree (or 1 - it) is of one material only
LIGHT_FLOOR = 1e-3  # ... and the least light S_c that their relative fine features divide by


@dataclass(frozen=True)
class WeatheringResult:
    """What :func:`patina.weather`, :func:`patina.deweather` and the session return.

    Attributes
    ----------
    image : (H, W, C) float32 ndarray
        The de/weathered image, same channels as the input; pixels outside
        the region are the input's, bit for bit, and alpha passes through.
    degree : (H, W) float32 ndarray
        The updated weathering degree d' (0 outside the region).
    initial_degree : (H, W) float32 ndarray
        The degree map d of the input (§4.1; 0 outside the region).
    details : (H, W) int8 ndarray
        1 where fine shading was added (Eq. 4.4), -1 where it was replaced by
        smooth shading (Eq. 4.5), 0 elsewhere.
    params : WeatheringParameters
        The parameters used.
    seed : int
        The seed used (the one drawn when ``seed=None`` was given).
    """

    image: np.ndarray
    degree: np.ndarray
    initial_degree: np.ndarray
    details: np.ndarray
    params: WeatheringParameters
    seed: int


@dataclass
class _Material:
    """One image's region analysed per §4.1-4.2.1, in a window around the region."""

    window: tuple[int, int, int, int]   # y0, y1, x0, x1 in the image
    rgb: np.ndarray                     # (h, w, 3) float32
    lab: np.ndarray
    region: np.ndarray                  # (h, w) bool
    weight: np.ndarray                  # (h, w) float32: the roi's own values, 0 outside
    degree: np.ndarray
    appearance: AppearanceMap
    reflectance: np.ndarray             # (h, w, 3) the appearance map at each pixel's degree
    shading: np.ndarray
    coarse: np.ndarray
    fine: np.ndarray
    least: tuple[float, float]          # sample centres (x, y) in window coordinates
    most: tuple[float, float]
    two_materials: bool                 # the degree is the material's (material_degree)
    spot: np.ndarray                    # the degree on the spot's part (_from_the_spot), two
    #                                     materials; the degree itself otherwise

    @property
    def apart(self) -> np.ndarray:
        """(h, w) bool: the pixels read as weathered that are not the spot's part."""
        return _apart(self.degree, self.spot)

    @property
    def chroma(self) -> np.ndarray:
        """Each pixel's a*b* less the appearance map's at its degree, (h, w, 2) float32."""
        return (self.lab[:, :, 1:] - self.reflectance[:, :, 1:]).astype(np.float32)


def _window(region: np.ndarray) -> tuple[int, int, int, int]:
    ys, xs = np.nonzero(region.any(axis=1))[0], np.nonzero(region.any(axis=0))[0]
    height, width = region.shape
    return (max(0, ys[0] - MARGIN), min(height, ys[-1] + 1 + MARGIN),
            max(0, xs[0] - MARGIN), min(width, xs[-1] + 1 + MARGIN))


def _point(sample: object, origin: tuple[int, int]) -> tuple[int, int] | None:
    """(y, x) in the window of a sample given as one point, None for a stroke."""
    array = np.asarray(sample)
    if array.shape != (2,):
        return None
    x, y = np.round(array.astype(np.float64)).astype(int)
    return int(y) - origin[0], int(x) - origin[1]


def _centre(pixels: np.ndarray) -> tuple[float, float]:
    ys, xs = np.nonzero(pixels)
    return float(xs.mean()), float(ys.mean())


def _touching(mask: np.ndarray, x: int, y: int) -> np.ndarray:
    """The parts of ``mask`` (8-connected) within POINT_RADIUS of (x, y); empty if none."""
    _, parts = cv2.connectedComponents(mask.astype(np.uint8), connectivity=8)
    near = parts[max(y - POINT_RADIUS, 0):y + POINT_RADIUS + 1,
                 max(x - POINT_RADIUS, 0):x + POINT_RADIUS + 1]
    return np.isin(parts, np.unique(near[near > 0]))


def _from_the_spot(degree: np.ndarray, spot: tuple[float, float]) -> np.ndarray:
    """``degree`` on the weathered parts (degree >= 0.5) connected to ``spot`` (x, y), else 0.

    Two materials grow from the most-weathered spot (issue 21): a textured
    plaster's darkest pits, read as the weathered material, seeded blobs of
    mud all over it, each ringed by the boundary's grey. Where no weathered
    part lies within POINT_RADIUS of the spot, every one seeds. Of the spot's
    part, only what lies within 2 THIN of its body (the part opened by a disc
    of that radius) counts, where the spot is on its body: a deck's dark gaps,
    read as its grime and touching it, carried the grime along every board
    and, deweathered, were filled with wood.
    """
    x, y = round(spot[0]), round(spot[1])
    own = _touching(degree >= 0.5, x, y)
    if not own.any():
        return degree
    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (4 * THIN + 1, 4 * THIN + 1))
    body = _touching(cv2.morphologyEx(own.view(np.uint8), cv2.MORPH_OPEN, disc) > 0, x, y)
    if body.any():
        own &= cv2.dilate(body.view(np.uint8), disc) > 0
    return np.where(own, degree, 0.0).astype(np.float32)


def _apart(degree: np.ndarray, spot: np.ndarray) -> np.ndarray:
    """The pixels read as weathered (degree >= 0.5) off the spot's part (``spot`` < 0.5)."""
    return (degree >= 0.5) & (spot < 0.5)


def _analyse(rgb: np.ndarray, roi: np.ndarray, least: object, most: object,
             params: WeatheringParameters, details: bool, names: tuple[str, str, str],
             progress: Progress, materials: bool = True) -> _Material:
    """Degree map, appearance map, shading and its decomposition of one region.

    ``materials``: tell a surface of two materials (:func:`material_degree`);
    a transfer's exemplar keeps Bandeira and Walter's degrees, whose spread of
    stages the synthesised initial degree map (§4.3) copies.
    """
    region_full = region_mask(roi, names[0])
    y0, y1, x0, x1 = _window(region_full)
    region = region_full[y0:y1, x0:x1]
    crop = np.ascontiguousarray(rgb[y0:y1, x0:x1])
    lab = rgb_to_lab(crop)
    report(progress, 0.0, "degree map")
    two_materials = False
    if least is None:  # a target without samples: all of it is unweathered (§4.3)
        degree = np.zeros(region.shape, np.float32)
        least_px = most_px = region_for_map = region
    else:
        least_px = sample_pixels(least, region_full, names[1])[y0:y1, x0:x1]
        most_px = sample_pixels(most, region_full, names[2])[y0:y1, x0:x1]
        colors = [sample_color(lab, pixels, _point(sample, (y0, x0)))
                  for sample, pixels in ((least, least_px), (most, most_px))]
        degree = degree_map(lab, *colors, luminance_weight=params.luminance_weight,
                            name=names[2])
        alike = region & like_the_samples(lab, *colors,
                                          luminance_weight=params.luminance_weight)
        region_for_map = alike if alike.any() else region
        if materials:
            degree, two_materials = material_degree(lab, degree, region, (least_px, most_px),
                                                    luminance_weight=params.luminance_weight)
    spot = _from_the_spot(degree, _centre(most_px)) if two_materials else degree
    if two_materials:  # every pixel is of one material or of the boundary between them
        # ... but the weathered material is the spot's: parts read as it elsewhere (a
        # sunlit face as light as the grime) brightened W_l(1) by 4 L* (issue 21).
        region_for_map = region & ~_apart(degree, spot)
    appearance = AppearanceMap.build(lab, degree, region_for_map, params.bins,
                                     robust=two_materials)
    reflectance = appearance.lookup(degree)
    shading = (lab[:, :, 0] / reflectance[:, :, 0]).astype(np.float32)  # Eq. 4.1
    if details and two_materials:
        # Eq. 4.2 with the fine features relative to the light, S = S_c (1 + S_f): shading
        # multiplies (Eq. 4.1), so a lit rust's relief copied into a shadow is the shadow's
        # share of it (added as it was, a grime's pits in a cast shadow went black; see
        # WeatheringSession._synthesize).
        coarse = np.maximum(split_materials(shading, degree, region, 1.0 - PURE), LIGHT_FLOOR)
        fine = (shading / coarse - 1.0).astype(np.float32)
    elif details:
        report(progress, 0.4, "decomposing the shading")
        coarse, fine = decompose(shading, params.detail_scales, params.smoothness)  # Eq. 4.2
    else:
        coarse, fine = shading, np.zeros_like(shading)
    weight = np.where(region, roi[y0:y1, x0:x1], 0).astype(np.float32)
    return _Material((y0, y1, x0, x1), crop, lab, region, weight, degree, appearance,
                     reflectance, shading, coarse, fine, _centre(least_px), _centre(most_px),
                     two_materials, spot)




def _sample_area(material: _Material, mask: np.ndarray, sample_rect: object, around: tuple,
                 name: str) -> np.ndarray:
    """The texture source: ``mask`` within the sampling rectangle (§4.2.2)."""
    y0, _, x0, _ = material.window
    if sample_rect is None:
        return mask
    if isinstance(sample_rect, str):
        check_choice(sample_rect, name, ("auto",))
        # "Setting the rectangular region around the most weathered point" (§4.2.2).
        ys, xs = np.nonzero(material.region)
        half = max(16.0, AUTO_RECT * max(np.ptp(ys), np.ptp(xs)) / 2)
        cx, cy = around
        rect = (cx - half, cy - half, cx + half, cy + half)
    else:
        try:
            rx0, ry0, rx1, ry1 = (float(v) for v in sample_rect)
        except (TypeError, ValueError):
            raise InputError(name, "None, 'auto' or (x0, y0, x1, y1) in pixels",
                             sample_rect) from None
        if not (np.all(np.isfinite([rx0, ry0, rx1, ry1])) and rx1 > rx0 and ry1 > ry0):
            raise InputError(name, "a finite rectangle (x0, y0, x1, y1) with x1 > x0 and "
                             "y1 > y0", sample_rect)
        rect = (rx0 - x0, ry0 - y0, rx1 - x0, ry1 - y0)
    inside = np.zeros_like(mask)
    inside[max(0, int(rect[1])): max(0, int(np.ceil(rect[3]))),
           max(0, int(rect[0])): max(0, int(np.ceil(rect[2])))] = True
    area = mask & inside
    if isinstance(sample_rect, str) and area.sum() < AUTO_MIN_PIXELS:
        return mask
    if not area.any():
        raise InputError(name, "a sampling rectangle holding pixels of the texture source "
                         "(degree >= threshold for weathering, below it for deweathering)",
                         sample_rect)
    return area


WORKING_SET_BYTES_PER_PIXEL = 224


class WeatheringSession:
    """Weathering of one image region, preprocessed once for fast edits (§4.2, §4.4).

    The constructor computes the degree map and appearance map (§4.1), the
    shading's coarse and fine features (Eq. 4.2) and the synthesis of the
    fine features over the region from its weathered pixels (Eq. 4.3);
    the synthesis from unweathered pixels for deweathering is made on
    first use. Then :meth:`set_amount` (a new amount over the whole region,
    or through a painted K_w mask) and :meth:`dab` (one brush dab) only
    move degrees and re-render the pixels concerned.

    Parameters
    ----------
    image : (H, W, 3) or (H, W, 4) array_like
        The photograph, float in [0, 1] or 8/16-bit integers. Not modified.
    roi : (H, W) array_like
        The region of interest, in [0, 1]: pixels > 0 are processed and the
        value blends the result in (a feathered selection).
    least, most : point, stroke or mask
        The least- and the most-weathered sample: a point (x, y) (its 5 x 5
        window is averaged), an (N, 2) polyline of (x, y) points (the stroke's
        pixels are averaged) or an H x W mask of stroke pixels; inside ``roi``.
    geometric_details : bool
        Add and remove fine shading (Eqs. 4.4-4.5). False: Bandeira and
        Walter's method, which changes reflectance only.
    sample_rect : 'auto', None or (x0, y0, x1, y1)
        Where the texture source is sampled (§4.2.2): 'auto' a square around
        the most-weathered sample (the least-weathered one for deweathering)
        of a third of the region's larger side, widened to the whole region
        when it holds fewer than 64 source pixels; None the whole region.
    params : WeatheringParameters, optional
        Tuning (threshold t, Lab weights, scales, synthesis); default its
        defaults. (:func:`patina.weather` also takes its fields as keywords.)
    seed : int or None, default 0
        Seed of the synthesis; the same seed gives the same output. None
        draws one (recorded in :attr:`seed` and the results).
    progress : callable (fraction, message), optional
        Preprocessing progress; may raise :class:`patina.Cancelled`.

    Attributes
    ----------
    window : (y0, y1, x0, x1)
        The box of image pixels the session works in (the region's bounding
        box and a margin); the arrays below are of its size.
    texture_source : (h, w, 2) int32 ndarray
        For each region pixel of the window, the (y, x) in the texture's
        image (this image, or the transfer exemplar) whose fine shading the
        latest synthesis copied (-1 outside the region).
    """

    def __init__(self, image: object, roi: object, least: object, most: object, *,
                 geometric_details: bool = DETAILS, sample_rect: object = "auto",
                 params: WeatheringParameters | None = None, seed: int | None = 0,
                 progress: Progress = None, _transfer: dict | None = None) -> None:
        # Measured peak growth of a session with one amount at 1000 x 1000: about 200 bytes a
        # pixel (Lab, shading, decomposition, synthesis): refuse up front what cannot fit.
        img = as_image(image, channels=(3, 4), working_set=WORKING_SET_BYTES_PER_PIXEL)
        self._source, self._alpha = split_alpha(img)
        self.params = check_options(WeatheringParameters, params)
        self.geometric_details = bool(geometric_details)
        self.seed = check_seed(seed)
        self._sample_rect = sample_rect
        progress = check_progress(progress)
        roi_mask = as_mask(roi, "roi", shape=img.shape)
        for name, sample in (("least", least), ("most", most)):
            if sample is None and _transfer is None:
                raise InputError(name, "a point (x, y), an N x 2 stroke or an H x W mask", None)
        target = _analyse(self._source, roi_mask, least, most, self.params,
                          self.geometric_details, ("roi", "least", "most"),
                          subrange(progress, 0.0, 0.5))
        self._target = target
        self.window = target.window
        self.rgb, self.lab, self.weight = target.rgb, target.lab, target.weight
        self.shading, self.coarse = target.shading, target.coarse
        self.threshold = self.params.threshold
        self.details = self.geometric_details
        self.transfer = _transfer is not None
        self.d0 = np.where(target.region, target.degree, 0).astype(np.float32)
        self.own_at_start = target.reflectance
        self.fine_deweather = np.zeros_like(self.shading)
        # Chroma residuals (a*b* less the appearance map's) of the pixels as they are, and
        # those that Eqs. 4.4 and 4.5 bring with the fine shading (the same, but for two
        # materials: see _synthesize).
        self.chroma = target.chroma
        self.chroma_weather = self.chroma_deweather = self.chroma
        self._deweather_ready = not self.geometric_details
        if self.transfer:
            self._init_transfer(_transfer, progress)
        else:
            self.new_table = target.appearance.table
            self.start = self.d0
            self.fine_weather, self.chroma_weather = self._synthesize(
                target, self._source_mask(True), target.most, subrange(progress, 0.5, 0.95))
        region = target.region
        spread = max(1.0, self.params.spread / 100 * max(region.shape))
        self._front = self.blend = target.two_materials and not self.transfer
        apart = target.apart
        self._still = (~apart).astype(np.float32) if self._front and apart.any() else 1.0
        high = FRONT_RATE_HIGH if self._front else RATE_HIGH
        # Two materials grow from the spot's part alone (_from_the_spot).
        seeds = np.where(region, target.spot, 0).astype(np.float32) if self._front \
            else self.start
        self._rate = {True: growth_rate(seeds, region, spread, high=high),
                      False: growth_rate(1.0 - self.start, region, spread, high=high)}
        self.degree = self.start.copy()
        self._out = self._source.copy()
        self._detail_state = np.zeros(region.shape, np.int8)
        self._render((0, region.shape[0], 0, region.shape[1]))
        report(progress, 1.0, "done")

    @classmethod
    def transfer(cls, image: object, roi: object, exemplar: object, exemplar_roi: object,
                 exemplar_least: object, exemplar_most: object, *, least: object = None,
                 most: object = None, synthesize_degree: bool | None = None,
                 geometric_details: bool = DETAILS, sample_rect: object = "auto",
                 params: WeatheringParameters | None = None, seed: int | None = 0,
                 progress: Progress = None) -> WeatheringSession:
        """A session that weathers ``image`` with the weathering of ``exemplar`` (§4.3).

        See :func:`patina.weathering_transfer` for the arguments; the session's
        :meth:`set_amount` and :meth:`dab` then weather (only) with the
        exemplar's appearance and fine shading.
        """
        if (least is None) != (most is None):
            raise InputError("most" if most is None else "least",
                             "both target samples or neither", None)
        spec = {"exemplar": exemplar, "exemplar_roi": exemplar_roi,
                "exemplar_least": exemplar_least, "exemplar_most": exemplar_most,
                "synthesize_degree": least is None if synthesize_degree is None
                else bool(synthesize_degree)}
        return cls(image, roi, least, most, geometric_details=geometric_details,
                   sample_rect=sample_rect, params=params, seed=seed, progress=progress,
                   _transfer=spec)

    # -- preprocessing -------------------------------------------------------------------

    def _synthesize(self, material: _Material, mask: np.ndarray, around: tuple,
                    progress: Progress, target: _Material | None = None, *, lit: bool = False
                    ) -> tuple[np.ndarray, np.ndarray]:
        """S'_f over the (target's) region from ``mask`` pixels of ``material`` (Eq. 4.3).

        Returns S'_f and the chroma residuals to go with it: the target's own but,
        on a surface of two materials, those of the pixels S'_f was copied from, so
        that new rust takes the rust's own colours with its relief (issue 21; the
        thesis changes reflectance by the appearance map only, which on two
        materials gives every new rust pixel the one mean a*b* of the rust).
        ``lit`` (deweathering two materials): the copied residuals keep only their
        fine part, laid on the clean material's smooth chroma carried in under the
        patch as its lighting is (:func:`split_materials`); a painted plate's a*b*
        follow its light, and copied whole from the brighter clean pick they left
        a bluer ghost of the patch (Delta E 1.0 to the clean plate).
        """
        if not self.geometric_details:
            return np.zeros_like(self.shading), self.chroma
        allowed = _sample_area(material, mask & material.region, self._sample_rect, around,
                               "sample_rect")
        if not allowed.any():  # e.g. a threshold below every degree, for deweathering
            raise InputError("threshold", "a threshold that leaves pixels to take the fine "
                             "shading from (degree >= t to weather, < t to deweather)",
                             self.threshold)
        region = (target or material).region
        # Specular glints and bright dust are not surface roughness: repeated by the
        # synthesis they read as pasted spots, so the texture is clipped to the
        # source pixels' 5-95 % range.
        low, high = np.percentile(material.fine[allowed], [CLIP_LOW, CLIP_HIGH])
        fine, source = synthesize(np.clip(material.fine, low, high), allowed, region,
                                  neighbourhood=self.params.neighbourhood,
                                  passes=self.params.passes, seed=self.seed,
                                  progress=progress)
        y0, _, x0, _ = material.window
        self.texture_source = np.where(source >= 0, source + np.array([y0, x0], np.int32), -1)
        if target is not None or not material.two_materials:
            return fine, self.chroma
        # S'_f back to shading units under each pixel's light, at most the source pixels'
        # typical light: dimmed in a shadow, and as bright as the photo's own elsewhere.
        fine = fine * np.minimum(material.coarse, np.median(material.coarse[allowed]))
        chroma = material.chroma
        smooth = np.zeros_like(chroma)
        if lit:  # from the clean material's own pixels only, not the boundary's blend,
            # nor the weathered material's edge pixels that pass for clean (a dark granite's
            # grey-black rust pits and their orange neighbours, inpainted as an orange streak)
            weathered = (~inside_by(material.degree <= 1.0 - PURE, THIN)).astype(np.float32)
            smooth = np.stack([split_materials(chroma[:, :, c], weathered, material.region, 0.0)
                               for c in range(2)], axis=-1)
        rows, cols = np.maximum(source[:, :, 0], 0), np.maximum(source[:, :, 1], 0)
        copied = smooth + (chroma - smooth)[rows, cols]
        return fine, np.where(region[:, :, None], copied, self.chroma).astype(np.float32)

    def _source_mask(self, weathering: bool) -> np.ndarray:
        """M of Eq. 4.3 (weathering) or M' = 1 - M (deweathering) of the target.

        On two materials, only each material's own pixels, not the blend of the
        boundary between them (which would bring the other material's colours);
        for deweathering, none within THIN pixels of the weathered material,
        whose edge pixels may pass for the clean one (a rust's grey-black pits on
        dark granite) and would be copied coherently, as runs, into the patch.
        """
        mask = self.d0 >= self.threshold if weathering else self.d0 < self.threshold
        if self._target.two_materials:
            mask &= (self.d0 >= PURE) & ~self._target.apart if weathering \
                else self.d0 <= 1.0 - PURE
            if not weathering:
                mask &= inside_by(mask, THIN)
        return mask

    def _init_transfer(self, spec: dict, progress: Progress) -> None:
        """Source material and initial degrees for weathering transfer (§4.3)."""
        exemplar = as_image(spec["exemplar"], "exemplar", channels=(3, 4))
        ex_rgb, _ = split_alpha(exemplar)
        ex_roi = as_mask(spec["exemplar_roi"], "exemplar_roi", shape=exemplar.shape)
        source = _analyse(ex_rgb, ex_roi, spec["exemplar_least"], spec["exemplar_most"],
                          self.params, self.geometric_details,
                          ("exemplar_roi", "exemplar_least", "exemplar_most"), None,
                          materials=False)
        self._exemplar = source
        self.new_table = source.appearance.table
        target = self._target
        if spec["synthesize_degree"]:
            degree, _ = synthesize(np.where(source.region, source.degree, 0), source.region,
                                   target.region, neighbourhood=self.params.neighbourhood,
                                   passes=self.params.passes, seed=self.seed,
                                   progress=subrange(progress, 0.5, 0.7))
            self.start = np.where(target.region, degree, 0).astype(np.float32)
        else:
            self.start = self.d0
        mask = np.where(source.region, source.degree, 0) >= self.threshold
        self.fine_weather, _ = self._synthesize(source, mask, source.most,
                                                subrange(progress, 0.7, 0.95), target=target)

    def _ensure_deweather(self) -> None:
        if self._deweather_ready:
            return
        target = self._target
        # M' = 1 - M (§4.2.4): smooth shading from the unweathered pixels.
        self.fine_deweather, self.chroma_deweather = self._synthesize(
            target, self._source_mask(False), target.least, None, lit=True)
        self._deweather_ready = True

    # -- editing -------------------------------------------------------------------------

    def _render(self, box: tuple[int, int, int, int]) -> None:
        y0, _, x0, _ = self._target.window
        out = self._out[y0: y0 + self.rgb.shape[0], x0: x0 + self.rgb.shape[1]]
        render_box(self, box, out, self._detail_state)

    def _mode(self, mode: str) -> bool:
        check_choice(mode, "mode", MODES)
        if mode == "deweather":
            if self.transfer:
                raise InputError("mode", "'weather' for a weathering-transfer session", mode)
            self._ensure_deweather()
        return mode == "weather"

    def set_amount(self, amount: float, *, mode: str = "weather", brush: object = None
                   ) -> np.ndarray:
        """De/weather the whole region by ``amount`` from the initial degrees (§4.1).

        Parameters
        ----------
        amount : float
            Weathering time: 0 leaves the image as it is, 1 takes every pixel
            with K_w = 1 to degree 1 (0 when deweathering).
        mode : 'weather' or 'deweather'
        brush : (H, W) array_like in [0, 1], optional
            A painted K_w per pixel (white = full speed); default 1 everywhere
            but, on a surface of two materials, 0 on the parts read as the
            weathered material apart from the most-weathered spot's (they
            stay as they are).

        Returns
        -------
        (H, W, C) float32 ndarray
            The edited image (a new array).
        """
        weathering = self._mode(mode)
        amount = check_parameters(SPEC, {"amount": amount})["amount"]
        # Two materials: the amount moves the spot's material and the clean one (K_w = 0 on
        # parts read as weathered apart from the spot: a deck's gaps, a siding's groove and
        # a sunlit face were filled with the clean material when deweathering); a painted
        # K_w reaches them too.
        factor: np.ndarray | float = self._still
        if brush is not None:
            y0, y1, x0, x1 = self._target.window
            factor = as_mask(brush, "brush", shape=self._source.shape)[y0:y1, x0:x1]
        degree = evolve(self.start, self._rate[weathering], factor, amount, weathering,
                        front=self._front)
        self.degree = np.where(self._target.region, degree, 0).astype(np.float32)
        self._render((0, self.rgb.shape[0], 0, self.rgb.shape[1]))
        return self.image

    def dab(self, x: float, y: float, *, radius: float = 100.0, speed: float = 0.25,
            mode: str = "weather", falloff: str = "gaussian") -> tuple[int, int, int, int]:
        """One brush dab at (x, y): de/weather the current state locally (§4.4).

        Parameters
        ----------
        x, y : float
            Centre in image pixels.
        radius : float, > 0
            Brush radius in pixels.
        speed : float in [0, 1]
            Weathering time of one dab at full K_w.
        mode : 'weather' or 'deweather'
        falloff : 'gaussian' or 'constant'
            K_w inside the brush: a Gaussian of sigma radius / 2, or 1.

        Returns
        -------
        (y0, y1, x0, x1)
            The box of image pixels that changed; :attr:`image` has the result.
        """
        weathering = self._mode(mode)
        check_number(x, "x")
        check_number(y, "y")
        radius = check_number(radius, "radius", 0.0, low_open=True)
        speed = check_number(speed, "speed", 0.0, 1.0)
        check_choice(falloff, "falloff", FALLOFFS)
        wy0, wy1, wx0, wx1 = self._target.window
        box, factor = brush_dab((wy1 - wy0, wx1 - wx0), x - wx0, y - wy0, radius, falloff)
        by0, by1, bx0, bx1 = box
        if by1 <= by0 or bx1 <= bx0:
            return (0, 0, 0, 0)
        part = self.degree[by0:by1, bx0:bx1]
        moved = evolve(part, self._rate[weathering][by0:by1, bx0:bx1], factor, speed, weathering,
                       front=self._front)
        part[...] = np.where(self._target.region[by0:by1, bx0:bx1], moved, 0)
        self._render(box)
        return (by0 + wy0, by1 + wy0, bx0 + wx0, bx1 + wx0)

    # -- results -------------------------------------------------------------------------

    def _full(self, window_array: np.ndarray, dtype) -> np.ndarray:
        y0, y1, x0, x1 = self._target.window
        full = np.zeros(self._source.shape[:2], dtype)
        full[y0:y1, x0:x1] = window_array
        return full

    @property
    def image(self) -> np.ndarray:
        """The current edited image, (H, W, C) float32 (a new array; alpha untouched)."""
        return join_alpha(self._out.copy(), self._alpha)

    @property
    def initial_degree(self) -> np.ndarray:
        """The degree map d of the input, (H, W) float32, 0 outside the region."""
        return self._full(self.d0, np.float32)

    def result(self) -> WeatheringResult:
        """The current state as a :class:`WeatheringResult`."""
        return WeatheringResult(self.image, self._full(self.degree, np.float32),
                                self.initial_degree, self._full(self._detail_state, np.int8),
                                self.params, self.seed)
