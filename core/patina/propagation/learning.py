"""Learning the DNN from user strokes (§6.2, Algorithm 2).

Training data are the stroke pixels, randomly subsampled (Omega' = 10 % of
Omega); the loss is the thesis's cross-entropy L(y, g) = -sum_k [g_k ln y_k +
(1 - g_k) ln(1 - y_k)] (Eq. 6.12) and the optimiser mini-batch Adam. The
two-stage scheme first fits VFE + FC_v + LE (Eq. 6.14), then the whole network
with the SFE (Eq. 6.12); ``schedule="joint"`` is the naive one-stage training
that Fig. 6.6 compares it to.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
import torch

from ..progress import Progress, report, subrange
from .features import FeatureImage
from .network import DeepPropNet

__all__ = ["LearningOptions", "cross_entropy", "learn", "subsample"]


@dataclass(frozen=True)
class LearningOptions:
    """Parameters of Algorithm 2 (defaults: the thesis's values where it gives them).

    Attributes
    ----------
    fraction : float
        Share of stroke pixels used for training (10 %, §6.2).
    min_per_label : int
        Each label keeps at least this many training pixels (all of them if it
        has fewer), so a short stroke is not sampled away. Not in the thesis.
    max_samples : int
        Budget cap on |Omega'|: beyond it every label's share is scaled down
        (keeping ``min_per_label``). Not in the thesis, whose learning took
        78-97 s for 7,700 stroke pixels (Figs. 6.1, 6.8).
    batch_size : int
        Mini-batch size (10, §6.2).
    learning_rate : float
        Adam's step size (Kingma and Ba's default; the thesis does not give it).
    epsilon, gamma : float
        The stopping rule's coefficients (0.01, §6.2): a stage ends when the
        error over the training data is below epsilon |Omega'| or fell by less
        than gamma |Omega'| in the last epoch.
    max_epochs : int
        Cap on epochs per stage, for when the stopping rule is slow to fire.
    max_steps : int
        Budget cap on mini-batch steps per stage for two labels, scaled by K / 2
        for K labels (a stage ends after the step that reaches it, with a last
        check of the error): the stopping rule counts
        epochs, whose cost grows with |Omega'|, and this keeps learning within
        interactive time on a CPU. Not in the thesis.
    schedule : {"two-stage", "joint"}
        Algorithm 2, or the naive joint training of Eq. 6.11.
    """

    fraction: float = 0.1
    min_per_label: int = 100
    max_samples: int = 384
    batch_size: int = 10
    learning_rate: float = 1e-3
    epsilon: float = 0.01
    gamma: float = 0.01
    max_epochs: int = 50
    max_steps: int = 100
    schedule: str = "two-stage"


def subsample(labels: np.ndarray, fraction: float, min_per_label: int, max_samples: int,
              rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Omega' (Algorithm 2, line 1): flat indices and labels of the training pixels.

    Parameters
    ----------
    labels : (H, W) ndarray of int32
        Stroke labels, -1 off the strokes.

    Returns
    -------
    index : (M,) ndarray of int64
        Sorted flat pixel indices.
    targets : (M,) ndarray of int64
        Their labels.
    """
    flat = labels.ravel()
    pixels = [np.flatnonzero(flat == k) for k in range(int(flat.max()) + 1)]
    wanted = fraction * sum(len(p) for p in pixels)
    scale = min(1.0, max_samples / wanted) if wanted > 0 else 1.0
    chosen = []
    for members in pixels:
        count = min(len(members), max(round(scale * fraction * len(members)), min_per_label))
        chosen.append(rng.choice(members, size=count, replace=False))
    index = np.sort(np.concatenate(chosen))
    return index, flat[index].astype(np.int64)


