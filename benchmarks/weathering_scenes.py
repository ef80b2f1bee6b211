"""Two-material weathering scenes and their figures (issue 21), for ``bench_weathering``.

A scene is one clean material with one weathered spot: ``image``, ``roi``, the
``least`` and ``most`` picks and, where it is known, ``truth`` (the weathered
material's coverage in [0, 1]). Composites paste a real weathered texture into a
real clean photo, shaded by the clean photo's own lighting, so their truth is
the paste's alpha. The figures (:func:`figures`) are those the issue asks for:
growth, colours, relief, halo, banding, deweathering.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from scipy import ndimage

from patina.image import load, rgb_to_lab

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data"


@dataclass
class Scene:
    title: str
    image: np.ndarray
    roi: np.ndarray
    least: tuple[int, int]
    most: tuple[int, int]
    truth: np.ndarray | None
    licence: str
    tuned: bool = True     # False: held out of the tuning


def blob(shape: tuple[int, int], centre: tuple[float, float], radius: float, seed: int,
         soft: float = 1.5) -> np.ndarray:
    """A rough round spot (alpha in [0, 1]): a disc whose radius wanders by about 30 %."""
    height, width = shape
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[:height, :width].astype(np.float64)
    angle = np.arctan2(yy - centre[1], xx - centre[0])
    wobble = sum(rng.normal(0, 0.3 / k) * np.cos(k * angle + rng.uniform(0, 2 * np.pi))
                 for k in range(2, 7))
    r = np.hypot(xx - centre[0], yy - centre[1]) / (radius * (1 + wobble))
    return np.clip((1 - r) * radius / soft + 0.5, 0, 1).astype(np.float32)


def composite(clean: np.ndarray, texture: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """``texture`` (tiled) pasted into ``clean`` with ``alpha``, lit by the clean photo's shading.

    The shading is the clean photo's luminance over its mean (Eq. 4.1's S, with one
    reflectance for the whole clean material), so grooves and gradients darken the
    paste as they darken the clean surface.
    """
    height, width = clean.shape[:2]
    reps = (int(np.ceil(height / texture.shape[0])), int(np.ceil(width / texture.shape[1])), 1)
    tiled = np.tile(texture[:, :, :3], reps)[:height, :width]
    lum = clean[:, :, :3] @ np.array([0.2126, 0.7152, 0.0722], np.float32)
    shade = (lum / max(float(lum.mean()), 1e-3))[:, :, None]
    mixed = clean[:, :, :3] * (1 - alpha[:, :, None]) + tiled * shade * alpha[:, :, None]
    return np.clip(mixed, 0, 1).astype(np.float32)


def _photo(path: str, scale: float = 1.0, box: tuple[int, int, int, int] | None = None
           ) -> np.ndarray:
    image = load(DATA / path)[:, :, :3]
    if scale != 1.0:
        image = cv2.resize(image, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    if box is not None:
        x0, y0, x1, y1 = box
        image = image[y0:y1, x0:x1]
    return np.clip(image, 0, 1).astype(np.float32)


def _texture(path: str, scale: float = 1.0) -> np.ndarray:
    image = load(DATA / path)
    if image.ndim == 2:
        image = np.dstack([image] * 3)
    image = image[:, :, :3]
    if scale != 1.0:
        image = cv2.resize(image, None, fx=scale, fy=scale, interpolation=cv2.INTER_CUBIC)
    return np.clip(image, 0, 1).astype(np.float32)


def _pasted(title, clean, texture, centre, radius, seed, least, licence, tuned=True):
    alpha = blob(clean.shape[:2], centre, radius, seed)
    roi = np.zeros(clean.shape[:2], np.float32)
    roi[4:-4, 4:-4] = 1
    return Scene(title, composite(clean, texture, alpha), roi, least,
                 (int(centre[0]), int(centre[1])), alpha, licence, tuned)


def painted_metal(size: tuple[int, int] = (360, 480)) -> np.ndarray:
    """One flat paint colour under a smooth light (a left-to-right and top-down falloff)."""
    height, width = size
    yy, xx = np.mgrid[:height, :width].astype(np.float32)
    light = 0.7 + 0.3 * np.cos((xx / width - 0.3) * 2.2) * (1 - 0.25 * yy / height)
    return np.clip(np.array([0.32, 0.45, 0.62], np.float32) * light[:, :, None], 0, 1)


def scenes() -> list[Scene]:
    """The issue's two scenes and the collected two-material surfaces (see LICENCES below)."""
    rust = _texture("textures/gimp/gimp-data-extras_rust.png")
    siding = _photo("photos/walls/friends_by_Aitzol_Berasategi.jpg", 1.0, (1416, 0, 2056, 480))
    out = [
        _pasted("paint + rust (issue)", painted_metal(), rust, (300, 170), 50, 1, (60, 60),
                "synthetic paint; rust GPL (gimp-data-extras)"),
        _pasted("white siding + rust (issue)", siding, rust, (420, 300), 60, 2, (120, 100),
                "CC BY 4.0 (Berasategi) + GPL (gimp-data-extras)"),
    ]
    return out


