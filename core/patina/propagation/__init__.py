"""Edit propagation with deep features: DeepProp (thesis chapter 6) and its baselines.

- :mod:`.network`: the DNN of §6.1; :mod:`.features`: its patch and coordinate inputs.
- :mod:`.learning`: Algorithm 2 (two-stage mini-batch Adam, stopping rule).
- :mod:`.estimate`: SLIC superpixels and probability maps (§6.3.1).
- :mod:`.postprocess`: Eq. 6.15-6.16 with Levin affinities, solved with scipy.
- :mod:`.graphcut`: the maps fused with the image's edges in a graph cut (added; the default),
  with :mod:`.colour_model` (the labels' colour models, its second data term),
  :mod:`.connectivity` (each label's regions connected to its strokes) and
  :mod:`.maxflow` (Boykov and Kolmogorov's minimum cut).
- :mod:`.encoder`: a learned encoder's stroke-prompted masks in the fusion's data term
  (added), :mod:`.mobile_sam` the encoder (MobileSAM in plain torch, packaged weights).
- :mod:`.instant`: Instant Propagation (Li et al. 2010), a baseline.
- :mod:`.sparse_control`: the Sparse Control Model (Xu et al. 2013), the other baseline.
- :mod:`.propagator`: :class:`Propagator`, the interactive fit/update/predict loop, with
  :mod:`.background` (the encoder's pass and prompts run beside the network's learning).
- :mod:`.options`: its options, one frozen dataclass per step (:class:`EstimationOptions`,
  :class:`SmoothingOptions`, :class:`FusionOptions`; Algorithm 2's :class:`LearningOptions`).
- :mod:`.applications`: :func:`segment`, :func:`colorize`, :func:`recolor`, :func:`tone`.
"""

from .applications import colorize, propagate_values, recolor, segment, tone
from .learning import LearningOptions
from .options import EstimationOptions, FusionOptions, SmoothingOptions
from .propagator import Propagator, Segmentation

__all__ = ["EstimationOptions", "FusionOptions", "LearningOptions", "Propagator", "Segmentation",
           "SmoothingOptions", "colorize", "propagate_values", "recolor", "segment", "tone"]
