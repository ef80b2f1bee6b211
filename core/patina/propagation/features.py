"""The DNN's input features x_i = [p_i, s_i] (§6.1): 9 x 9 patches and pixel coordinates."""

from __future__ import annotations

import numpy as np
import torch

from .network import PATCH, one_thread

__all__ = ["FeatureCache", "FeatureImage", "extract"]

# Pixels per forward pass: 256 ran a fifth to a third faster on a CPU than 8192, whose first
# convolution's output, 340 MB, left the caches (the same values).
CHUNK = 256


class FeatureImage:
    """An image prepared for patch lookups on a torch device.

    Parameters
    ----------
    image : (H, W, c) ndarray of float32
        Values in [0, 1] (the thesis's normalisation); c is 1 or 3.
    device : torch.device
        Where the patches are built.

    Notes
    -----
    Patches at the border read the image mirrored (reflect padding), so
    every pixel has a full 9 x 9 patch.
    """

    def __init__(self, image: np.ndarray, device: torch.device):
        self.height, self.width, self.channels = image.shape
        r = PATCH // 2
        padded = np.pad(image, ((r, r), (r, r), (0, 0)), mode="reflect")
        # Kept (H, W, c): a gather of patches is then (N, 9, 9, c) contiguous, the
        # channels-last layout the network's convolutions take (network.py).
        self.padded = torch.from_numpy(np.ascontiguousarray(padded)).to(device)
        self.device = device
        offsets = torch.arange(PATCH, device=device)
        self._dy = offsets.view(1, PATCH, 1)
        self._dx = offsets.view(1, 1, PATCH)

    def patches(self, index: np.ndarray) -> torch.Tensor:
        """p_i at flat pixel indices ``index`` (N,): (N, c, 9, 9) float32, channels-last."""
        flat = torch.as_tensor(np.asarray(index, dtype=np.int64), device=self.device)
        ys = (flat // self.width).view(-1, 1, 1) + self._dy
        xs = (flat % self.width).view(-1, 1, 1) + self._dx
        return self.padded[ys, xs].permute(0, 3, 1, 2)

    def coords(self, index: np.ndarray) -> torch.Tensor:
        """s_i at flat pixel indices: (N, 2) float32 (x, y), each normalised to [0, 1]."""
        flat = torch.as_tensor(np.asarray(index, dtype=np.int64), device=self.device)
        x = (flat % self.width).float() / max(self.width - 1, 1)
        y = (flat // self.width).float() / max(self.height - 1, 1)
        return torch.stack([x, y], dim=1)


def extract(net, features: FeatureImage, index: np.ndarray, chunk: int = CHUNK):
    """The feature extractors' outputs (f_v, f_s) at ``index``, one chunk of pixels at a time.

    A generator of pairs of (n, 256) tensors, n <= ``chunk``, in the order of
    ``index``; gradients off and one torch thread while each is computed (on 2
    busy cores two threads made the gathers 10 to 60 times slower).
    """
    for start in range(0, len(index), chunk):
        part = index[start:start + chunk]
        with torch.no_grad(), one_thread(features.device):
            extracted = net.extract(features.patches(part), features.coords(part))
        yield extracted


class FeatureCache:
    """The feature extractors' outputs f_v, f_s (Eqs. 6.2, 6.4) at pixels, each computed once.

    Valid while the VFE and SFE keep their parameters: an update that trains
    only the combiner and the label estimator (§6.2.1, ``LearningOptions.update``)
    reuses them for its training pixels and for every superpixel centre.

    Parameters
    ----------
    net : DeepPropNet
    features : FeatureImage
    chunk : int
        Pixels per forward pass (:func:`extract`).
    """

    def __init__(self, net, features: FeatureImage, chunk: int = CHUNK):
        self.net = net
        self.features = features
        self.chunk = chunk
        # Each pixel's (block, row) in the stored blocks of features (block -1: not
        # computed). Every addition is a block of its own, so nothing stored is copied
        # again: copying the stores into bigger ones took 0.1 s in an update.
        self._block = np.full(features.height * features.width, -1, dtype=np.int32)
        self._row = np.zeros(features.height * features.width, dtype=np.int32)
        self._blocks: list[tuple[torch.Tensor, torch.Tensor]] = []

    @property
    def index(self) -> np.ndarray:
        """The flat pixel indices whose features are cached, sorted."""
        return np.flatnonzero(self._block >= 0)

    def __call__(self, index: np.ndarray) -> tuple[torch.Tensor, torch.Tensor]:
        """f_v and f_s at flat pixel indices ``index`` (N,): two (N, 256) tensors."""
        index = np.asarray(index, dtype=np.int64)
        self._add(np.unique(index[self._block[index] < 0]))
        block, row = self._block[index], self._row[index]
        # One thread: on 2 busy cores, two made these gathers 10 to 60 times slower.
        with one_thread(self.features.device):
            if (block == block[0]).all():  # the usual case: one gather
                f_v, f_s = self._blocks[block[0]]
                rows = torch.as_tensor(row, device=f_v.device)
                return f_v[rows], f_s[rows]
            width = self.net.fc_v.in_features
            out_v, out_s = (torch.empty((len(index), width), device=self.features.device)
                            for _ in range(2))
            for b in np.unique(block):
                at = torch.as_tensor(np.flatnonzero(block == b), device=out_v.device)
                rows = torch.as_tensor(row[block == b], device=out_v.device)
                f_v, f_s = self._blocks[b]
                out_v[at], out_s[at] = f_v[rows], f_s[rows]
            return out_v, out_s

    def _add(self, new: np.ndarray) -> None:
        if not len(new):
            return
        parts_v, parts_s = zip(*extract(self.net, self.features, new, self.chunk), strict=True)
        self._block[new] = len(self._blocks)
        self._row[new] = np.arange(len(new))
        self._blocks.append((torch.cat(parts_v) if len(parts_v) > 1 else parts_v[0],
                             torch.cat(parts_s) if len(parts_s) > 1 else parts_s[0]))