def _lightness(image: np.ndarray) -> np.ndarray:
    return rgb_to_lab(np.ascontiguousarray(image[:, :, :3]))[:, :, 0].astype(np.float64)


def relief(lightness: np.ndarray) -> np.ndarray:
    """The high-frequency relief: L* less its 2-pixel Gaussian (the issue's measure)."""
    return lightness - ndimage.gaussian_filter(lightness, 2.0)


def figures(scene: Scene, amount: float = 0.6, dew_amount: float = 1.0, **options) -> dict:
    """The issue's figures for one scene: ours, Bandeira and Walter's and the deweathered."""
    import patina

    args = (scene.image, scene.roi, scene.least, scene.most)
    ours = patina.weather(*args, amount=amount, **options)
    base = patina.weather(*args, amount=amount, geometric_details=False, **options)
    dew = patina.deweather(*args, amount=dew_amount, **options)
    region = scene.roi > 0
    inner = ndimage.binary_erosion(region, iterations=3)
    weathered = (scene.truth > 0.5) if scene.truth is not None else ours.initial_degree >= 0.5
    clean = region & ((scene.truth < 0.02) if scene.truth is not None
                      else ours.initial_degree < 0.5)
    if scene.truth is not None:
        clean &= ~ndimage.binary_dilation(scene.truth > 0.02, iterations=3)
    weathered &= region
    lab_in = rgb_to_lab(scene.image).astype(np.float64)
    lab_out = rgb_to_lab(ours.image[:, :, :3]).astype(np.float64)
    light_in, light_out = lab_in[:, :, 0], lab_out[:, :, 0]
    light_base, light_dew = _lightness(base.image), _lightness(dew.image)
    new = clean & inner & (ours.degree >= 0.9)
    grown = ours.degree >= 0.5
    labels, _ = ndimage.label(grown)
    root = labels[scene.most[1], scene.most[0]]
    connected = float((labels[grown & clean] == root).mean()) if (grown & clean).any() \
        else float("nan")
    lo_box, hi_box = (np.percentile(lab_in[weathered], q, axis=0) for q in (1, 99))
    inside = ((lab_out[new] >= lo_box) & (lab_out[new] <= hi_box)).mean(axis=0).min()
    r_in, r_out, r_base = relief(light_in), relief(light_out), relief(light_base)
    patch_relief = float(r_in[weathered & inner].std())
    tails = [np.percentile(light_in[m], (5, 95)) for m in (clean, weathered)]
    low = min(t[0] for t in tails) - 5
    high = max(t[1] for t in tails) + 5
    was_inside = (light_in >= low) & (light_in <= high)

    def halo(light):
        return int((region & was_inside & ((light < low) | (light > high))).sum())

    far = inner & (ndimage.distance_transform_edt(~grown) > 24) & clean

    def steps(value):
        dx = np.abs(np.diff(value, axis=1))[far[:, 1:] & far[:, :-1]]
        dy = np.abs(np.diff(value, axis=0))[far[1:] & far[:-1]]
        return float(np.percentile(np.concatenate([dx, dy]), 99)) if dx.size + dy.size \
            else float("nan")

    dew_patch = weathered & inner & ndimage.binary_erosion(weathered, iterations=3)
    lab_dew = rgb_to_lab(dew.image[:, :, :3]).astype(np.float64)
    clean_mean = lab_in[clean].mean(axis=0)
    r_dew = relief(light_dew)
    return {
        "ours": ours, "base": base, "dew": dew,
        "growth": float(new.sum() / max(1, weathered.sum())),
        "connected": connected,
        "colours in rust": float(inside) if new.any() else float("nan"),
        "relief / patch": float(r_out[new].std() / patch_relief) if new.any() else float("nan"),
        "relief / B-W": float(r_out[new].std() / max(r_base[new].std(), 1e-9))
        if new.any() else float("nan"),
        "B-W relief / patch": float(r_base[new].std() / patch_relief) if new.any()
        else float("nan"),
        "halo": halo(light_out), "halo B-W": halo(light_base), "halo dew": halo(light_dew),
        "steps": steps(light_out - light_in), "steps B-W": steps(light_base - light_in),
        "photo steps": steps(light_in),
        "clean degree p99": float(np.percentile(ours.initial_degree[clean], 99)),
        "dew dE": float(np.linalg.norm(lab_dew[dew_patch].mean(axis=0) - clean_mean))
        if dew_patch.any() else float("nan"),
        "dew texture": float(r_dew[dew_patch].std() / max(r_in[clean & inner].std(), 1e-9))
        if dew_patch.any() else float("nan"),
    }
