"""Post-processing of probability maps and colours (§6.3.2, Eqs. 6.15-6.16).

U minimises  sum_i beta_i ||u_i - z_i||^2 + lambda sum_i sum_{j in N(i)} phi_ij ||u_i - u_j||^2
(Eq. 6.15) with beta the eroded non-edge map (Eq. 6.16) and phi Levin et al.'s
(2004) colorization affinities over the 3 x 3 neighbourhood. Setting the
gradient to zero gives the sparse symmetric positive definite system
(B + 2 lambda L) u = B z, L = D - Phi the graph Laplacian of the symmetrised
affinities (the double sum counts each pair twice, and sum_ij phi_ij (u_i - u_j)^2
only depends on (phi_ij + phi_ji) / 2). It is solved per channel by conjugate
gradients from scipy with a Jacobi preconditioner, starting from z. The thesis
used Gauss-Seidel sweeps; any exact solver gives the same U.
"""

from __future__ import annotations

import cv2
import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import cg, factorized

from ..image import luminance
from ..progress import Progress, report
from ..specs.propagation import SPEC

__all__ = ["Smoother", "edge_beta", "levin_affinity"]

# The 8 neighbours of the 3 x 3 window; _FORWARD are the 4 that come later in raster order.
_OFFSETS = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]
_FORWARD = [(0, 1), (1, -1), (1, 0), (1, 1)]


def _shift(array: np.ndarray, dy: int, dx: int) -> np.ndarray:
    """array[y + dy, x + dx] on the same grid, zero outside (array is H x W x ...)."""
    h, w = array.shape[:2]
    out = np.zeros_like(array)
    out[max(0, -dy):h - max(0, dy), max(0, -dx):w - max(0, dx)] = \
        array[max(0, dy):h - max(0, -dy), max(0, dx):w - max(0, -dx)]
    return out


def levin_affinity(image: np.ndarray) -> sp.csr_matrix:
    """Symmetrised Levin et al. (2004) affinities phi over the 3 x 3 neighbourhood.

    Parameters
    ----------
    image : (H, W, c) ndarray of float32
        The guide. For grey images this is exactly Levin's weight
        w_rs = exp(-(Y_s - Y_r)^2 / sigma_r) with sigma_r = 0.6 var(window), raised so
        the most similar neighbour weighs at least 0.01 and floored at 2e-6, each
        row normalised to sum 1 and the window clipped at the border; colour
        images use the squared colour distance and the sum of the channel
        variances instead.

    Returns
    -------
    (N, N) scipy.sparse.csr_matrix of float64
        phi_ij = (w_ij + w_ji) / 2, zero diagonal, N = H W in raster order.
    """
    h, w, _ = image.shape
    img = image.astype(np.float32)
    valid = np.ones((h, w), dtype=np.float32)
    # Window statistics including the centre, over the valid (in-image) pixels.
    count = valid.copy()
    total = img.copy()
    total_sq = img**2
    dist = np.empty((h, w, 8), dtype=np.float32)
    inside = np.empty((h, w, 8), dtype=bool)
    for n, (dy, dx) in enumerate(_OFFSETS):
        neighbour = _shift(img, dy, dx)
        inside[:, :, n] = _shift(valid, dy, dx) > 0
        count += inside[:, :, n]
        total += neighbour
        total_sq += neighbour**2
        dist[:, :, n] = np.sum((neighbour - img) ** 2, axis=2)
    variance = np.sum(total_sq / count[:, :, None] - (total / count[:, :, None]) ** 2, axis=2)
    nearest = np.min(np.where(inside, dist, np.inf), axis=2)
    sigma = np.maximum(0.6 * np.maximum(variance, 0.0), -nearest / np.log(0.01))
    sigma = np.maximum(sigma, np.float32(2e-6))
    weight = np.where(inside, np.exp(-dist / sigma[:, :, None]), 0.0)
    weight /= weight.sum(axis=2, keepdims=True)
    index = {o: n for n, o in enumerate(_OFFSETS)}
    diagonals, offsets = [], []
    for dy, dx in _FORWARD:
        # phi between pixel p and p + (dy, dx): p's weight towards it and its weight back.
        back = _shift(weight[:, :, index[(-dy, -dx)]], dy, dx)
        pair = 0.5 * (weight[:, :, index[(dy, dx)]] + back)
        pair[~inside[:, :, index[(dy, dx)]]] = 0.0
        step = dy * w + dx
        diagonals.append(pair.ravel()[: h * w - step].astype(np.float64))
        offsets.append(step)
    upper = sp.diags(diagonals, offsets, shape=(h * w, h * w), format="csr")
    return (upper + upper.T).tocsr()


