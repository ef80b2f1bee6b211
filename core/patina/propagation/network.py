"""The DeepProp network of §6.1 (Fig. 6.3): VFE, SFE, feature combiner, label estimator.

Shapes: a batch of B 9 x 9 patches with c channels is (B, c, 9, 9), its pixel
coordinates (B, 2), both normalised to [0, 1]; the output is (B, n) label
probabilities (or logits).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import torch
from torch import nn

from ..specs.propagation import LEARNING

__all__ = ["PATCH", "DeepPropNet", "one_thread"]

PATCH = 9  # side of the visual patch p_i (§6.1)
FEATURES = 256  # dimension of f_v, f_s and f_c (§6.1.1-6.1.3)

# Debian's torch (the GIMP and Krita hosts' Python: 2.6.0+debian) is built without a BLAS
# (BLAS_INFO=generic): its matrix products are a plain loop, while its oneDNN convolutions are
# fast. Timed in the hosts' root, one thread: a 32 x 256 by 256 x 256 product forward and
# backward, 8.7 ms as a product and 2.0 ms as a 1 x 1 convolution (with MKL: 0.8 ms as a
# product). There the combiner and the label estimator run as 1 x 1 convolutions (_linear).
_NO_BLAS = "BLAS_INFO=generic" in torch.__config__.show()


def _linear(layer: nn.Linear, x: torch.Tensor) -> torch.Tensor:
    """``layer(x)`` for a batch (B, in), as a 1 x 1 convolution on a torch without a BLAS
    (the same values up to rounding)."""
    if not _NO_BLAS:
        return layer(x)
    n = x.shape[0]
    return nn.functional.conv2d(x.view(n, -1, 1, 1), layer.weight.view(*layer.weight.shape, 1, 1),
                                layer.bias).view(n, -1)


class DeepPropNet(nn.Module):
    """Visual and spatial feature extractors, feature combiner and soft-max label estimator.

    The VFE (Eq. 6.2) is conv1 (128 filters 3 x 3 x c, padding 1, so the
    patch stays 9 x 9) -> ReLU -> 2 x 2 max-pool stride 2 (9 -> 4) -> conv2
    (256 filters 3 x 3 x 128, no padding: 4 -> 2) -> ReLU -> 2 x 2 max-pool
    (2 -> 1), giving the 256-dimensional f_v. The thesis gives the kernel
    sizes and the output dimension but not the padding or conv2's width;
    this choice is the one that ends on a 1 x 1 map of 256 channels.

    Parameters
    ----------
    channels : int
        c, 1 (grey) or 3 (colour).
    n_labels : int
        n, the number of stroke labels.
    generator : torch.Generator, optional
        Source of the initial weights (see :meth:`reset_parameters`).
    init : {"lecun", "inverse"}
        Standard deviation of the initial weights: sqrt(1 / fan-in) or 1 / fan-in
        (see :meth:`reset_parameters`).
    """

    def __init__(self, channels: int, n_labels: int, generator: torch.Generator | None = None,
                 init: str = LEARNING["init"].default):
        super().__init__()
        self.init = init
        self.vfe = nn.Sequential(
            nn.Conv2d(channels, 128, 3, padding=1), nn.ReLU(), nn.MaxPool2d(2, 2),
            nn.Conv2d(128, FEATURES, 3), nn.ReLU(), nn.MaxPool2d(2, 2), nn.Flatten())
        self.sfe = nn.Linear(2, FEATURES)  # Eq. 6.4: W_s, b_s
        self.fc_v = nn.Linear(FEATURES, FEATURES)  # Eq. 6.7: W_cv, b_cv
        self.fc_s = nn.Linear(FEATURES, FEATURES)  # Eq. 6.8: W_cs, b_cs
        self.le = nn.Linear(FEATURES, n_labels)  # Eq. 6.10: W_l, b_l
        self.reset_parameters(generator)
        # Channels-last convolutions: on a CPU, oneDNN's kernels for these small maps run a
        # training step about a fifth faster and a forward pass about twice as fast as with
        # the default layout (benchmarks' speed case); the values are the same up to rounding.
        self.to(memory_format=torch.channels_last)

    @property
    def n_labels(self) -> int:
        return self.le.out_features

    def reset_parameters(self, generator: torch.Generator | None = None,
                         modules: list[nn.Module] | None = None) -> None:
        """The thesis's initialisation (§6.2): zero-mean normal weights, zero biases.

        §6.2 says "standard deviation equal to the inverse of the dimension of
        each model parameter"; the thesis ran Chainer, whose default initialiser
        (LeCunNormal) draws with standard deviation sqrt(1 / fan-in), so that is
        the default (``init="lecun"``). ``init="inverse"`` reads the sentence
        literally, 1 / fan-in (fan-in 9c, 1152, 2, 256, 256): its weights are so
        small that the network under-fits its strokes (benchmarks' ablation).
        """
        layers = modules if modules is not None else [self.vfe[0], self.vfe[3], self.sfe,
                                                      self.fc_v, self.fc_s, self.le]
        with torch.no_grad():
            for layer in layers:
                fan_in = layer.weight[0].numel()
                std = fan_in ** -0.5 if self.init == "lecun" else 1.0 / fan_in
                layer.weight.copy_(torch.randn(layer.weight.shape, generator=generator,
                                               dtype=layer.weight.dtype) * std)
                layer.bias.zero_()

    def logits(self, patches: torch.Tensor, coords: torch.Tensor | None) -> torch.Tensor:
        """W_l f_c + b_l (Eq. 6.10 before the soft-max); without ``coords`` the SFE is left out.

        Leaving the SFE out is the first learning stage's network (Eq. 6.14):
        f_c = ReLU(G_cv(f_v)).
        """
        return self.head(*self.extract(patches, coords))

    def extract(self, patches: torch.Tensor, coords: torch.Tensor | None
                ) -> tuple[torch.Tensor, torch.Tensor | None]:
        """The feature extractors' outputs f_v (Eq. 6.2) and f_s (Eq. 6.4, None without coords)."""
        return self.vfe(patches), None if coords is None else torch.relu(self.sfe(coords))

    def head(self, f_v: torch.Tensor, f_s: torch.Tensor | None) -> torch.Tensor:
        """Logits from the extracted features: the combiner (Eqs. 6.6-6.8) and the LE (Eq. 6.10)."""
        combined = _linear(self.fc_v, f_v)  # Eq. 6.7
        if f_s is not None:
            combined = combined + _linear(self.fc_s, f_s)  # Eq. 6.8
        return _linear(self.le, torch.relu(combined))  # Eqs. 6.6, 6.10

    def head_parameters(self) -> list[nn.Parameter]:
        """The parameters after the feature extractors (what an update trains, §6.2.1)."""
        return [*self.fc_v.parameters(), *self.fc_s.parameters(), *self.le.parameters()]

    def forward(self, patches: torch.Tensor, coords: torch.Tensor | None) -> torch.Tensor:
        """Label probabilities y (Eq. 6.9), (B, n)."""
        return torch.softmax(self.logits(patches, coords), dim=1)

    def resize_labels(self, keep: list[int | None], generator: torch.Generator | None = None
                      ) -> None:
        """Rebuild the label estimator for a new label set (§6.2.1, Fig. 6.5).

        ``keep[k]`` is the old row that new label ``k`` takes over, or None for a
        new label, whose row starts from the thesis's random initialisation.
        Rows of labels that are gone are dropped.
        """
        old = self.le
        new = nn.Linear(FEATURES, len(keep)).to(old.weight.device, old.weight.dtype)
        self.reset_parameters(generator, [new])
        with torch.no_grad():
            for k, row in enumerate(keep):
                if row is not None:
                    new.weight[k] = old.weight[row]
                    new.bias[k] = old.bias[row]
        self.le = new


@contextmanager
def one_thread(device: torch.device) -> Iterator[None]:
    """One torch CPU thread for the network's work (training steps and forward passes).

    A second thread gains at most a quarter of a step's time on an idle machine, but on a
    busy one (2 cores shared) OpenMP's hand-offs made a fit of some hundred steps 15 times
    slower (4.5 s -> 78 s) and forward passes of a few thousand patches no faster.
    """
    threads = torch.get_num_threads()
    if device.type == "cpu":
        torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(threads)
