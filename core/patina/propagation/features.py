"""The DNN's input features x_i = [p_i, s_i] (§6.1): 9 x 9 patches and pixel coordinates."""

from __future__ import annotations

import numpy as np
import torch

from .network import PATCH

__all__ = ["FeatureImage"]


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
        self.padded = torch.from_numpy(np.ascontiguousarray(padded.transpose(2, 0, 1))).to(device)
        self.device = device
        offsets = torch.arange(PATCH, device=device)
        self._dy = offsets.view(1, PATCH, 1)
        self._dx = offsets.view(1, 1, PATCH)

    def patches(self, index: np.ndarray) -> torch.Tensor:
        """p_i at flat pixel indices ``index`` (N,): a (N, c, 9, 9) float32 tensor."""
        flat = torch.as_tensor(np.asarray(index, dtype=np.int64), device=self.device)
        ys = (flat // self.width).view(-1, 1, 1) + self._dy
        xs = (flat % self.width).view(-1, 1, 1) + self._dx
        return self.padded[:, ys, xs].permute(1, 0, 2, 3)

    def coords(self, index: np.ndarray) -> torch.Tensor:
        """s_i at flat pixel indices: (N, 2) float32 (x, y), each normalised to [0, 1]."""
        flat = torch.as_tensor(np.asarray(index, dtype=np.int64), device=self.device)
        x = (flat % self.width).float() / max(self.width - 1, 1)
        y = (flat // self.width).float() / max(self.height - 1, 1)
        return torch.stack([x, y], dim=1)
