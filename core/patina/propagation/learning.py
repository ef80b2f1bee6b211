"""Learning the DNN from user strokes (§6.2, Algorithm 2).

Training data are the stroke pixels, randomly subsampled (Omega' = 10 % of
Omega); the loss is the thesis's cross-entropy L(y, g) = -sum_k [g_k ln y_k +
(1 - g_k) ln(1 - y_k)] (Eq. 6.12) and the optimiser mini-batch Adam. The
two-stage scheme first fits VFE + FC_v + LE (Eq. 6.14), then the whole network
with the SFE (Eq. 6.12); ``schedule="joint"`` is the naive one-stage training
that Fig. 6.6 compares it to.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
import torch

from ..progress import Progress, report, subrange
from ..specs.propagation import LEARNING
from ..validate import check_fields
from .features import FeatureCache, FeatureImage
from .network import DeepPropNet, one_thread

__all__ = ["Adam", "LearningOptions", "cross_entropy", "learn", "learn_head", "subsample",
           "update_sample"]

# Mini-batches between progress reports: a step takes 2-20 ms, so a report every five keeps
# the bar moving without a call per step.
_REPORT_EVERY = 5


@dataclass(frozen=True)
class LearningOptions:
    """Parameters of Algorithm 2 (defaults chosen by the ablation in
    ``benchmarks/bench_propagation.py``; the thesis's values noted where they differ).
    Defaults and ranges are :data:`patina.specs.propagation.LEARNING`'s.

    Attributes
    ----------
    fraction : float
        Share of stroke pixels used for training (the thesis: 10 %, §6.2; here
        all of them, up to ``max_samples``: with 10 % the network under-fits).
    min_per_label : int
        Each label keeps at least this many training pixels (all of them if it
        has fewer), so a short stroke is not sampled away. Not in the thesis.
    max_samples : int
        Budget cap on |Omega'|. Not in the thesis, whose learning took 78-97 s
        for 7,700 stroke pixels (Figs. 6.1, 6.8).
    balanced : bool
        Draw the same number of training pixels from every label (where it has
        them) instead of a share proportional to its stroke length, so a short
        stroke weighs as much as a long one. Not in the thesis.
    batch_size : int
        Mini-batch size (the thesis: 10, §6.2).
    learning_rate : float
        Adam's step size (the thesis does not give it).
    epsilon, gamma : float
        The stopping rule's coefficients (0.01, §6.2): a stage ends when the
        error over the training data is below epsilon |Omega'|, or when it has
        not fallen below its best by gamma |Omega'| for ``patience`` epochs.
    patience : int
        Epochs without progress before a stage ends (1 is the thesis's rule,
        which under mini-batch noise ends training after 2-4 epochs).
    max_epochs : int
        Cap on epochs per stage, for when the stopping rule is slow to fire.
    max_steps : int
        Budget cap on mini-batch steps per stage for two labels and |Omega'| =
        ``max_samples``, scaled by K / 2 for K labels and, in a fit, by |Omega'| /
        ``max_samples`` below it (at least one epoch): the stopping rule counts epochs,
        whose cost grows with |Omega'|, and this keeps learning within interactive time on
        a CPU, in proportion to the strokes. Not in the thesis.
    update_steps : int
        The same cap for an update's learning of the combiner and the LE
        (``update="head"``), which starts from the learned parameters. On the 50
        GrabCut images with one stroke added, 50 steps agreed with a fresh fit as
        100 did (pixels labelled alike: mean 0.986 against 0.985), 30 less (0.982).
    correction_steps, correction_rate : int, float
        The cap and Adam's step size of an update whose edited strokes the
        network contradicts (it gives most of their pixels another label:
        :meth:`Propagator.update`), whose head must move further from its learned
        parameters. On the 7 GrabCut-50 images whose re-added stroke is such a
        correction, 3 seeds each, F1 against a fresh fit's 0.824: 300 steps at
        3e-3, 0.806; 50 at 1e-3, 0.735 (one seed); 300 at 1e-3 stayed in the old
        labelling on 304074 and 106024 (0.30 and 0.51 against 0.59 and 0.77).
    init : {"lecun", "inverse"}
        Initial weight scale, sqrt(1 / fan-in) (Chainer's default, which the
        thesis ran) or 1 / fan-in (:meth:`DeepPropNet.reset_parameters`).
    schedule : {"two-stage", "joint"}
        Algorithm 2, or the naive joint training of Eq. 6.11.
    update : {"head", "whole"}
        What :meth:`Propagator.update` trains from the learned parameters
        (§6.2.1): the combiner and the LE on the feature extractors' cached
        outputs (the edited strokes plus a replay of the last training pixels,
        :func:`update_sample`), or the whole network on a fresh Omega' (the
        thesis; seconds instead of tens of milliseconds on a CPU).
    """

    fraction: float = LEARNING["fraction"].default
    min_per_label: int = LEARNING["min_per_label"].default
    max_samples: int = LEARNING["max_samples"].default
    balanced: bool = LEARNING["balanced"].default
    batch_size: int = LEARNING["batch_size"].default
    learning_rate: float = LEARNING["learning_rate"].default
    epsilon: float = LEARNING["epsilon"].default
    gamma: float = LEARNING["gamma"].default
    patience: int = LEARNING["patience"].default
    max_epochs: int = LEARNING["max_epochs"].default
    max_steps: int = LEARNING["max_steps"].default
    update_steps: int = LEARNING["update_steps"].default
    correction_steps: int = LEARNING["correction_steps"].default
    correction_rate: float = LEARNING["correction_rate"].default
    init: str = LEARNING["init"].default
    schedule: str = LEARNING["schedule"].default
    update: str = LEARNING["update"].default

    def __post_init__(self) -> None:
        check_fields(self, LEARNING)


def subsample(labels: np.ndarray, fraction: float, min_per_label: int, max_samples: int,
              rng: np.random.Generator, balanced: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Omega' (Algorithm 2, line 1): flat indices and labels of the training pixels.

    Parameters
    ----------
    labels : (H, W) ndarray of int32
        Stroke labels, -1 off the strokes.
    fraction, min_per_label, max_samples
        See :class:`LearningOptions`: |Omega'| is ``fraction`` of the stroke
        pixels, at most ``max_samples``, and at least ``min_per_label`` per label
        (all of a label's pixels where it has fewer).
    balanced : bool
        Every label gets the same share of |Omega'| (a label with fewer pixels
        gives them all) instead of a share proportional to its pixels.

    Returns
    -------
    index : (M,) ndarray of int64
        Sorted flat pixel indices.
    targets : (M,) ndarray of int64
        Their labels.
    """
    flat = labels.ravel()
    pixels = [np.flatnonzero(flat == k) for k in range(int(flat.max()) + 1)]
    wanted = min(fraction * sum(len(p) for p in pixels), max_samples)
    if balanced:
        shares = _balanced_shares([len(p) for p in pixels], wanted)
    else:
        total = sum(len(p) for p in pixels)
        shares = [wanted * len(p) / total for p in pixels]
    chosen = []
    for members, share in zip(pixels, shares, strict=True):
        count = min(len(members), max(round(share), min_per_label))
        chosen.append(rng.choice(members, size=count, replace=False))
    index = np.sort(np.concatenate(chosen))
    return index, flat[index].astype(np.int64)


