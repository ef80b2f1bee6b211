"""Two-material weathering scenes and their figures (issue 21), for ``bench_weathering``.

A scene is one clean material with one weathered spot: ``image``, ``roi``, the
``least`` and ``most`` picks and, where it is known, ``truth`` (the weathered
material's coverage in [0, 1]). Composites paste a real weathered texture into a
real clean photo, shaded by the clean photo's own lighting, so their truth is
the paste's alpha. The figures (:func:`figures`) are those the issue asks for:
growth, colours, relief, halo, banding, deweathering.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from scipy import ndimage, special

from patina.commands.weathering import paste_shaded, rough_spot
from patina.image import load, rgb_to_lab

# The shared data folder: PATINA_DATA (as the data tests take it), else beside the checkout.
DATA = Path(os.environ.get("PATINA_DATA") or Path(__file__).resolve().parents[1] / ".." / "shared"
            / "data")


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
        image = image[:, :, None]
    image = np.repeat(image, 3, axis=2) if image.shape[2] < 3 else image[:, :, :3]
    if scale != 1.0:
        image = cv2.resize(image, None, fx=scale, fy=scale, interpolation=cv2.INTER_CUBIC)
    return np.clip(image, 0, 1).astype(np.float32)


def typical_pixel(image: np.ndarray, allowed: np.ndarray) -> tuple[int, int]:
    """(x, y) of the allowed pixel whose 5 x 5 mean is nearest the allowed pixels' median
    colour: where a user picks "the clean material" (or, on its own, "the stain")."""
    lab = rgb_to_lab(cv2.blur(image, (5, 5)))
    median = np.median(lab[allowed], axis=0)
    distance = np.where(allowed, np.linalg.norm(lab - median, axis=-1), np.inf)
    y, x = np.unravel_index(np.argmin(distance), distance.shape)
    return int(x), int(y)


def _pasted(title, clean, texture, centre, radius, seed, licence, tuned=True, typical=False):
    """A composite scene; ``typical``: the most-weathered pick is the paste's most typical
    pixel (where a user picks the stain) instead of its centre."""
    alpha = rough_spot(clean.shape[:2], centre, radius, seed)
    roi = np.zeros(clean.shape[:2], np.float32)
    roi[4:-4, 4:-4] = 1
    yy, xx = np.mgrid[: clean.shape[0], : clean.shape[1]]
    far = (np.hypot(xx - centre[0], yy - centre[1]) > 2 * radius) & (roi > 0)
    far &= ndimage.binary_erosion(roi > 0, iterations=8)
    image = paste_shaded(clean, texture, alpha, centre)
    most = typical_pixel(image, ndimage.binary_erosion(alpha > 0.98, iterations=3)) \
        if typical else (int(centre[0]), int(centre[1]))
    return Scene(title, image, roi, typical_pixel(clean, far), most, alpha, licence, tuned)


def painted_metal(size: tuple[int, int] = (360, 480)) -> np.ndarray:
    """One flat paint colour under a smooth light (a left-to-right and top-down falloff)."""
    height, width = size
    yy, xx = np.mgrid[:height, :width].astype(np.float32)
    light = 0.7 + 0.3 * np.cos((xx / width - 0.3) * 2.2) * (1 - 0.25 * yy / height)
    return np.clip(np.array([0.32, 0.45, 0.62], np.float32) * light[:, :, None], 0, 1)


def sun_and_shadow(image: np.ndarray, edge: float, face: tuple[int, int]) -> np.ndarray:
    """``image`` under a cast shadow and a sunlit face (the failures of issue 21's held-out
    cement and deck, on a surface whose truth is known).

    The shadow covers the pixels left of the line x = edge + 0.6 y, at 0.45 of the light,
    with a 2-pixel penumbra; the face, the columns ``face`` (x0, x1), is at 1.35 of it.
    """
    height, width = image.shape[:2]
    yy, xx = np.mgrid[:height, :width].astype(np.float32)
    lit = special.expit((xx - edge - 0.6 * yy) / 2.0)
    light = 0.45 + 0.55 * lit
    light[:, face[0]:face[1]] *= 1.35
    return np.clip(image * light[:, :, None], 0, 1).astype(np.float32)


def dark_gaps(image: np.ndarray, spacing: int, width: int) -> np.ndarray:
    """``image`` as boards: a dark gap (0.2 of the light, bluish as a gap's sky-lit depth)
    ``width`` pixels wide every ``spacing`` rows (the held-out deck's failure: gaps that
    connect the grime to the whole surface)."""
    rows = (np.arange(image.shape[0]) % spacing < width).astype(np.float32)
    depth = ndimage.gaussian_filter1d(rows, 1.0)[:, None, None]
    gap = np.array([0.15, 0.18, 0.3], np.float32)
    return np.clip(image * (1 - depth) + image * gap * depth, 0, 1).astype(np.float32)


def _stained_concrete() -> Scene:
    """The fig-bowl photo's concrete with its own dark stains (a real surface, no truth).

    The picks are automatic: the concrete's most typical pixel, and the darkest
    spot after a 9-pixel blur (the stain).
    """
    image = _photo("photos/weathered/Picture_0B_by_freespace.jpg", 0.25, (0, 230, 140, 435))
    roi = np.zeros(image.shape[:2], np.float32)
    roi[4:-4, 4:-4] = 1
    inner = ndimage.binary_erosion(roi > 0, iterations=8)
    light = np.where(inner, cv2.blur(image, (9, 9)).mean(axis=-1), np.inf)
    y, x = np.unravel_index(np.argmin(light), light.shape)
    return Scene("stained concrete (real)", image, roi, typical_pixel(image, inner),
                 (int(x), int(y)), None, "CC BY 4.0 (Trevor Freespace, lomiri-wallpapers)",
                 tuned=False)


def scenes() -> list[Scene]:
    """The issue's two scenes, eight collected two-material surfaces and three for tuning.

    ``tuned``: the issue's two scenes (and the suite's synthetic plate) were
    looked at while choosing the method's constants, and concrete + moss and
    plaster + mud while choosing the test for stages, the cement block and the wood
    planks while choosing W_l(1) from the spot's material and leaving the parts apart from
    it as they are; the last three were made
    to reproduce the held-out scenes' failures (a cast shadow and a sunlit face,
    dark joints through the spot, a dark clean material) and tuned on; the
    others are held out.
    """
    rust = _texture("textures/gimp/gimp-data-extras_rust.png")
    moss = _photo("photos/weathered/OneStandsOut_2560x1600.jpg", 0.3, (40, 40, 280, 280))
    log_moss = _photo("photos/weathered/mossy_log.jpg", 1.0, (600, 150, 760, 310))
    dirt = _texture("textures/gimp/gimp-data-extras_dirt.png", 2.0)
    mud = _texture("textures/gimp/gimp-data-extras_drymud.png")
    siding = _photo("photos/walls/friends_by_Aitzol_Berasategi.jpg", 1.0, (1416, 0, 2056, 480))
    cement = _photo("photos/walls/raw-cement-block.jpg", 1.0, (90, 150, 410, 390))
    concrete = _photo("photos/weathered/Picture_0B_by_freespace.jpg", 0.25, (0, 200, 150, 435))
    planks = _photo("photos/walls/BytheWater_2560x1600.jpg", 0.25, (160, 230, 640, 400))
    slate = np.tile(_texture("textures/gimp/gimp-data_Stone_slate.png"), (2, 3, 1))
    wall = _texture("textures/krita/Rough_Wall_With_Impasto.png", 0.6)
    metal = np.tile(_texture("textures/gimp/gimp-data-extras_worn_metal_chex.png"), (2, 3, 1))
    cracked = sun_and_shadow(np.tile(_texture("textures/gimp/gimp-data_Stone_cracked.png"),
                                     (2, 3, 1)), 120, (330, 400))
    boards = dark_gaps(np.tile(_texture("textures/gimp/gimp-data_Stone_ground1.png", 1.5),
                               (2, 3, 1)), 48, 5)
    granite = np.tile(_texture("textures/gimp/gimp-data-extras_granite2.png"), (3, 4, 1))
    gpl = "GPL (gimp-data-extras)"
    return [
        _pasted("paint + rust (issue)", painted_metal(), rust, (300, 170), 50, 1,
                "synthetic paint; rust " + gpl),
        _pasted("white siding + rust (issue)", siding, rust, (420, 300), 60, 2,
                "CC BY 4.0 (Berasategi, lomiri-wallpapers) + " + gpl),
        _pasted("cement block + grime", cement, dirt, (200, 110), 40, 3,
                "CC BY-SA 3.0 (Achim Hering) + " + gpl),
        _pasted("concrete + moss", concrete, moss, (70, 120), 35, 4,
                "CC BY 4.0 (Freespace) + LGPL-3 (plasma-workspace-wallpapers)"),
        _pasted("wood planks + grime", planks, dirt, (300, 100), 40, 5,
                "LGPL-3 (plasma-workspace-wallpapers) + " + gpl),
        _pasted("slate + moss", slate, log_moss, (190, 120), 45, 6,
                "GPL (gimp-data) + GPL-2+ (tuxpaint-data)", tuned=False),
        _pasted("plaster + dried mud", wall, mud, (150, 160), 45, 7,
                "GPL/LGPL (krita-data) + " + gpl),
        _pasted("worn metal + rust", metal, rust, (250, 130), 45, 8, gpl, tuned=False),
        _stained_concrete(),
        # Tuning scenes for the held-out failures: shadow and sun, dark joints, dark stone.
        _pasted("cracked stone + grime, shadow and sun", cracked, dirt, (250, 150), 45, 9,
                "GPL (gimp-data) + " + gpl, typical=True),
        _pasted("sandy boards + grime over dark gaps", boards, dirt, (200, 140), 45, 10,
                "GPL (gimp-data) + " + gpl, typical=True),
        _pasted("dark granite + rust", granite, rust, (250, 150), 45, 11, gpl,
                typical=True),
    ]


def _lightness(image: np.ndarray) -> np.ndarray:
    return rgb_to_lab(np.ascontiguousarray(image[:, :, :3]))[:, :, 0].astype(np.float64)


def relief(lightness: np.ndarray) -> np.ndarray:
    """The high-frequency relief: L* less its 2-pixel Gaussian (the issue's measure)."""
    return lightness - ndimage.gaussian_filter(lightness, 2.0)


def figures(scene: Scene, amount: float = 0.6, dew_amount: float = 1.0, **options) -> dict:
    """The issue's figures for one scene: ours, ours without details and the deweathered."""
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
    new = clean & inner & (ours.degree >= 0.9) & (ours.initial_degree < 0.5)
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

    def beyond(light):
        return (light < low) | (light > high)

    def halo(light):
        return int((region & was_inside & beyond(light)).sum())

    # The weathered material's own pixels beyond the tails (a rust's black pits and bright
    # flecks on dark granite: 3 % of them): grown rust that copies it has its share too.
    own_share = float(beyond(light_in)[weathered & inner].mean())
    # The pixels that took the weathered material's look: their degree rose, to 0.5 at least.
    moved = region & (ours.degree >= 0.5) & (ours.degree > ours.initial_degree + 0.01)

    far = inner & (ndimage.distance_transform_edt(~grown) > 24) & clean

    def steps(value):
        dx = np.abs(np.diff(value, axis=1))[far[:, 1:] & far[:, :-1]]
        dy = np.abs(np.diff(value, axis=0))[far[1:] & far[:-1]]
        return float(np.percentile(np.concatenate([dx, dy]), 99)) if dx.size + dy.size \
            else float("nan")

    dew_patch = weathered & inner & ndimage.binary_erosion(weathered, iterations=3)
    # Deweathering far from the weathered spot: the clean material stays as it is (a deck's
    # gaps, read as the grime, were filled with wood).
    dew_far = clean & inner & (ndimage.distance_transform_edt(~weathered) > 24)
    lab_dew = rgb_to_lab(dew.image[:, :, :3]).astype(np.float64)
    clean_mean = lab_in[clean].mean(axis=0)
    r_dew = relief(light_dew)
    session_two = patina.weathering.WeatheringSession(*args, geometric_details=False, **options)
    return {
        "ours": ours, "base": base, "dew": dew, "two materials": session_two._target.two_materials,
        "growth": float(new.sum() / max(1, weathered.sum())),
        "connected": connected,
        "colours in rust": float(inside) if new.any() else float("nan"),
        "relief / patch": float(r_out[new].std() / patch_relief) if new.any() else float("nan"),
        "relief / no-details": float(r_out[new].std() / max(r_base[new].std(), 1e-9))
        if new.any() else float("nan"),
        "no-details relief / patch": float(r_base[new].std() / patch_relief) if new.any()
        else float("nan"),
        "halo": halo(light_out), "halo no-details": halo(light_base), "halo dew": halo(light_dew),
        "own share": own_share,
        "grown share": float(beyond(light_out)[moved].mean()) if moved.any() else float("nan"),
        "halo over own": max(0, halo(light_out) - int(np.ceil(own_share * moved.sum()))),
        "steps": steps(light_out - light_in), "steps no-details": steps(light_base - light_in),
        "photo steps": steps(light_in),
        "clean degree p99": float(np.percentile(ours.initial_degree[clean], 99)),
        "dew dE": float(np.linalg.norm(lab_dew[dew_patch].mean(axis=0) - clean_mean))
        if dew_patch.any() else float("nan"),
        "dew far change": float(np.percentile(np.abs(light_dew - light_in)[dew_far], 99))
        if dew_far.any() else float("nan"),
        "dew texture": float(r_dew[dew_patch].std() / max(r_in[clean & inner].std(), 1e-9))
        if dew_patch.any() else float("nan"),
    }


def contact_sheet(rows: list[tuple[str, list[np.ndarray]]], path: Path, cell: int = 300,
                  captions: tuple[str, ...] = ("input", "with details", "--no-details",
                                               "deweathered")) -> None:
    """One row per scene: its title, then each image scaled to ``cell`` wide, captioned."""
    from PIL import Image, ImageDraw

    gap, title_h = 8, 20
    scaled = []
    for title, images in rows:
        ims = [Image.fromarray(np.round(np.clip(a[:, :, :3], 0, 1) * 255).astype(np.uint8))
               for a in images]
        ims = [im.resize((cell, max(1, round(cell * im.height / im.width))),
                         Image.Resampling.LANCZOS) for im in ims]
        scaled.append((title, ims))
    width = gap + len(captions) * (cell + gap)
    height = gap + sum(title_h + ims[0].height + gap for _, ims in scaled)
    sheet = Image.new("RGB", (width, height), (32, 32, 32))
    draw = ImageDraw.Draw(sheet)
    y = gap
    for title, ims in scaled:
        draw.text((gap, y + 3), title, fill=(240, 240, 240))
        for k, im in enumerate(ims):
            x = gap + k * (cell + gap)
            sheet.paste(im, (x, y + title_h))
            draw.text((x + 4, y + title_h + 4), captions[k], fill=(255, 255, 0))
        y += title_h + ims[0].height + gap
    path.parent.mkdir(parents=True, exist_ok=True)
    sheet.save(path)
