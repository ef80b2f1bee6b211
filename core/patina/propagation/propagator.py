"""The interactive loop of Fig. 6.2: learn from strokes, estimate, post-process, update."""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import cv2
import numpy as np
import torch

from ..errors import InputError
from ..image import to_rgb
from ..inputs import Scribbles, read_scribbles
from ..progress import Progress, check_progress, report, subrange
from ..specs.propagation import SPEC
from ..validate import (
    as_image,
    check_number,
    check_options,
    check_parameters,
    check_seed,
    join_alpha,
    split_alpha,
)
from . import mobile_sam
from .background import Background
from .colour_model import Palette, fuse_with_colour
from .connectivity import connect_to_strokes
from .encoder import background_label, encoder_maps, pool, resolve_encoder
from .estimate import estimate, network_estimator, superpixel_centres, superpixels
from .features import FeatureCache, FeatureImage
from .graphcut import Fusion, PixelGraph, fuse_labels, soft_masks
from .learning import LearningOptions, learn, learn_head, subsample, update_sample
from .network import PATCH, DeepPropNet, one_thread
from .options import EstimationOptions, FusionOptions, SmoothingOptions

if TYPE_CHECKING:
    from .instant import InstantPropagation
    from .postprocess import Smoother
    from .sparse_control import SparseControlModel

__all__ = ["METHODS", "Propagator", "Segmentation", "as_scribbles"]

METHODS = SPEC["method"].values()
_METHOD = SPEC["method"].default

# Stroke colours come from 8-bit layers: within 1.5 levels per channel they are the same
# stroke colour (a level of rounding on either side, with room for float error), so an
# edited stroke layer keeps its labels' learned rows (§6.2.1).
_SAME_COLOR = 1.5 / 255

# An update whose edited strokes the last network labels right at fewer than this share of
# their pixels is a correction (Propagator._contradicted). On 10 GrabCut-50 images with one
# stroke added, the two whose update (at update_steps) fell far below a fresh fit (F1 -0.29,
# -0.09) had a share of 0.00; the updates that matched a fresh fit had 0.27 and more.
_CONTRADICTED = 0.2


@dataclass(frozen=True)
class Segmentation:
    """Soft region masks from propagated strokes.

    Attributes
    ----------
    probabilities : (H, W, K) ndarray of float32
        Per-pixel label probabilities, each pixel's summing to 1.
    labels : (H, W) ndarray of int32
        The most probable label of each pixel.
    colors : (K, 3) ndarray of float32
        The stroke colour of each label, in label order (a host names and colours
        a layer per label with them).
    alpha : (H, W, 1) ndarray of float32 or None
        The input image's alpha, put on :meth:`label_image` untouched; None for an
        image without alpha.
    seed : int
        The seed used (the drawn one when ``seed=None`` was given).
    """

    probabilities: np.ndarray
    labels: np.ndarray
    colors: np.ndarray
    alpha: np.ndarray | None = None
    seed: int = 0

    @property
    def n_labels(self) -> int:
        return int(self.probabilities.shape[2])

    def mask(self, k: int) -> np.ndarray:
        """Soft mask of label ``k``: (H, W) float32 in [0, 1]."""
        check_number(k, "k", 0, self.n_labels - 1, integer=True)
        return self.probabilities[:, :, k].copy()

    def label_image(self) -> np.ndarray:
        """Each pixel painted with its label's stroke colour, float32.

        (H, W, 3), or (H, W, 4) with the input's alpha when it had one.
        """
        return join_alpha(self.colors[self.labels], self.alpha)


class _Prompt(NamedTuple):
    """The encoder's prompted maps of one stroke set against one background label."""

    strokes: np.ndarray
    background: int
    maps: np.ndarray  # (H, W, K) label probabilities
    lows: dict[int, torch.Tensor]  # each prompted label's low-resolution logits
    colors: np.ndarray  # the labels' stroke colours


class _Prompting(NamedTuple):
    """A :class:`_Prompt` being made beside the learning (:mod:`.background`)."""

    strokes: np.ndarray
    background: int
    work: Background


def _prompted_for(prompt: _Prompt | _Prompting | None, strokes: np.ndarray,
                  background: int) -> bool:
    """Whether ``prompt`` is (or will be) of these strokes against this background."""
    return (prompt is not None and prompt.background == background
            and np.array_equal(prompt.strokes, strokes))


