"""Instant Propagation (Li, Ju and Hu 2010), the RBF baseline the thesis compares to (§6.4.2).

Each pixel's feature is f_i = [sigma_c c_i, sigma_s s_i] (colour or grey value
and normalised coordinates, all in [0, 1]); a label's probability is
e_k(f) = sum_j a_kj exp(-||f - f_cj||^2) over centres c_j drawn from the
stroke pixels, with a_k >= 0 fitted by non-negative least squares to the
one-hot stroke labels, then normalised over the labels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import nnls

from ..specs.propagation import SPEC

__all__ = ["InstantPropagation"]


@dataclass
class InstantPropagation:
    """The fitted RBF model.

    Parameters
    ----------
    image : (H, W, c) ndarray of float32
    sigma_c, sigma_s : float
        Feature weights (the spec's defaults, the thesis's comparison's 5 and 1).
    """

    image: np.ndarray
    sigma_c: float = SPEC["sigma_c"].default
    sigma_s: float = SPEC["sigma_s"].default
    centres: np.ndarray | None = None
    weights: np.ndarray | None = None

    def features(self, index: np.ndarray) -> np.ndarray:
        """f_i at flat pixel indices, (M, c + 2) float64."""
        colour = self.image.reshape(-1, self.image.shape[2])[index].astype(np.float64)
        return np.hstack([self.sigma_c * colour, self.sigma_s * self._coords(index)])

    def _coords(self, index: np.ndarray) -> np.ndarray:
        """s_i at flat pixel indices: (M, 2) float64 (x, y), each normalised to [0, 1]."""
        h, w = self.image.shape[:2]
        ys, xs = np.divmod(np.asarray(index), w)
        return np.stack([xs / max(w - 1, 1), ys / max(h - 1, 1)], axis=1)

    def _kernel(self, features: np.ndarray) -> np.ndarray:
        sq = (np.sum(features**2, axis=1)[:, None] + np.sum(self.centres**2, axis=1)[None]
              - 2.0 * features @ self.centres.T)
        return np.exp(-np.maximum(sq, 0.0))

    def fit(self, index: np.ndarray, targets: np.ndarray, n_labels: int,
            rng: np.random.Generator, *, centre_fraction: float = 0.2, max_centres: int = 500,
            max_rows: int = 4000) -> InstantPropagation:
        """Draw centres (20 % of the stroke pixels, at most ``max_centres``) and fit a_k >= 0.

        ``max_rows`` stroke pixels (a random subset) enter the least-squares fit,
        which bounds the cost of ``scipy.optimize.nnls``.
        """
        n_centres = min(max_centres, max(1, round(centre_fraction * len(index))))
        self.centres = self.features(rng.choice(index, size=n_centres, replace=False))
        rows = rng.choice(len(index), size=min(max_rows, len(index)), replace=False)
        design = self._kernel(self.features(index[rows]))
        self.weights = np.stack([nnls(design, (targets[rows] == k).astype(np.float64),
                                      maxiter=20 * n_centres)[0]
                                 for k in range(n_labels)], axis=1)
        return self

    def __call__(self, index: np.ndarray) -> np.ndarray:
        """Label probabilities at flat pixel indices, (M, K) (uniform where every e_k is 0)."""
        edits = np.maximum(self._kernel(self.features(index)) @ self.weights, 0.0)
        total = edits.sum(axis=1, keepdims=True)
        k = edits.shape[1]
        return np.where(total > 1e-12, edits / np.maximum(total, 1e-12), 1.0 / k)