def _balanced_shares(sizes: list[int], wanted: float) -> list[float]:
    """Equal shares of ``wanted`` samples; what a small label cannot fill goes to the others."""
    shares = [0.0] * len(sizes)
    open_labels = sorted(range(len(sizes)), key=lambda k: sizes[k])
    left = wanted
    while open_labels:
        k = open_labels.pop(0)
        shares[k] = min(float(sizes[k]), left / (len(open_labels) + 1))
        left -= shares[k]
    return shares


def cross_entropy(logits: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
    """The thesis's L(y, g) per sample (Eq. 6.12), from logits (B, n) and labels (B,).

    ln(1 - y_k) is computed as logsumexp of the other logits minus logsumexp of
    all, which stays finite where y_k rounds to 1.
    """
    n = logits.shape[1]
    if n == 2:  # ln(1 - y_k) is ln of the other label's y: L = -2 ln y_target, in fewer ops
        return 2 * torch.nn.functional.cross_entropy(logits, targets, reduction="none")
    total = torch.logsumexp(logits, dim=1, keepdim=True)
    log_y = logits - total
    others = logits.unsqueeze(1).expand(-1, n, n).masked_fill(
        torch.eye(n, dtype=torch.bool, device=logits.device), float("-inf"))
    log_not_y = torch.logsumexp(others, dim=2) - total
    g = torch.nn.functional.one_hot(targets, n).to(logits.dtype)
    return -(g * log_y + (1 - g) * log_not_y).sum(dim=1)


class Adam:
    """Adam (Kingma and Ba 2015) as ``torch.optim.Adam(fused=True)`` computes it (no weight
    decay): torch's fused kernel, one pass over each parameter per step.

    Not ``torch.optim`` itself: any of its optimisers imports ``torch._dynamo`` on its first
    use in a process, 2.0 s measured on the benchmark machine, more than a whole fit of a
    620 x 413 image, paid again by every CLI run and host session. The fused kernel is
    torch's own (``torch._fused_adam_``, which ``torch.optim.Adam`` calls with
    ``fused=True``): a step of the whole network's 365,000 parameters took 2.3 ms with the
    seven elementwise passes of the unfused update and 0.65 ms fused; within a fit of the
    speed benchmark's 620 x 413 scene, its 200 steps took 0.17 s of CPU instead of 0.49 s.

    Parameters
    ----------
    params : list of torch.nn.Parameter
    lr : float
        Step size.
    betas : (float, float)
        Decay rates of the first and second moment estimates.
    eps : float
        Added to the root of the second moment.
    """

    def __init__(self, params: list[torch.nn.Parameter], lr: float,
                 betas: tuple[float, float] = (0.9, 0.999), eps: float = 1e-8):
        self.params = list(params)
        self.lr, self.betas, self.eps = lr, betas, eps
        self.moments = [(torch.zeros_like(p, memory_format=torch.preserve_format),
                         torch.zeros_like(p, memory_format=torch.preserve_format))
                        for p in self.params]
        # Each parameter's own step count, as torch.optim keeps it (a parameter without a
        # gradient in a step does not advance).
        self.steps = [torch.zeros((), dtype=torch.float32, device=p.device)
                      for p in self.params]

    def zero_grad(self) -> None:
        for p in self.params:
            p.grad = None

    @torch.no_grad()
    def step(self) -> None:
        """One update of every parameter with a gradient, from its ``grad``."""
        live = [i for i, p in enumerate(self.params) if p.grad is not None]
        if not live:
            return
        steps = [self.steps[i] for i in live]
        torch._foreach_add_(steps, 1)
        torch._fused_adam_([self.params[i] for i in live], [self.params[i].grad for i in live],
                           [self.moments[i][0] for i in live], [self.moments[i][1] for i in live],
                           [], steps, lr=self.lr, beta1=self.betas[0], beta2=self.betas[1],
                           weight_decay=0.0, eps=self.eps, amsgrad=False, maximize=False)


def _stage(net: DeepPropNet, params: list[torch.nn.Parameter],
           forward: Callable[[torch.Tensor], torch.Tensor], targets: torch.Tensor,
           options: LearningOptions, generator: torch.Generator, progress: Progress,
           what: str, max_steps: int | None = None, share: float = 1.0) -> int:
    """One while-loop of Algorithm 2 (lines 3-9 or 10-16); returns the epochs run.

    ``forward`` maps a batch of rows of Omega' (a tensor of indices) to logits;
    ``what`` is the progress message (the stage in a user's words), reported with
    the fraction of the step budget after every few mini-batches, so that a stage
    that stops early by the rule jumps to its end but never stalls;
    ``max_steps`` replaces ``options.max_steps``; ``share`` scales it (to one epoch at
    least, the cap at most).
    """
    optimizer = Adam(params, options.learning_rate)
    count = len(targets)
    best = float("inf")
    stale = 0
    steps = 0
    cap = round((max_steps or options.max_steps) * max(1.0, net.n_labels / 2))
    budget = max(round(cap * share), min(cap, -(-count // options.batch_size)))
    # Algorithm 2 prints "E - preE > gamma |Omega'|" with preE = 0, which would
    # stop after the first epoch; the text says the rule aborts when the error no
    # longer converges. With mini-batch Adam the epoch error is noisy, so "no
    # longer converges" is read as: no gain of gamma |Omega'| on the best error
    # for ``patience`` epochs. E is the sum of the epoch's mini-batch losses
    # (Eqs. 6.12, 6.14 over Omega' as it was visited), which costs no extra pass.
    epochs = 0
    while epochs < options.max_epochs:
        epochs += 1
        order = torch.randperm(count, generator=generator).to(targets.device)
        error = 0.0
        for start in range(0, count, options.batch_size):
            batch = order[start:start + options.batch_size]
            losses = cross_entropy(forward(batch), targets[batch])
            optimizer.zero_grad()
            losses.mean().backward()
            optimizer.step()
            error += float(losses.detach().sum())
            steps += 1
            if steps % _REPORT_EVERY == 0:
                report(progress, steps / budget, what)
            if steps >= budget:
                break
        error *= count / min(count, start + options.batch_size)  # a cut-short epoch
        if error < best - options.gamma * count:
            best, stale = error, 0
        else:
            stale += 1
        if error < options.epsilon * count or stale >= options.patience or steps >= budget:
            break
    report(progress, 1.0, what)
    return epochs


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
    # The step cap is for |Omega'| = max_samples; a smaller Omega' gets its share of it, so
    # a small stroke set is visited as often as a large one: the 538 stroke pixels of a
    # 128 x 96 image took 270 steps, 2.5 s of the CLI's run, under the cap of 1,024's.
    # (An update's head, whose steps cost little, keeps its whole cap.)
    share = min(1.0, len(targets) / options.max_samples)

    def whole(batch: torch.Tensor) -> torch.Tensor:
        return net.logits(patches[batch], coords[batch])

    net.train()
    with one_thread(patches.device):
        if warm or options.schedule == "joint":
            epochs = [_stage(net, list(net.parameters()), whole, labels, options, generator,
                             progress, "learning the strokes' looks and places", share=share)]
        else:
            first = [*net.vfe.parameters(), *net.fc_v.parameters(), *net.le.parameters()]
            epochs = [_stage(net, first, lambda batch: net.logits(patches[batch], None),
                             labels, options, generator, subrange(progress, 0.0, 0.5),
                             "learning the strokes' looks (step 1 of 2)", share=share)]
            # Stage 2: theta_s and theta_cs were drawn at construction and are still untouched.
            epochs.append(_stage(net, list(net.parameters()), whole, labels, options,
                                 generator, subrange(progress, 0.5, 1.0),
                                 "learning the strokes' looks and places (step 2 of 2)",
                                 share=share))
    net.eval()
    return epochs


def learn_head(net: DeepPropNet, cache: FeatureCache, index: np.ndarray, targets: np.ndarray,
               options: LearningOptions, generator: torch.Generator, *,
               correction: bool = False, progress: Progress = None) -> list[int]:
    """An update's learning (§6.2.1): the combiner and the LE from their learned parameters.

    The feature extractors keep theirs, so their outputs at the training pixels
    come from ``cache`` and a step costs three small matrix products instead of
    the convolutions. Returns the epochs run (one stage, Algorithm 2's rule).

    Parameters
    ----------
    correction : bool
        The edit contradicts the network (:meth:`Propagator.update`): the stage
        runs with ``options.correction_steps`` and ``correction_rate`` instead of
        ``update_steps`` and ``learning_rate``.
    """
    f_v, f_s = cache(index)
    labels = torch.as_tensor(targets, device=f_v.device)
    if correction:
        options = replace(options, learning_rate=options.correction_rate,
                          update_steps=options.correction_steps)
    net.train()
    with one_thread(f_v.device):
        epochs = [_stage(net, net.head_parameters(),
                         lambda batch: net.head(f_v[batch], f_s[batch]), labels, options,
                         generator, progress, "relearning with the new strokes",
                         options.update_steps)]
    net.eval()
    return epochs


def update_sample(labels: np.ndarray, previous: np.ndarray, index: np.ndarray,
                  targets: np.ndarray, options: LearningOptions, rng: np.random.Generator
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Omega' of an update: the edited stroke pixels plus a replay of the last Omega'.

    Parameters
    ----------
    labels : (H, W) ndarray of int32
        The new strokes, -1 off them.
    previous : (H, W) ndarray of int32
        The last strokes in the new labels' numbering (-1 off them and for labels
        that are gone).
    index, targets : (M,) ndarray
        The last Omega' (flat indices) and its labels in the new numbering (-1 for
        labels that are gone).
    options : LearningOptions
        Up to ``max_samples / 2`` edited pixels are drawn as :func:`subsample`
        draws, and the replayed pixels (those whose label is unchanged) fill the
        rest of ``max_samples``, so the network keeps what the other strokes taught.

    Returns
    -------
    index, targets : (M',) ndarray of int64
        Sorted flat indices and their labels.
    """
    flat = labels.ravel()
    edited = np.where(flat != previous.ravel(), flat, -1)
    if (edited >= 0).any():
        new_index, _ = subsample(edited.reshape(labels.shape), options.fraction,
                                 options.min_per_label, options.max_samples // 2, rng,
                                 options.balanced)
    else:  # strokes removed only: the replay alone
        new_index = np.zeros(0, dtype=np.int64)
    still = index[(targets >= 0) & (flat[index] == targets)]
    still = np.setdiff1d(still, new_index)
    replay = rng.choice(still, size=min(len(still), options.max_samples - len(new_index)),
                        replace=False)
    chosen = np.sort(np.concatenate([new_index, replay]).astype(np.int64))
    return chosen, flat[chosen].astype(np.int64)