# segment()'s peak resident memory above the process's before it (superpixel cut and band,
# fusion grid): 1,500 B per pixel at 512², 700 at 1024² (whose fusion runs on a reduced grid).
WORKING_SET_BYTES_PER_PIXEL = 1500


def as_scribbles(scribbles: object, shape: tuple[int, int]) -> Scribbles:
    """Validate ``scribbles`` for an image of ``shape`` (a Scribbles, or an RGBA layer or path)."""
    if not isinstance(scribbles, Scribbles):
        if scribbles is None:
            raise InputError("scribbles", "a Scribbles or an RGBA stroke layer", None)
        scribbles = read_scribbles(strokes=scribbles)
    labels = np.asarray(scribbles.labels)
    if not np.issubdtype(labels.dtype, np.integer):
        raise InputError("scribbles", "integer labels (Scribbles.from_labels makes them)",
                         labels)
    if labels.shape != tuple(shape):
        raise InputError("scribbles", f"strokes of the image's size {shape[1]} x {shape[0]}",
                         f"{labels.shape[1]} x {labels.shape[0]}" if labels.ndim == 2 else labels)
    k = len(scribbles.colors)
    counts = np.bincount(labels[labels >= 0].ravel(), minlength=k) if (labels >= 0).any() else []
    if k == 0 or len(counts) == 0:
        raise InputError("scribbles", "at least one stroke pixel", "no stroke")
    if labels.min() < -1 or len(counts) > k or np.any(np.asarray(counts) == 0):
        raise InputError("scribbles", f"labels -1..{k - 1}, each with a stroke pixel",
                         f"labels {sorted(set(np.unique(labels).tolist()))}")
    return scribbles


def _device(device: str | torch.device) -> torch.device:
    expected = '"auto", "cpu", "cuda" or a torch device'
    if not isinstance(device, str | torch.device):
        raise InputError("device", expected, device)
    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    try:
        chosen = torch.device(device)
    except (RuntimeError, TypeError):
        raise InputError("device", expected, device) from None
    if chosen.type == "cuda" and not torch.cuda.is_available():
        raise InputError("device", '"cpu" or "auto" (this torch sees no CUDA GPU)', device)
    if chosen.type not in ("cpu", "cuda", "mps") or (
            chosen.type == "mps" and not torch.backends.mps.is_available()):
        raise InputError("device", expected + " this machine has", device)
    return chosen


