"""A learned image encoder's prompted masks as a data term of the fusion (not in the thesis).

The thesis's last chapter names data-driven features as DeepProp's way forward. Here
MobileSAM (:mod:`.mobile_sam`) is prompted from the user's strokes as a retoucher would
prompt it: each label's strokes give 10 points by farthest-point sampling
(:func:`.mobile_sam.stroke_points`), positive for the label and negative for the others,
and a second prediction refines the first one's logits. With K labels, each label but
the background (the one the network gives most of the image's border,
as GrabCut's start chooses it) is prompted against the rest; the background's
logit is 0, and the maps are the soft-max of the logits (for two labels, the foreground's
sigmoid). These maps are pooled with the network's (a product of powers, so that in the
fusion's -ln p data term they add with their own weight, ``encoder_weight``), and the
pooled maps take the network's place in :mod:`.colour_model`'s fusion: GrabCut's start,
the colour models' cuts and their network term.
"""

from __future__ import annotations

import numpy as np
import torch

from ..errors import InputError
from . import mobile_sam
from .colour_model import _background

__all__ = ["AUTO_MIN_SIDE", "background_label", "encoder_maps", "pool", "resolve_encoder"]

background_label = _background

# "auto" leaves images whose longer side is under this out: the encoder's input is 1024
# (a 4x upscale and more below 256), and its pass (3.3 s on 2 cores) would outweigh a small
# image's whole fit.
AUTO_MIN_SIDE = 256


def resolve_encoder(encoder: str, shape: tuple[int, int]) -> str | None:
    """``"mobile_sam"`` or None for ``FusionOptions.encoder`` (a checked choice of
    :data:`patina.specs.propagation.SPEC`) on an image of ``shape``: ``"auto"`` is MobileSAM
    when its weights are installed and the image's longer side is at least ``AUTO_MIN_SIDE``.

    Raises
    ------
    InputError
        ``"mobile_sam"`` without its weights' package.
    """
    if encoder == "auto":
        return ("mobile_sam" if mobile_sam.available() and max(shape) >= AUTO_MIN_SIDE
                else None)
    if encoder == "mobile_sam":
        if not mobile_sam.available():
            raise InputError("encoder", f'"auto" or "none" (MobileSAM\'s weights, '
                             f'{mobile_sam.WEIGHTS_PACKAGE}, are not installed)', encoder)
        return encoder
    return None


def encoder_maps(embedding: mobile_sam.Embedding, strokes: np.ndarray, k: int,
                 background: int, previous: dict[int, torch.Tensor] | None = None
                 ) -> tuple[np.ndarray, dict[int, torch.Tensor]]:
    """(H, W, K) float32 label probabilities from MobileSAM prompted by the strokes, and
    each prompted label's low-resolution logits.

    ``previous``: those of the same labels before an edit of the strokes, from which each
    label's prompt goes on (:func:`.mobile_sam.prompted_logits`).
    """
    previous = previous or {}
    logits = np.zeros((*embedding.shape, k), np.float32)
    lows = {}
    for label in range(k):
        if label != background:
            logits[:, :, label], lows[label] = mobile_sam.prompted_logits(
                embedding, strokes, label, previous=previous.get(label))
    logits -= logits.max(axis=2, keepdims=True)
    maps = np.exp(logits)
    return maps / maps.sum(axis=2, keepdims=True), lows


def pool(network: np.ndarray, encoder: np.ndarray, weight: float) -> np.ndarray:
    """network * encoder ** weight, normalised per pixel (float32): in -ln p the encoder's
    term adds to the network's with ``weight`` (maps clipped at 1e-4, the fusion's floor)."""
    floor = np.float32(1e-4)
    log = np.log(np.maximum(network, floor)) + np.float32(weight) * np.log(
        np.maximum(encoder, floor))
    log -= log.max(axis=2, keepdims=True)
    maps = np.exp(log)
    return (maps / maps.sum(axis=2, keepdims=True)).astype(np.float32)
