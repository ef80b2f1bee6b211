"""Reflection matting, Algorithm 1 of the thesis (§5.1).

``I = alpha R + (1 - alpha) T`` (Eq. 5.2) is solved in the user's water region
Omega from two scribbles: a green one on a real object above the water (S_Pi)
and a red one on its reflection (S_Omega). The steps, on a Gaussian-downsampled
copy where the waves would disturb them:

1. R inside S_Omega by colour transfer from S_Pi (Reinhard);
2. T from alpha-tilde by gradient projection (Eq. 5.5) and Eq. 5.2, averaged;
   then T fitted jointly with the camera over the whole region (Eq. 5.9 with
   Schlick's alpha in place of Eq. 5.10), which the strokes' T only starts:
   at grazing angles (alpha ~ 1 under the strokes) Eq. 5.5 divides by
   1 - alpha ~ 0, while the nearer water, where alpha is small, still tells T;
3. training samples over Omega, each the best real-object colour in a 7 x 7
   window around its mirror position (Eqs. 5.9-5.11), the best 20 % kept;
4. the camera (theta_o, phi, optionally n) by Levenberg-Marquardt through
   Schlick's formula (Eqs. 5.6-5.8), started from the joint fit's camera;

then at full resolution the smooth alpha over Omega, R from Eq. 5.2 and, for
wavy water, the angle-weighted bilateral filter (Eqs. 5.12-5.14) and the
alpha update.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..image import luminance
from ..specs.reflection import SPEC
from .camera import Camera, reflectance_at_normal, schlick
from .filter import angle_bilateral, wave_kernel_size
from .transfer import reinhard_transfer

__all__ = ["CameraFit", "Mirrored", "StrokeSamples", "Strokes", "TransmissionFit",
           "darkest_water", "downsample", "fit_camera", "fit_transmission", "mirror_rows",
           "mirrored_windows", "stroke_samples", "training_samples", "update_alpha"]

#: |grad R|^2 below this is skipped (§5.1.2), values in [0, 1].
GRADIENT_MIN = SPEC["gradient_min"].default


@dataclass(frozen=True)
class Strokes:
    """The two scribbles as boolean masks: on the real object and on its reflection."""

    obj: np.ndarray
    reflection: np.ndarray


def downsample(image: np.ndarray, factor: int) -> np.ndarray:
    """Gaussian low-pass then decimation by ``factor`` (Algorithm 1's DOWNSAMPLING)."""
    import cv2

    if factor <= 1:
        return image.astype(np.float32, copy=True)
    h, w = image.shape[:2]
    blurred = cv2.GaussianBlur(image.astype(np.float32), (0, 0), 0.5 * factor)
    size = (max(1, round(w / factor)), max(1, round(h / factor)))
    out = cv2.resize(blurred, size, interpolation=cv2.INTER_AREA)
    return out.reshape(size[1], size[0], *image.shape[2:])


def shrink_mask(mask: np.ndarray, shape: tuple[int, int], threshold: float) -> np.ndarray:
    """A boolean mask at a smaller size: the covered fraction of each cell above ``threshold``."""
    import cv2

    cover = cv2.resize(mask.astype(np.float32), (shape[1], shape[0]),
                       interpolation=cv2.INTER_AREA)
    return cover > threshold


def top_rows(region: np.ndarray) -> np.ndarray:
    """Per column, the first row of the region (the upper boundary of Omega); -1 if none."""
    has = region.any(axis=0)
    return np.where(has, np.argmax(region, axis=0), -1)


def mirror_rows(rows: np.ndarray, cols: np.ndarray, top: np.ndarray) -> np.ndarray:
    """Rows mirrored about the region's upper boundary in their column (Fig. 5.3)."""
    return 2 * top[cols] - 1 - rows


@dataclass(frozen=True)
class StrokeSamples:
    """The gradient samples under the red stroke (§5.1.2): I, R and alpha-tilde (Eq. 5.5).

    Each gives T through Eq. 5.2, ``I = alpha R + (1 - alpha) T``.
    """

    colours: np.ndarray
    reflections: np.ndarray
    alpha: np.ndarray

    @property
    def transmission(self) -> np.ndarray:
        """The thesis's T: Eq. 5.2 solved per sample and averaged.

        Averaged in the least-squares sense (weights (1 - alpha)^2), because the
        division by 1 - alpha magnifies errors where alpha nears 1.
        """
        a = self.alpha[:, None]
        residual = self.colours - a * self.reflections
        return ((1.0 - a) * residual).sum(axis=0) / ((1.0 - a) ** 2).sum()


def stroke_samples(small: np.ndarray, strokes: Strokes, *,
                   gradient_min: float = GRADIENT_MIN) -> StrokeSamples | None:
    """The scribbles' samples for T (§5.1.2, Eqs. 5.5 and 5.2), or None where they give none.

    R under the red stroke is the Reinhard transfer of its colours to the
    green stroke's; alpha-tilde projects grad I on grad R (Eq. 5.5). At grazing
    angles alpha-tilde nears 1 and Eq. 5.2 has nothing left to divide by:
    None then, and T comes from the region alone (:func:`fit_transmission`).
    """
    reflection = reinhard_transfer(small, small[strokes.reflection], small[strokes.obj])
    gi = np.gradient(luminance(small).astype(np.float64))
    gr = np.gradient(reflection @ np.array([0.2126, 0.7152, 0.0722]))
    dot = gi[0] * gr[0] + gi[1] * gr[1]
    norm2 = gr[0] ** 2 + gr[1] ** 2
    use = strokes.reflection & (norm2 >= gradient_min)
    if not use.any():
        raise InputError("scribbles", "a red reflection stroke across edges of the reflection "
                         f"(|grad R|^2 >= {gradient_min:g} somewhere under it)",
                         "0 usable gradient samples",
                         "the region is too flat there: draw both strokes across the "
                         "reflected object's outline, or lower gradient_min for a "
                         "low-contrast photo")
    alpha = dot[use] / norm2[use]  # Eq. 5.5
    # Eq. 5.2 solved for T needs 0 < alpha < 1; a projection outside is a bad sample.
    good = (alpha > 0.0) & (alpha < 0.98)
    if not good.any():
        return None
    samples = StrokeSamples(small[use][good].astype(np.float64), reflection[use][good],
                            alpha[good])
    t = samples.transmission
    # A T outside the colour cube means the two strokes do not mirror each other well
    # enough for Eq. 5.5: the region alone decides.
    return samples if t.min() >= -0.02 and t.max() <= 1.02 else None


@dataclass(frozen=True)
class Mirrored:
    """Every region pixel p whose mirrored search window W_eps lies in the image (Eq. 5.11).

    ``y`` is p's row from the image centre, positive upward, in pixels of the
    full-resolution image (Eq. 5.7); ``colours`` are I(p), ``candidates`` the
    K = window^2 real-object colours
    R(q) of its window (row-major, as Eq. 5.11 scans it) and ``valid`` marks
    those q inside the image and outside the region; ``count`` is how many
    samples are kept (the thesis's best 20 % of the region's pixels). Colours
    are float32 (as the image); ``square`` holds each candidate's |R(q)|^2.
    """

    y: np.ndarray
    colours: np.ndarray
    candidates: np.ndarray
    valid: np.ndarray
    count: int

    @property
    def square(self) -> np.ndarray:
        return np.einsum("ikc,ikc->ik", self.candidates, self.candidates)

    def dots(self, colours: np.ndarray) -> np.ndarray:
        """R(q) . c for every candidate q of every sample, given one colour c per sample."""
        return np.matmul(self.candidates, colours[:, :, None].astype(np.float32))[:, :, 0]


def mirrored_windows(small: np.ndarray, region: np.ndarray, height: int, *, window: int,
                     keep: float) -> Mirrored:
    """The region's pixels with their mirrored search windows (Fig. 5.3, Eq. 5.11).

    ``small`` is the downsampled image of a photo ``height`` pixels tall.
    """
    from scipy.ndimage import binary_erosion

    h, w = region.shape
    # The downsampling's Gaussian blends the region's edge pixels with what lies outside
    # (the shore above all): only pixels whose neighbours are all water are samples.
    rows, cols = np.nonzero(binary_erosion(region, np.ones((3, 3), bool), border_value=1))
    centre = mirror_rows(rows, cols, top_rows(region))
    r = window // 2
    # The window must lie in the image (§5.1.3: such samples are ignored).
    inside = (centre - r >= 0) & (cols - r >= 0) & (cols + r < w)
    rows, cols, centre = rows[inside], cols[inside], centre[inside]
    dy, dx = (np.mgrid[-r:r + 1, -r:r + 1].reshape(2, -1))
    qr = centre[:, None] + dy
    qc = cols[:, None] + dx
    in_image = qr < h
    qr = np.where(in_image, qr, 0)
    y = 0.5 * height - (rows + 0.5) * (height / h)
    return Mirrored(y, small[rows, cols].astype(np.float32),
                    small[qr, qc].astype(np.float32), in_image & ~region[qr, qc],
                    round(float(keep) * int(region.sum())))


def _best(errors: np.ndarray, valid: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray]:
    """Per sample the candidate of least error (Eq. 5.11); the ``count`` best samples."""
    errors = np.where(valid, errors, np.inf)
    pick = np.argmin(errors, axis=1)
    least = errors[np.arange(len(pick)), pick]
    found = np.flatnonzero(np.isfinite(least))
    return found[np.argsort(least[found], kind="stable")][:count], pick


def training_samples(mirrored: Mirrored, transmission: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Training samples (y, alpha) for the camera fit (Eqs. 5.9-5.11).

    For every pixel p, the real-object colour R(q) in its mirrored window that
    best explains I(p) as a blend with T; the ``mirrored.count`` samples with
    the smallest error are returned as (y, alpha).
    """
    t = np.asarray(transmission, np.float32)
    pix = mirrored.colours - t
    # With d = R(q) - T: |d|^2 and (I - T) . d, expanded so that one pass over the
    # candidates does (Eqs. 5.9 and 5.10 need nothing else).
    against = mirrored.candidates @ t
    norm2 = mirrored.square - 2.0 * against + t @ t
    dot = mirrored.dots(pix) - (pix @ t)[:, None]
    alpha = np.clip(dot / np.maximum(norm2, 1e-8), 0.0, 1.0)  # Eq. 5.10
    eps = np.einsum("ic,ic->i", pix, pix)[:, None] - 2.0 * alpha * dot \
        + alpha * alpha * norm2  # Eq. 5.9, squared
    order, pick = _best(eps, mirrored.valid & (norm2 > 1e-8), mirrored.count)
    return mirrored.y[order], alpha[order, pick[order]]


def darkest_water(mirrored: Mirrored) -> np.ndarray:
    """The water colour where the reflection is weakest against its mirrored object.

    I - T = alpha (R - T) (Eq. 5.2) with alpha >= alpha_0 puts T on the ray
    from R(q) through I(p), beyond I(p): the pixels darkest relative to their
    mirror (least luminance ratio; the nearest water, where Schlick's alpha is
    smallest) bound T and start the joint fit where the strokes cannot.
    """
    weights = np.array([0.2126, 0.7152, 0.0722])
    centre = mirrored.candidates[:, mirrored.candidates.shape[1] // 2]
    ratio = (mirrored.colours @ weights) / np.maximum(centre @ weights, 1e-3)
    darkest = ratio <= np.quantile(ratio, 0.05)
    return np.median(mirrored.colours[darkest], axis=0).astype(np.float64)


@dataclass(frozen=True)
class TransmissionFit:
    """T and the camera fitted jointly: angles in radians."""

    transmission: np.ndarray
    theta_o: float
    phi: float


JOINT_KEEP = 0.4  # fraction of the samples the joint fit keeps (least trimmed squares)
JOINT_SAMPLES = 800  # at most this many pixels take part (every k-th): 5 unknowns


def fit_transmission(mirrored: Mirrored, height: int, start: np.ndarray | None = None, *,
                     ior: float, phi: float | None = None, steps: int = 40
                     ) -> TransmissionFit:
    """T with the camera, by Eq. 5.9 with alpha from the camera instead of Eq. 5.10.

    Where the strokes lie at grazing angles Eq. 5.5 cannot give T (alpha ~ 1),
    but the whole region can: at every pixel ``I - T = alpha(y) (R(q) - T)``
    with alpha(y) Schlick's (Eqs. 5.6-5.7), so the nearer water, where alpha
    is small, pins T, and the rows' changing alpha pins the camera. The fit
    minimises the least trimmed squares of that residual (the best
    ``JOINT_KEEP`` of each row's samples: it drops the pixels that no mirrored
    colour explains, such as objects standing in the water or glitter) by
    concentration steps: choose q (Eq. 5.11) and the kept samples for the
    current parameters, then fit T, theta_o and phi on them; each step lowers
    the trimmed cost. The steps creep along the valley where T and phi trade
    off, so each step is also extrapolated (2, 4, 8... times) while the
    trimmed cost keeps falling. T is bounded to the colour cube, so the fit is
    the bounded (trust-region) form of Eq. 5.8's Levenberg-Marquardt.

    Two starts for T (``start``, the strokes' T where Eq. 5.5 gives one, and
    :func:`darkest_water`; the camera at 70 and 30 degrees as in §5.1.3) take
    up to 8 steps, and the one of lower cost goes on until the parameters
    settle. n is held at ``ior``: with T free it trades off against T
    (alpha_0 shifts alpha almost uniformly where alpha is small).
    """
    from scipy.optimize import least_squares

    every = max(1, -(-len(mirrored.y) // JOINT_SAMPLES))
    slope = 2.0 * mirrored.y[::every] / height
    part = Mirrored(mirrored.y[::every], mirrored.colours[::every],
                    mirrored.candidates[::every], mirrored.valid[::every], 0)
    colours, candidates, valid = part.colours.astype(np.float64), part.candidates, part.valid
    # Trimming is per row: a row is one incident angle (Eq. 5.7), and a trimming over the
    # whole region would keep the grazing rows, where alpha ~ 1 fits any T, and drop the
    # near rows that tell T (§5.1.3 samples the entire region "to avoid bias").
    rows, row_of = np.unique(slope, return_inverse=True)
    quota = np.maximum(1, np.round(JOINT_KEEP * np.bincount(row_of, minlength=len(rows))))
    square = part.square
    alpha0 = reflectance_at_normal(ior)
    # p = theta_o, log tan(phi / 2) and T; phi within MattingParameters' 1 to 170 degrees.
    lower = [-np.inf, np.log(np.tan(np.radians(0.5))), 0.0, 0.0, 0.0]
    upper = [np.inf, np.log(np.tan(np.radians(85.0))), 1.0, 1.0, 1.0]

    def angles(p, s):  # Eq. 5.7; phi as log tan(phi / 2) keeps it in (0, 180) degrees
        view = np.exp(p[1]) if phi is None else np.tan(0.5 * phi)
        # theta past 90 degrees (above the fitted horizon) is a mirror: alpha = 1 there.
        return np.minimum(p[0] + np.arctan(s * view), 0.5 * np.pi), s * view

    def trimmed(p):
        """The trimmed cost at p, with its kept samples and their matches (Eq. 5.11)."""
        a = schlick(angles(p, slope)[0], alpha0).astype(np.float32)[:, None]
        u = part.colours - (1.0 - a) * p[2:].astype(np.float32)
        # Eq. 5.9's squared error ||u - a R(q)||^2 per candidate, alpha from the camera,
        # expanded so that one pass over the candidates does.
        err = np.einsum("ic,ic->i", u, u)[:, None] + a * a * square - 2.0 * a * part.dots(u)
        err = np.where(valid, err, np.inf)
        pick = np.argmin(err, axis=1)
        least = err[np.arange(len(pick)), pick]
        order = np.lexsort((least, row_of))  # by row, then by error within the row
        first = np.searchsorted(row_of[order], np.arange(len(rows)))
        rank = np.arange(len(order)) - first[row_of[order]]
        kept = order[(rank < quota[row_of[order]]) & np.isfinite(least[order])]
        return float(least[kept].sum()), kept, pick[kept]

    def step(p):
        """One concentration step from p: the fit on p's kept samples and matches."""
        _, kept, pick = trimmed(p)
        rgb, objects, s = colours[kept], candidates[kept, pick].astype(np.float64), slope[kept]

        def residuals(q):  # Eq. 5.2 at each kept sample, alpha from the camera
            a = schlick(angles(q, s)[0], alpha0)[:, None]
            return (rgb - a * objects - (1.0 - a) * q[2:]).ravel()

        def jacobian(q):
            theta, sv = angles(q, s)
            # d alpha / d theta of Eq. 5.6; zero past the horizon, where alpha is clamped.
            da = 5.0 * (1.0 - alpha0) * (1.0 - np.cos(theta)) ** 4 * np.sin(theta)
            da = np.where(theta < 0.5 * np.pi, da, 0.0)
            a = schlick(theta, alpha0)[:, None]
            toward = -(objects - q[2:])  # d residual / d alpha
            jac = np.zeros((len(s), 3, 5))
            jac[:, :, 0] = toward * da[:, None]
            if phi is None:
                jac[:, :, 1] = toward * (da * sv / (1.0 + sv ** 2))[:, None]
            jac[:, :, 2:] = -(1.0 - a)[:, :, None] * np.eye(3)
            return jac.reshape(-1, 5)

        return least_squares(residuals, p, jac=jacobian, method="trf", bounds=(lower, upper),
                             xtol=1e-6, ftol=1e-6).x

    def settle(p, count):
        """Up to ``count`` steps; where two steps run the same way (the slow creep along
        the valley where T and phi trade off), the step is stretched 2, 4, 8 times
        while the trimmed cost keeps falling."""
        last = None
        for _ in range(count):
            fitted = step(p)
            move = fitted - p
            if np.abs(move).max() < 1e-3:  # 0.06 degrees, 1e-3 of a colour (Eq. 5.8 refines)
                return fitted
            if last is not None and move @ last > 0.9 * np.linalg.norm(move) * np.linalg.norm(last):
                cost = trimmed(fitted)[0]
                for times in (2.0, 4.0, 8.0):
                    further = np.clip(p + times * move, lower, upper)
                    c = trimmed(further)[0]
                    if c >= cost:
                        break
                    fitted, cost = further, c
            last, p = move, fitted
        return p

    tried = []
    for colour in ([] if start is None else [start]) + [darkest_water(mirrored)]:
        p = settle(np.r_[np.radians(70.0), np.log(np.tan(np.radians(15.0))), colour], 8)
        tried.append((trimmed(p)[0], p))
    p = settle(min(tried, key=lambda item: item[0])[1], steps)
    view = 2.0 * np.arctan(np.exp(p[1])) if phi is None else phi
    return TransmissionFit(p[2:].copy(), float(p[0]), float(view))


def check_samples(count: int, needed: int) -> None:
    """Refuse a region with fewer training samples than the fit has unknowns (x 2)."""
    if count < needed:
        raise InputError("region", "a water region with real objects above it to mirror",
                         f"{count} training samples",
                         "widen the region or leave room above it for the reflected scene")


@dataclass(frozen=True)
class CameraFit:
    """The fitted camera: angles in radians, the index of refraction and the cost."""

    theta_o: float
    phi: float
    ior: float
    cost: float


def fit_camera(y: np.ndarray, alpha: np.ndarray, height: int, *, ior: float,
               fit_ior: bool = False, phi: float | None = None,
               start: tuple[float, float] = (np.radians(70.0), np.radians(30.0))) -> CameraFit:
    """Eq. 5.8 by Levenberg-Marquardt from ``start`` (theta_o, phi; the thesis's 70 and 30 deg).

    ``y`` is measured from the image centre, positive upward, in pixels of an
    image ``height`` pixels tall. ``phi`` (radians), when known (from EXIF),
    is held fixed; ``fit_ior`` also fits n.
    """
    from scipy.optimize import least_squares

    # LM has no bounds: phi enters as log tan(phi / 2), which keeps it in (0, 180) degrees.
    def unpack(p):
        theta_o = p[0]
        with np.errstate(over="ignore"):  # a trial step far out: exp overflows, phi = 180
            view = 2.0 * np.arctan(np.exp(p[1])) if phi is None else phi
        n = p[-1] if fit_ior else ior
        return theta_o, view, n

    def residuals(p):
        theta_o, view, n = unpack(p)
        theta = theta_o + np.arctan(2.0 * y / height * np.tan(0.5 * view))  # Eq. 5.7
        return alpha - schlick(theta, reflectance_at_normal(n))  # Eqs. 5.6, 5.8

    start = [start[0]] + ([np.log(np.tan(0.5 * start[1]))] if phi is None else []) \
        + ([ior] if fit_ior else [])
    check_samples(len(alpha), 2 * len(start))
    keep = np.ones(len(alpha), bool)
    for _ in range(3):
        # Eq. 5.8 over the kept samples; then samples whose residual is far outside the
        # rest (a wrong match in the search window) are dropped and the fit repeated.
        result = least_squares(lambda p, kept=keep: residuals(p)[kept], start, method="lm")
        start = result.x
        res = np.abs(residuals(result.x))
        spread = 1.4826 * np.median(res[keep])
        keep = res <= max(3.0 * spread, 1e-3)
    theta_o, view, n = unpack(result.x)
    return CameraFit(float(theta_o), float(view), float(n), float(result.cost))


def smooth_alpha(camera: Camera, region: np.ndarray, alpha0: float) -> np.ndarray:
    """Eq. 5.6 through Eq. 5.7 at every pixel of the region; 0 outside."""
    rows = np.arange(camera.height, dtype=float)
    _, y = camera.centred(rows, np.zeros_like(rows))
    theta = np.clip(camera.incident_angle(y), 0.0, 0.5 * np.pi)
    column = schlick(theta, alpha0).astype(np.float32)
    return np.where(region, column[:, None], np.float32(0.0))


def reflection_from_alpha(image: np.ndarray, alpha: np.ndarray, transmission: np.ndarray,
                          region: np.ndarray) -> np.ndarray:
    """Eq. 5.2 solved for R inside the region; 0 outside."""
    a = np.maximum(alpha, 1e-4)[..., None]
    reflection = (image - (1.0 - a) * transmission) / a
    return np.where(region[..., None], reflection, 0.0).astype(np.float32)


def update_alpha(image: np.ndarray, reflection: np.ndarray, transmission: np.ndarray,
                 region: np.ndarray, fallback: np.ndarray, alpha0: float) -> np.ndarray:
    """Algorithm 1's update: alpha by projecting I - T on R* - T, in [alpha_0, 1].

    Where R* is within 0.01 of T there is nothing to project on and the
    smooth alpha is kept.
    """
    diff = reflection - transmission
    norm2 = np.einsum("ijk,ijk->ij", diff, diff)
    alpha = np.einsum("ijk,ijk->ij", image - transmission, diff) / np.maximum(norm2, 1e-8)
    alpha = np.where(norm2 > 1e-4, np.clip(alpha, alpha0, 1.0), fallback)
    return np.where(region, alpha, 0.0).astype(np.float32)


def refine(image: np.ndarray, reflection: np.ndarray, transmission: np.ndarray,
           region: np.ndarray, alpha: np.ndarray, alpha0: float, kernel: int | None,
           sigma: float) -> tuple[np.ndarray, np.ndarray, int]:
    """The wavy-water step of Algorithm 1: filter R (Eqs. 5.12-5.14), update alpha."""
    if kernel is None:
        kernel = wave_kernel_size(image, transmission, region)
    filtered = angle_bilateral(reflection, image, transmission, region, kernel, sigma)
    return filtered, update_alpha(image, filtered, transmission, region, alpha, alpha0), kernel