class Propagator:
    """Edit propagation of one image, kept between stroke edits (Fig. 6.2).

    Parameters
    ----------
    image : array_like, (H, W) or (H, W, C)
        Grey, RGB or RGBA, at least 9 x 9. Alpha takes no part in the
        propagation; :meth:`predict`'s result carries it.
    method : {"deepprop", "ip", "scm"}
        The thesis's DNN, or its baselines: Instant Propagation (Li et al. 2010)
        or the Sparse Control Model (Xu et al. 2013, :mod:`.sparse_control`).
    seed : int or None, default 0
        Seeds subsampling and initialisation: the same calls give the same result.
        None draws a fresh seed (docs/api.md), kept in :attr:`seed`.
    device : str
        "auto" (CUDA when torch sees it, else CPU), "cpu", "cuda", ...
    estimation : EstimationOptions, optional
        How the maps are estimated (superpixels, the baselines' weights).
    smoothing : SmoothingOptions, optional
        The thesis's post-processing (Eq. 6.15), used when ``fusion.refine`` is off.
    fusion : FusionOptions, optional
        The graph-cut fusion with the image's edges (:mod:`.graphcut`; not in
        the thesis).
    learning : LearningOptions, optional
        Algorithm 2's parameters.

    Each is checked when it is made and defaults to its class's defaults (those of
    :data:`patina.specs.propagation.SPEC` and ``LEARNING``); the instance keeps them
    as attributes of the same names; :attr:`encoder` is ``fusion.encoder`` resolved for
    this image ("mobile_sam" or None). The pipeline of :meth:`predict` reads as its
    steps: :meth:`estimate` (``estimation``), then :meth:`_fuse` (``fusion``) or
    :meth:`_smooth` (``smoothing``).

    Raises
    ------
    InputError
        A bad image (NaN, smaller than the 9 x 9 patch, wrong channels) or option.
    """

    def __init__(self, image: object, *, method: str = _METHOD, seed: int | None = 0,
                 device: str = "auto", estimation: EstimationOptions | None = None,
                 smoothing: SmoothingOptions | None = None,
                 fusion: FusionOptions | None = None,
                 learning: LearningOptions | None = None):
        # Measured peak of segment() at its defaults: about 1.5 kB per pixel (features,
        # superpixels, graph cut, smoothing), so refuse up front what cannot fit.
        colour, alpha = split_alpha(as_image(image, "image", channels=(1, 3, 4),
                                             min_size=PATCH,
                                             working_set=WORKING_SET_BYTES_PER_PIXEL))
        self.image = np.ascontiguousarray(colour)
        self.alpha = None if alpha is None else np.ascontiguousarray(alpha)
        self.method = check_parameters(SPEC, {"method": method})["method"]
        self.seed = check_seed(seed)
        self.device = _device(device)
        self.estimation = check_options(EstimationOptions, estimation, "estimation")
        self.smoothing = check_options(SmoothingOptions, smoothing, "smoothing")
        self.fusion = check_options(FusionOptions, fusion, "fusion")
        self.learning = check_options(LearningOptions, learning, "learning")
        # The encoder in use ("mobile_sam" or None): fusion.encoder resolved for this image.
        self.encoder = resolve_encoder(self.fusion.encoder, self.image.shape[:2])
        self._embedding = None
        self._encoding: Background | None = None  # the encoder's pass while it runs
        self._encoded: _Prompt | None = None  # the last prompt's
        self._prompting: _Prompting | None = None  # the next, while it runs
        self.scribbles: Scribbles | None = None
        self.net: DeepPropNet | None = None
        self._net_colors = np.zeros((0, 3), np.float32)
        self.model: InstantPropagation | SparseControlModel | None = None
        self.epochs: list[int] = []
        self._features: FeatureImage | None = None
        self._segments: np.ndarray | None = None
        self._centres: np.ndarray | None = None
        self._smoother: Smoother | None = None
        self._graph: PixelGraph | None = None
        self._palette: Palette | None = None
        self._cache: FeatureCache | None = None
        self._fusion: Fusion | None = None  # the last fusion, which an update's reuses
        self._fused_with: tuple | None = None  # its options; None once the network changed
        self._omega = (np.zeros(0, np.int64), np.zeros(0, np.int64))
        # What the last fit or update trained: "fit" (from scratch), "head", "correction"
        # or "whole" (see update).
        self.trained = ""

    @property
    def shape(self) -> tuple[int, int]:
        return self.image.shape[:2]

    @property
    def features(self) -> FeatureImage:
        if self._features is None:
            self._features = FeatureImage(self.image, self.device)
        return self._features

    @property
    def segments(self) -> np.ndarray | None:
        """SLIC superpixels of the image (computed once), or None in full-resolution mode."""
        if self._segments is None and self.estimation.superpixel_fraction is not None:
            # Above fusion_pixels SLIC runs on the fusion's grid (superpixels of a side of
            # ten or more pixels lose little there) and its labels are scaled back.
            small = superpixels(self._to_fusion(self.image, cv2.INTER_AREA),
                                self.estimation.superpixel_fraction / self.fusion_scale ** 2)
            self._segments = small if self.fusion_scale == 1.0 else cv2.resize(
                small, self.shape[::-1], interpolation=cv2.INTER_NEAREST)
        return self._segments

    @property
    def smoother(self) -> Smoother:
        """The post-processing system for this image (built once)."""
        if self._smoother is None:
            from .postprocess import Smoother  # scipy.sparse.linalg: 0.3 s of a CLI start

            self._smoother = Smoother(self.image, self.smoothing.lam)
        return self._smoother

    @property
    def fusion_scale(self) -> float:
        """The size of the fusion's grid relative to the image's (1 up to ``fusion_pixels``)."""
        h, w = self.shape
        return min(1.0, float(np.sqrt(self.fusion.fusion_pixels / (h * w))))

    def _to_fusion(self, array: np.ndarray, interpolation: int) -> np.ndarray:
        if self.fusion_scale == 1.0:
            return array
        h, w = self.shape
        size = (max(1, round(w * self.fusion_scale)), max(1, round(h * self.fusion_scale)))
        return cv2.resize(array, size, interpolation=interpolation).reshape(
            size[1], size[0], *array.shape[2:])

    @property
    def graph(self) -> PixelGraph:
        """The fusion's pixel graph for this image (built once, at the fusion's size)."""
        if self._graph is None:
            self._graph = PixelGraph.from_image(self._to_fusion(self.image, cv2.INTER_AREA))
        return self._graph

    @property
    def palette(self) -> Palette:
        """The colour models' quantised colours of this image (made once, at the fusion's size)."""
        if self._palette is None:
            self._palette = Palette.from_image(self._to_fusion(self.image, cv2.INTER_AREA))
        return self._palette

    @property
    def seam_gap(self) -> int:
        """The fusion's connectivity gap (:mod:`.connectivity`): half a superpixel's side on
        the fusion's grid, so seams narrower than a superpixel cut no region off (0 without
        superpixels)."""
        return self._half_superpixel(int(np.prod(self.graph.shape)))

    def _half_superpixel(self, pixels: int) -> int:
        """Half a superpixel's side on a grid of ``pixels`` (0 without superpixels)."""
        if self.segments is None:
            return 0
        return round(0.5 * np.sqrt(pixels / (int(self.segments.max()) + 1)))

    @property
    def embedding(self) -> mobile_sam.Embedding | None:
        """The encoder's output for this image (computed once; None without an encoder).

        May be set to one computed before for this image (a host's cache)."""
        if self.encoder is None:
            return None
        if self._embedding is None:
            self._encode(None)
        return self._embedding

    @property
    def _encoded_fusion(self) -> bool:
        """Whether predict() fuses with the encoder's masks."""
        return self.fusion.refine and self.encoder is not None and self.fusion.encoder_weight > 0

    def _start_encoding(self) -> None:
        """The encoder's pass on a thread of its own (:mod:`.background`) while the network
        learns, which it does not need: started when the first strokes arrive."""
        if self._encoded_fusion and self._embedding is None and self._encoding is None:
            self._encoding = self._encoder_pass()

    @contextmanager
    def _cancelling(self) -> Iterator[None]:
        """A call that fails (:class:`patina.Cancelled`, an error) cancels the work started
        beside it: a cancelled Segment leaves no encoder running."""
        try:
            yield
        except BaseException:
            for work in (self._encoding, self._prompting and self._prompting.work):
                if work is not None:
                    work.cancel()
            self._encoding = self._prompting = None
            raise

    def _encoder_pass(self) -> Background:
        rgb = to_rgb(self.image)
        # Unpadded (square=False): on the 50 GrabCut images, MobileSAM prompted from
        # scribbles_set1 scored F1 0.940 against the square's 0.918 (robot strokes: 0.859
        # and 0.858), its pass 1.66 s against 2.49 s (benchmarks' ablation).
        return Background(functools.partial(mobile_sam.encode, square=False), rgb,
                          self.device, self.fusion.encoder_size)

    def _encode(self, progress: Progress) -> None:
        """The encoder's pass on this image, :meth:`_start_encoding`'s or one started now
        (seconds on a CPU: reported as it goes, and cancelled with the caller)."""
        encoding, self._encoding = self._encoding or self._encoder_pass(), None
        self._embedding = encoding.result(progress)

    @embedding.setter
    def embedding(self, value: mobile_sam.Embedding) -> None:
        if not isinstance(value, mobile_sam.Embedding) or value.shape != self.shape:
            raise InputError("embedding", f"a mobile_sam.Embedding of an image of shape "
                             f"{self.shape}", value)
        if self._encoding is not None:
            self._encoding.cancel()
            self._encoding = None
        self._embedding = value
        self._encoded = self._prompting = None

    def encoder_maps(self, z: np.ndarray) -> np.ndarray:
        """The encoder's maps from the current strokes, the background as ``z``'s border
        gives it (:mod:`.encoder`; prompted once per stroke set)."""
        strokes = self.scribbles.labels
        background = background_label(z)
        early, self._prompting = self._prompting, None
        if not _prompted_for(self._encoded, strokes, background):
            self._encoded = (early.work.result() if _prompted_for(early, strokes, background)
                             else self._prompts(background)())
        return self._encoded.maps

    def _prompts(self, background: int) -> Callable[..., _Prompt]:
        """The encoder's prompting of the current strokes against ``background``: a
        function (of a ``progress`` it ignores: 0.1-0.2 s) that gives the :class:`_Prompt`
        that ``_encoded`` keeps. An edit of the same labels goes on from their last prompts'
        logits (one decoder pass per label instead of two,
        :func:`.mobile_sam.prompted_logits`)."""
        strokes, colors = self.scribbles.labels.copy(), self.scribbles.colors.copy()
        last, embedding = self._encoded, self.embedding
        same = (last is not None and last.background == background
                and len(last.colors) == len(colors)
                and _matching(colors, last.colors) == list(range(len(colors))))
        previous = last.lows if same else None

        def prompt(progress: Progress = None) -> _Prompt:
            maps, lows = encoder_maps(embedding, strokes, len(colors), background, previous)
            return _Prompt(strokes, background, maps, lows, colors)

        return prompt

    def _start_prompts(self) -> None:
        """An update's prompted maps on a thread of its own while the network relearns
        (:mod:`.background`; a decoder pass per label, 0.1 s at 620 x 413 on one core).
        They depend on the strokes and on the background label, which the network
        gives after its learning: prompted here with the last one's, which an update
        seldom changes (:meth:`encoder_maps` prompts again when it did)."""
        last = self._encoded
        if not self._encoded_fusion or self._embedding is None or last is None:
            return
        strokes = self.scribbles.labels
        if last.background < self.scribbles.n_labels and not np.array_equal(last.strokes,
                                                                             strokes):
            self._prompting = _Prompting(strokes.copy(), last.background,
                                         Background(self._prompts(last.background)))

    def _fuse(self, z: np.ndarray, progress: Progress) -> np.ndarray:
        """Graph-cut labels from the maps (:mod:`.graphcut`), made soft masks at full size."""
        strokes = self.scribbles.labels
        options = self.fusion
        made_with = (options.smoothness, options.colour_iterations, options.grabcut_iterations,
                     options.network_weight, self.encoder, options.encoder_weight)
        # The encoder's masks join the data term and give GrabCut's start its labels.
        encoded = self._encoded_fusion
        if encoded:
            if self._embedding is None:  # the first fusion on this image pays the pass
                self._encode(subrange(progress, 0.0, 0.5))
                progress = subrange(progress, 0.5, 1.0)
            z = pool(z, self.encoder_maps(z), options.encoder_weight)
        if self._fusion is None or self._fused_with != made_with:
            # A predict() with nothing changed since the last one keeps its labels: the
            # colour models' alternation, resumed, would move them on (colour_model).
            segments = self.segments
            small = self._to_fusion(strokes, cv2.INTER_NEAREST)
            grid = functools.partial(fuse_labels, strokes=small, graph=self.graph,
                                     smoothness=options.smoothness)
            fuse = grid if segments is None else functools.partial(
                grid, segments=self._to_fusion(segments, cv2.INTER_NEAREST))
            # GrabCut's start on the pixel grid (on the superpixels it scored F1 0.867 against
            # 0.886 on GrabCut-50, benchmarks' ablation); with more labels a grid cut is 2 K
            # max-flows, the superpixels' a fraction of one.
            self._fusion = fuse_with_colour(self.palette, self._to_fusion(z, cv2.INTER_AREA),
                                            small, fuse, iterations=options.colour_iterations,
                                            network_weight=options.network_weight,
                                            start=grid if z.shape[2] == 2 else fuse,
                                            start_iterations=options.grabcut_iterations,
                                            start_from_maps=encoded,
                                            previous=self._fusion,
                                            rng=np.random.default_rng(self.seed),
                                            progress=progress)
            self._fused_with = made_with
        # The cached fusion keeps the cut's own labels, which an update's cut resumes from.
        labels = connect_to_strokes(self._fusion.labels, self._fusion.strokes, z.shape[2],
                                    gap=self.seam_gap)
        if self.fusion_scale < 1.0:
            labels = cv2.resize(labels, self.shape[::-1], interpolation=cv2.INTER_NEAREST)
            labels = np.where(strokes >= 0, strokes, labels)
        # The masks' guided filter also smooths the steps of labels scaled back.
        radius = max(2, round(2 / self.fusion_scale))
        return soft_masks(self.image, labels, z.shape[2], radius=radius)

    def _generators(self) -> None:
        self._rng = np.random.default_rng(self.seed)
        self._torch = torch.Generator().manual_seed(self.seed)

    def fit(self, scribbles: object, progress: Progress = None) -> Propagator:
        """Learn from ``scribbles`` from scratch (Algorithm 2).

        Parameters
        ----------
        scribbles : Scribbles, (H, W, 4) array_like or path
            Strokes of the image's size.

        Raises
        ------
        InputError
            No stroke, strokes of another size.
        """
        check_progress(progress)
        scribbles = as_scribbles(scribbles, self.shape)
        self._generators()
        self.net = None
        self._fusion = None
        self._encoded = None  # prompted afresh too, not from an earlier stroke set's logits
        with self._cancelling():
            self._train(scribbles, [None] * scribbles.n_labels, progress)
        return self

    def update(self, scribbles: object, progress: Progress = None) -> Propagator:
        """Learn from edited strokes, starting from the learned parameters (§6.2.1).

        Labels are matched to the previous ones by stroke colour: rows of the label
        estimator of labels that are gone are deleted, labels that are new get
        freshly initialised rows, and training continues from there. By default
        (``LearningOptions.update="head"``) only the combiner and the label
        estimator train, on the edited stroke pixels plus a replay of the last
        training pixels, from the feature extractors' cached outputs; the next
        :meth:`predict` reuses those outputs at the superpixel centres and the
        last fusion away from the superpixels whose label changed. Tens of
        milliseconds of learning on a CPU instead of seconds; ``update="whole"``
        retrains the whole network as the thesis does.

        An edit that the network contradicts (it gives most of the edited stroke
        pixels of known labels another label: a correction) trains the head with
        a larger budget and step (``LearningOptions.correction_steps``,
        ``correction_rate``); with ``update="whole"`` such an edit starts over as
        :meth:`fit` does.
        :attr:`trained` says which it was ("head", "correction", "whole" or "fit").
        """
        check_progress(progress)
        if self.scribbles is None:
            return self.fit(scribbles, progress)
        scribbles = as_scribbles(scribbles, self.shape)
        # The rows of the label estimator belong to the colours it was last trained on.
        old = self._net_colors if self.net is not None else np.zeros((0, 3), np.float32)
        keep = _matching(scribbles.colors, old)
        previous = self.scribbles.colors
        if _matching(scribbles.colors, previous) != list(range(len(previous))):
            self._fusion = None  # labels renumbered: the last fusion's are not these
        with self._cancelling():
            self._train(scribbles, keep, progress)
        return self

    def _train(self, scribbles: Scribbles, keep: list[int | None], progress: Progress) -> None:
        self._fused_with = None  # the maps will change: the next predict() fuses again
        k = scribbles.n_labels
        previous = self.scribbles
        self.scribbles = scribbles
        self.epochs = []
        self.trained = "fit"
        if k == 1:  # one label: nothing to learn, every pixel takes it
            report(progress, 1.0, "one label")
            return
        self._start_encoding()
        self._start_prompts()
        if self.method in ("ip", "scm"):  # fitted to all stroke pixels (centres drawn from them)
            index = np.flatnonzero(scribbles.labels.ravel() >= 0)
            targets = scribbles.labels.ravel()[index]
            weights = (self.estimation.sigma_c, self.estimation.sigma_s)
            # The baselines' scipy.optimize: 0.3-0.5 s of every CLI start, for them only.
            from .instant import InstantPropagation
            from .sparse_control import SparseControlModel

            if self.method == "ip":
                self.model = InstantPropagation(self.image, *weights).fit(
                    index, targets, k, self._rng)
            else:
                self.model = SparseControlModel(self.image, *weights).fit(
                    index, targets, k, self._rng, progress=progress)
            report(progress, 1.0, "fitted")
            return
        warm = self.net is not None and any(row is not None for row in keep)
        head = warm and self.learning.update == "head" and self._cache is not None
        if warm:
            # Omega' is numbered as the network's rows were, the last strokes as their
            # colours: both renumbered to the new labels (-1 for labels that are gone).
            before = _renumbering(_matching(scribbles.colors, previous.colors),
                                  len(previous.colors))[previous.labels]
        if head:
            rows = _renumbering(keep, len(self._net_colors))
            index, targets = update_sample(scribbles.labels, before, self._omega[0],
                                           rows[self._omega[1]], self.learning, self._rng)
        correction = warm and self._cache is not None and self._contradicted(
            scribbles.labels, before, keep, index if head else None)
        if correction and not head:
            # The edit marks as a known label pixels the network gives another one, and
            # the thesis's warm whole-network update stays where the network was (on
            # GrabCut-50, F1 0.48 against a fresh fit's 0.77): start over, as fit() does.
            self._generators()
            self._fusion = None
            warm = correction = False
        if warm:
            self.net.resize_labels(keep, self._torch)
            self.trained = "correction" if correction else "head" if head else "whole"
        else:
            self.net = DeepPropNet(self.image.shape[2], k, self._torch,
                                   self.learning.init).to(self.device)
        if head:
            # A correction goes on from the learned parameters too, as §6.2.1 has it, with
            # a larger budget and step (LearningOptions.correction_steps): starting over
            # took 0.9 of the first run's time in GIMP. Algorithm 2's two stages on the
            # head (visual path first) scored higher on GrabCut-50's corrections (F1 0.832
            # against 0.806, 3 seeds) but relabelled the unstroked parts of the hosts
            # benchmark's scene (pixels labelled as a fresh fit: 0.905 against 0.964).
            self.epochs = learn_head(self.net, self._cache, index, targets, self.learning,
                                     self._torch, correction=correction, progress=progress)
        else:
            index, targets = subsample(scribbles.labels, self.learning.fraction,
                                       self.learning.min_per_label, self.learning.max_samples,
                                       self._rng, self.learning.balanced)
            self.epochs = learn(self.net, self.features, index, targets, self.learning,
                                self._torch, warm=warm, progress=progress)
            # The feature extractors changed: their cached outputs are stale. An update
            # replays Omega', so its features are cached now, in one pass.
            self._cache = FeatureCache(self.net, self.features)
            self._cache(index)
        self._omega = (index, targets)
        self._net_colors = scribbles.colors.copy()

    def _contradicted(self, labels: np.ndarray, before: np.ndarray, keep: list[int | None],
                      among: np.ndarray | None = None) -> bool:
        """Whether the network, as last trained, gives fewer than ``_CONTRADICTED`` of the
        edited stroke pixels (``labels`` where they differ from ``before``) of labels it
        knows their new label (``keep``: each new label's row).

        ``among`` (flat indices) limits the check to those pixels: the update's Omega',
        whose edited pixels are a sample of them whose features its learning needs anyway.
        """
        rows = np.array([-1 if row is None else row for row in keep] + [-1])
        flat = labels.ravel()
        edited = (flat >= 0) & (flat != before.ravel()) & (rows[flat] >= 0)
        edited = np.flatnonzero(edited) if among is None else among[edited[among]]
        if not len(edited):
            return False
        # At most max_samples / 2 of them, as many as update_sample draws.
        edited = edited[np.linspace(0, len(edited) - 1, min(
            len(edited), self.learning.max_samples // 2)).round().astype(np.int64)]
        with torch.no_grad(), one_thread(self.device):
            given = self.net.head(*self._cache(edited)).argmax(dim=1).cpu().numpy()
        return float(np.mean(given == rows[flat[edited]])) < _CONTRADICTED

    def estimate(self, progress: Progress = None) -> np.ndarray:
        """Z: the estimated probability maps before post-processing, (H, W, K) float32."""
        if self.scribbles is None:
            raise InputError("Propagator", "fit(scribbles) before estimating", "no strokes yet")
        h, w = self.shape
        if self.scribbles.n_labels == 1:
            return np.ones((h, w, 1), dtype=np.float32)
        if self.method in ("ip", "scm"):
            predict = self.model
        else:
            # Superpixel centres are the same pixels on every estimate: cache their features.
            predict = network_estimator(self.net, self.features,
                                        None if self.segments is None else self._cache)
        if self.segments is not None and self._centres is None:
            self._centres = superpixel_centres(self.segments)
        return estimate(predict, (h, w), self.segments, centres=self._centres, progress=progress)

    def predict(self, progress: Progress = None) -> Segmentation:
        """Estimate the probability maps, then fuse them with the image's edges (or,
        with ``fusion.refine`` off, post-process them with Eq. 6.15, §6.3).

        Returns
        -------
        Segmentation
        """
        check_progress(progress)
        with self._cancelling():
            z = self.estimate(subrange(progress, 0.0, 0.4))
            k = z.shape[2]
            if self.fusion.refine and k > 1:
                z = self._fuse(z, subrange(progress, 0.4, 0.9))
            elif self.smoothing.postprocess and k > 1:
                # Eq. 6.15's z_i on the stroke pixels is the stroke's own label (the thesis
                # leaves z there to the estimate, whose superpixel can be another label's
                # when a thin stroke crosses it off its centre).
                strokes = self.scribbles.labels
                z = z.copy()
                z[strokes >= 0] = np.eye(k, dtype=z.dtype)[strokes[strokes >= 0]]
                z = self._smooth(z, subrange(progress, 0.4, 1.0))
            labels = _most_probable(z)
            if not self.fusion.refine and self.smoothing.connected and k > 1:
                z, labels = self._connected(z, labels)
        report(progress, 1.0, "done")
        return Segmentation(z.astype(np.float32), labels,
                            self.scribbles.colors.copy(),
                            None if self.alpha is None else self.alpha.copy(), self.seed)

    def _connected(self, z: np.ndarray, labels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``z`` (and its most probable ``labels``) whose labels keep the strokes and hold no
        region cut off from their label's strokes (:func:`.connectivity.connect_to_strokes`,
        as the fusion's).

        The network labels patches of clutter like the object they resemble, far from any of
        its strokes; those regions go to their neighbours' label, as the fusion's do
        (not in the thesis: on GrabCut-50, DeepProp alone scored F1 0.8438 and 0.8352 with
        it against 0.8135 and 0.8057 without, with scribbles_set1 and the robot's strokes;
        cv2.grabCut 0.7801 and 0.8105). A changed pixel swaps its old and new label's
        probabilities, so that its maps stay a distribution and their maximum its label.
        """
        strokes = self.scribbles.labels
        wanted = np.where(strokes >= 0, strokes, labels)
        # The fusion's seam_gap, at full resolution.
        wanted = connect_to_strokes(wanted, strokes, z.shape[2],
                                    gap=self._half_superpixel(labels.size))
        changed = wanted != labels
        if not changed.any():
            return z, labels
        z = z.copy()
        rows = z[changed]
        index = np.arange(len(rows))
        old, new = labels[changed], wanted[changed]
        rows[index, old], rows[index, new] = rows[index, new], rows[index, old]
        z[changed] = rows
        return z, _most_probable(z)

    def _smooth(self, z: np.ndarray, progress: Progress) -> np.ndarray:
        """Eq. 6.15 on probability maps, renormalised to sum 1."""
        # The system is linear and every z_i sums to 1, so the K maps of U sum to 1
        # too: solve K - 1 of them and take the last as the rest.
        u = self.smoother.solve(z[:, :, :-1], progress=progress)
        z = np.clip(np.concatenate([u, 1.0 - u.sum(axis=2, keepdims=True)], axis=2), 0.0, 1.0)
        return z / np.maximum(z.sum(axis=2, keepdims=True), 1e-6)


def _most_probable(z: np.ndarray) -> np.ndarray:
    """``np.argmax(z, axis=2)`` as int32 (the first of equal maxima), by a running maximum
    over the K maps: the same labels, where numpy's argmax along a short last axis took
    4 ms on a 620 x 413 image, on every predict()."""
    labels = np.zeros(z.shape[:2], np.int32)
    best = z[:, :, 0]
    for k in range(1, z.shape[2]):
        higher = z[:, :, k] > best
        labels[higher] = k
        best = np.where(higher, z[:, :, k], best)
    return labels


def _matching(colors: np.ndarray, old: np.ndarray) -> list[int | None]:
    """For each colour, the index of the same stroke colour in ``old`` (or None)."""
    keep = []
    for color in colors:
        match = np.flatnonzero(np.max(np.abs(old - color), axis=1) <= _SAME_COLOR)
        keep.append(int(match[0]) if len(match) else None)
    return keep


def _renumbering(keep: list[int | None], count: int) -> np.ndarray:
    """Old label -> new label (-1 for gone; the extra last entry maps -1 to -1)."""
    renumber = np.full(count + 1, -1, np.int64)
    for new, row in enumerate(keep):
        if row is not None:
            renumber[row] = new
    return renumber