def cross_entropy(logits: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
    """The thesis's L(y, g) per sample (Eq. 6.12), from logits (B, n) and labels (B,).

    ln(1 - y_k) is computed as logsumexp of the other logits minus logsumexp of
    all, which stays finite where y_k rounds to 1.
    """
    n = logits.shape[1]
    total = torch.logsumexp(logits, dim=1, keepdim=True)
    log_y = logits - total
    others = logits.unsqueeze(1).expand(-1, n, n).masked_fill(
        torch.eye(n, dtype=torch.bool, device=logits.device), float("-inf"))
    log_not_y = torch.logsumexp(others, dim=2) - total
    g = torch.nn.functional.one_hot(targets, n).to(logits.dtype)
    return -(g * log_y + (1 - g) * log_not_y).sum(dim=1)


def _error(net: DeepPropNet, patches: torch.Tensor, coords: torch.Tensor | None,
           targets: torch.Tensor, chunk: int = 4096) -> float:
    """E over all training data (Eqs. 6.12, 6.14)."""
    with torch.no_grad():
        return float(sum(cross_entropy(net.logits(patches[i:i + chunk],
                                                  None if coords is None else coords[i:i + chunk]),
                                       targets[i:i + chunk]).sum()
                         for i in range(0, len(targets), chunk)))


def _stage(net: DeepPropNet, params: list[torch.nn.Parameter], patches: torch.Tensor,
           coords: torch.Tensor | None, targets: torch.Tensor, options: LearningOptions,
           generator: torch.Generator, progress: Progress) -> int:
    """One while-loop of Algorithm 2 (lines 3-9 or 10-16); returns the epochs run."""
    optimizer = torch.optim.Adam(params, lr=options.learning_rate, fused=True)
    count = len(targets)
    previous = float("inf")
    steps = 0
    budget = round(options.max_steps * max(1.0, net.n_labels / 2))
    # Algorithm 2 prints "E - preE > gamma |Omega'|" with preE = 0, which would
    # stop after the first epoch; the text says the rule aborts when the error no
    # longer converges, so a stage stops when it fell by less than gamma |Omega'|.
    for epoch in range(1, options.max_epochs + 1):
        order = torch.randperm(count, generator=generator).to(patches.device)
        for start in range(0, count, options.batch_size):
            batch = order[start:start + options.batch_size]
            loss = cross_entropy(net.logits(patches[batch],
                                            None if coords is None else coords[batch]),
                                 targets[batch]).mean()
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
            steps += 1
            if steps >= budget:
                break
        error = _error(net, patches, coords, targets)
        report(progress, max(epoch / options.max_epochs, steps / budget),
               f"epoch {epoch}: E/|Ω'| = {error / count:.3f}")
        if (error < options.epsilon * count or previous - error < options.gamma * count
                or steps >= budget):
            break
        previous = error
    return epoch


def learn(net: DeepPropNet, features: FeatureImage, index: np.ndarray, targets: np.ndarray,
          options: LearningOptions, generator: torch.Generator, *, warm: bool = False,
          progress: Progress = None) -> list[int]:
    """Fit ``net`` to the training pixels (Algorithm 2); returns the epochs of each stage.

    Parameters
    ----------
    net : DeepPropNet
        Trained in place.
    features : FeatureImage
        The image the patches come from.
    index, targets : (M,) ndarray
        Omega' from :func:`subsample`.
    warm : bool
        ``net`` holds parameters learned from earlier strokes (§6.2.1): only the
        whole-network stage runs, from those parameters. Stage 1 exists to steer
        a random start away from poor minima, which a warm start has left.
    """
    patches = features.patches(index)
    coords = features.coords(index)
    labels = torch.as_tensor(targets, device=patches.device)
    net.train()
    with _single_thread(patches.device):
        epochs = _schedule(net, patches, coords, labels, options, generator, warm, progress)
    net.eval()
    return epochs


@contextmanager
def _single_thread(device: torch.device) -> Iterator[None]:
    """One CPU thread for the mini-batch steps: batches of 10 patches gain nothing from
    more, and on a busy machine thread hand-offs made each step many times slower."""
    threads = torch.get_num_threads()
    if device.type == "cpu":
        torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(threads)


def _schedule(net: DeepPropNet, patches: torch.Tensor, coords: torch.Tensor,
              labels: torch.Tensor, options: LearningOptions, generator: torch.Generator,
              warm: bool, progress: Progress) -> list[int]:
    if warm or options.schedule == "joint":
        epochs = [_stage(net, list(net.parameters()), patches, coords, labels, options,
                         generator, progress)]
    else:
        first = [*net.vfe.parameters(), *net.fc_v.parameters(), *net.le.parameters()]
        epochs = [_stage(net, first, patches, None, labels, options, generator,
                         subrange(progress, 0.0, 0.5))]
        # Stage 2: theta_s and theta_cs were drawn at construction and are still untouched.
        epochs.append(_stage(net, list(net.parameters()), patches, coords, labels, options,
                             generator, subrange(progress, 0.5, 1.0)))
    return epochs