def edge_beta(image: np.ndarray, floor: float = 0.1) -> np.ndarray:
    """beta of Eq. 6.16: the morphological erosion of the non-edge pixels, (H, W) float64.

    Edges e_i are Canny edges (OpenCV, hysteresis thresholds 30 and 90 on the
    8-bit luminance after a 3 x 3 Gaussian blur); the erosion uses a 3 x 3
    square. The thesis names neither detector nor structuring element.
    beta is 1 off the eroded edges and ``floor`` (not the thesis's 0) on them:
    in fine texture every pixel is near an edge, and with beta = 0 there Eq.
    6.15 would wash a whole textured region out to its surroundings' values.
    """
    luma = luminance(image)
    grey = np.round(cv2.GaussianBlur(luma, (3, 3), 0) * 255).astype(np.uint8)
    non_edge = (cv2.Canny(grey, 30, 90, L2gradient=True) == 0).astype(np.uint8)
    eroded = cv2.erode(non_edge, np.ones((3, 3), np.uint8), borderType=cv2.BORDER_REPLICATE)
    return np.where(eroded > 0, 1.0, floor)


class Smoother:
    """Solver of Eq. 6.15 for one image; the affinities are built once and reused.

    Parameters
    ----------
    image : (H, W, c) ndarray of float32
        Guide image in [0, 1].
    lam : float
        lambda of Eq. 6.15 (5, §6.3.2).
    """

    #: Added to the diagonal so pixels cut off from every beta > 0 pixel stay solvable.
    RIDGE = 1e-8

    def __init__(self, image: np.ndarray, lam: float = SPEC["lam"].default):
        self.shape = image.shape[:2]
        self.lam = float(lam)
        phi = levin_affinity(image)
        degree = np.asarray(phi.sum(axis=1)).ravel()
        self.laplacian = (sp.diags(degree) - phi).tocsr()  # L = D - Phi
        self.beta = edge_beta(image).ravel()

    def solve(self, values: np.ndarray, beta: np.ndarray | None = None, *, rtol: float = 1e-4,
              progress: Progress = None) -> np.ndarray:
        """U from Z: solve (B + 2 lambda L) u = B z per channel (Eq. 6.15).

        Parameters
        ----------
        values : (H, W) or (H, W, C) ndarray
            z, e.g. probability maps or ab colours.
        beta : (H, W) ndarray, optional
            Data weights; by default the eroded edge map of Eq. 6.16.

        Returns
        -------
        ndarray of float32, the shape of ``values``
        """
        b = self.beta if beta is None else np.asarray(beta, dtype=np.float64).ravel()
        system = (sp.diags(b + self.RIDGE) + (2.0 * self.lam) * self.laplacian).tocsr()
        precondition = sp.diags(1.0 / system.diagonal())
        z = np.asarray(values, dtype=np.float64).reshape(b.size, -1)
        out = np.empty_like(z)
        for c in range(z.shape[1]):
            out[:, c], _ = cg(system, b * z[:, c], x0=z[:, c], rtol=rtol, M=precondition,
                              maxiter=2000)
            report(progress, (c + 1) / z.shape[1], "post-processing")
        return out.reshape(np.shape(values)).astype(np.float32)

    def interpolate(self, values: np.ndarray, known: np.ndarray, *, rtol: float = 1e-6,
                    direct_limit: int = 1_000_000, progress: Progress = None) -> np.ndarray:
        """Levin et al.'s (2004) colorization: values fixed where ``known``, L u = 0 elsewhere.

        This is Eq. 6.15 with its data term on the known pixels only, in the limit
        of an infinite weight: the reduced system L_uu u_u = -L_uk z_k, factorised
        once by SuperLU for all channels (as Levin et al. solve it directly), or
        solved by conjugate gradients above ``direct_limit`` unknowns.

        Parameters
        ----------
        values : (H, W) or (H, W, C) ndarray
            The values to keep at the known pixels (others are ignored).
        known : (H, W) ndarray of bool

        Returns
        -------
        ndarray of float32, the shape of ``values``
        """
        known = np.asarray(known, dtype=bool).ravel()
        z = np.asarray(values, dtype=np.float64).reshape(known.size, -1)
        unknown = ~known
        system = (self.laplacian[unknown][:, unknown] + sp.diags(
            np.full(int(unknown.sum()), self.RIDGE))).tocsr()
        coupling = self.laplacian[unknown][:, known]
        precondition = sp.diags(1.0 / system.diagonal())
        direct = factorized(system.tocsc()) if system.shape[0] <= direct_limit else None
        out = z.copy()
        for c in range(z.shape[1]):
            rhs = -(coupling @ z[known, c])
            if direct is not None:
                out[unknown, c] = direct(rhs)
            else:
                start = np.full(int(unknown.sum()), z[known, c].mean())
                out[unknown, c], _ = cg(system, rhs, x0=start, rtol=rtol, M=precondition,
                                        maxiter=20000)
            report(progress, (c + 1) / z.shape[1], "interpolating")
        return out.reshape(np.shape(values)).astype(np.float32)
