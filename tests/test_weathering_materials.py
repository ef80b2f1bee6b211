"""Weathering on one clean material with one weathered spot (issue 21): synthetic scenes.

Each scene is a painted plate under a smooth light, with dark grooves (shading,
not weathering) and a rough rust spot whose degree map is known (the spot's
mask). The clean plate without the spot is known too, for deweathering.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

import patina
from patina.image import rgb_to_lab
from patina.weathering import WeatheringSession
from patina.weathering.appearance import (
    degree_map,
    material_degree,
    sample_color,
    sample_pixels,
)
from patina.weathering.decompose import split_materials

PAINT = np.array([0.34, 0.47, 0.62], np.float32)   # blue-grey paint
RUST = np.array([0.55, 0.27, 0.10], np.float32)    # rust brown
SIZE = (112, 144)
CENTRE, RADIUS = (96, 56), 18


def plate(seed: int = 0, grooves: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(image, the clean plate without the spot, the spot's degree: 1 inside, 0 outside)."""
    height, width = SIZE
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[:height, :width].astype(np.float32)
    light = 0.72 + 0.28 * np.cos((xx / width - 0.35) * 2.4) * (1 - 0.2 * yy / height)
    if grooves:  # two dark joints across the plate, 3 px wide
        for y in (30, 78):
            light *= 1 - 0.45 * np.exp(-((yy - y) ** 2) / 2.0)
    pits = ndimage.gaussian_filter(rng.standard_normal(SIZE), 1.2)
    rough = np.clip(1 + 1.4 * pits / pits.std() * 0.25, 0.25, 1.6)
    spot = (np.hypot(xx - CENTRE[0], yy - CENTRE[1]) <= RADIUS).astype(np.float32)
    clean = PAINT * light[:, :, None]
    image = np.where(spot[:, :, None] > 0, RUST * (light * rough)[:, :, None], clean)
    return np.clip(image, 0, 1).astype(np.float32), np.clip(clean, 0, 1), spot


LEAST, MOST = (20, 50), CENTRE


@pytest.fixture(scope="module")
def scene():
    image, clean, spot = plate()
    roi = np.zeros(SIZE, np.float32)
    roi[2:-2, 2:-2] = 1
    return image, clean, spot, roi


@pytest.fixture(scope="module")
def results(scene):
    image, _, _, roi = scene
    args = (image, roi, LEAST, MOST)
    return {"ours": patina.weather(*args, amount=0.6),
            "base": patina.weather(*args, amount=0.6, geometric_details=False),
            "dew": patina.deweather(*args, amount=1.0)}


def lightness(image: np.ndarray) -> np.ndarray:
    return rgb_to_lab(image[:, :, :3])[:, :, 0].astype(np.float64)


def relief(image: np.ndarray) -> np.ndarray:
    """The issue's relief: L* less its 2-pixel Gaussian."""
    light = lightness(image)
    return light - ndimage.gaussian_filter(light, 2.0)


def band(spot: np.ndarray, width: int = 3) -> np.ndarray:
    return ndimage.binary_dilation(spot > 0, iterations=width) & \
        ndimage.binary_dilation(spot == 0, iterations=width)


def test_the_degree_is_the_material_not_the_shading(scene, results):
    image, _, spot, roi = scene
    degree = results["ours"].initial_degree
    away = (roi > 0) & ~band(spot) & ndimage.binary_erosion(roi > 0, iterations=3)
    # Grooves, the light's falloff and the rust's pits: none moves the degree.
    assert np.abs(degree - spot)[away].max() < 0.01
    # Bandeira and Walter's projection reads the grooves as part-way to rust (the failure).
    lab = rgb_to_lab(image)
    region = roi > 0
    picks = [sample_pixels(pick, region, "pick") for pick in (LEAST, MOST)]
    colours = [sample_color(lab, pixels) for pixels in picks]
    projected = degree_map(lab, *colours, luminance_weight=0.5)
    assert projected[away & (spot == 0)].max() > 0.15
    _, two = material_degree(lab, projected, region, picks, luminance_weight=0.5)
    assert two


def test_growth_from_the_spot_with_the_rusts_colours_and_relief(scene, results):
    image, _, spot, roi = scene
    ours, base = results["ours"], results["base"]
    inner = ndimage.binary_erosion(roi > 0, iterations=3)
    new = inner & (spot == 0) & ~band(spot, 1) & (ours.degree >= 0.9)
    assert new.sum() >= 0.5 * spot.sum()                       # it grows...
    labels, _ = ndimage.label(ours.degree >= 0.5)
    assert np.all(labels[new] == labels[MOST[1], MOST[0]])      # ... from the spot
    lab_in, lab_out = rgb_to_lab(image), rgb_to_lab(ours.image)
    rust = ndimage.binary_erosion(spot > 0, iterations=2)
    low, high = (np.percentile(lab_in[rust], q, axis=0) for q in (1, 99))
    inside = ((lab_out[new] >= low) & (lab_out[new] <= high)).mean(axis=0)
    assert inside.min() >= 0.95                                 # the rust's own colours
    median_gap = np.abs(np.median(lab_out[new], axis=0) - np.median(lab_in[rust], axis=0))
    assert median_gap[1:].max() < 5.0
    patch = relief(image)[rust].std()
    assert relief(ours.image)[new].std() >= 0.5 * patch         # and its relief
    assert relief(ours.image)[new].std() >= 1.5 * relief(base.image)[new].std()


def second_spot() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(image, spot, other, roi): the plate with a second, smaller rust spot ``other``."""
    image, _, spot = plate()
    yy, xx = np.mgrid[: SIZE[0], : SIZE[1]]
    other = np.hypot(xx - 30, yy - 95) <= 6
    image = np.where(other[:, :, None], image[CENTRE[1], CENTRE[0]], image).astype(np.float32)
    roi = np.zeros(SIZE, np.float32)
    roi[2:-2, 2:-2] = 1
    return image, spot, other, roi


def test_only_the_picked_spot_grows():
    # A second, smaller rust spot on the plate is weathered material too, but the
    # growth comes from the most-weathered pick: a plaster's dark pits read as mud
    # seeded grey-ringed blobs all over it (growth 0.04 -> 0.96 of the patch there).
    image, spot, other, roi = second_spot()
    out = patina.weather(image, roi, LEAST, MOST, amount=0.6)
    assert out.initial_degree[ndimage.binary_erosion(other, iterations=2)].min() >= 0.99
    around = ndimage.binary_dilation(other, iterations=6) & \
        ~ndimage.binary_dilation(other, iterations=2)
    assert out.degree[around].max() < 0.05   # rust, that does not spread
    grown = (out.degree >= 0.9) & (spot == 0) & ~other
    assert grown.sum() >= 0.5 * spot.sum()                   # while the picked spot does


def test_the_fronts_edge_has_the_rusts_hues(scene, results):
    # The rust's dark pits on a part-way W(d') at the front's edge were blue-black dots
    # (hue p1 40.7 degrees against the rust's 47.1).
    image, _, spot, roi = scene
    ours = results["ours"]
    new = (ours.degree >= 0.5) & (spot == 0) & (roi > 0)
    edge = new & ndimage.binary_dilation(~new & (spot == 0), iterations=2)
    rust = ndimage.binary_erosion(spot > 0, iterations=2)

    def hues(lab):
        return np.degrees(np.arctan2(lab[:, 2], lab[:, 1]))

    low, high = np.percentile(hues(rgb_to_lab(image)[rust]), (1, 99))
    got = np.percentile(hues(rgb_to_lab(ours.image)[edge]), (1, 99))
    assert edge.sum() > 100
    assert got[0] >= low - 2 and got[1] <= high + 2


def test_the_lighting_under_the_patch_meets_the_clean_materials_all_round():
    # A dark groove above the patch and a light falloff across it: a wide average
    # there took in the groove (0.019 darker on average, 0.067 at worst: a grey ghost
    # when deweathering); a clean island inside the patch is not the clean lighting.
    height, width = 96, 128
    yy, xx = np.mgrid[:height, :width]
    lighting = np.ones((height, width), np.float32)
    lighting[14:20] = 0.5
    lighting *= (0.8 + 0.4 * xx / width).astype(np.float32)
    patch = np.hypot(xx - 64, yy - 50) <= 22
    degree = patch.astype(np.float32)
    degree[49:51, 63:65] = 0.0
    shading = np.where(patch, 0.3, lighting).astype(np.float32)
    shading[49:51, 63:65] = 3.0
    coarse = split_materials(shading, degree, np.ones_like(patch), 0.01)
    inside = degree > 0
    error = (coarse - lighting)[inside]
    assert np.abs(error).max() < 0.04 and abs(error.mean()) < 0.005


def test_no_halo(scene, results):
    image, _, spot, roi = scene
    light_in = lightness(image)
    clean = (roi > 0) & (spot == 0) & ~band(spot)
    rust = ndimage.binary_erosion(spot > 0, iterations=2)
    tails = [np.percentile(light_in[m], (5, 95)) for m in (clean, rust)]
    low, high = min(t[0] for t in tails) - 5, max(t[1] for t in tails) + 5
    within = (roi > 0) & (light_in >= low) & (light_in <= high)
    grown = (results["ours"].degree >= 0.5) & (spot == 0)
    for name, allowed in (("ours", 0.01 * grown.sum()), ("dew", 0)):
        light = lightness(results[name].image)
        became = within & ((light < low) | (light > high))
        # New rust copies the rust's darkest pits; in the grooves' shadow a few of them
        # fall below the photo's own rust (a lit patch), 8 of 1,700 new pixels here.
        assert became.sum() <= allowed, name


def test_far_from_the_spot_the_change_is_as_smooth_as_the_photo(scene, results):
    image, _, _, roi = scene
    ours = results["ours"]
    far = ndimage.binary_erosion(roi > 0, iterations=3) & \
        (ndimage.distance_transform_edt(ours.degree < 0.5) > 12)
    change = lightness(ours.image) - lightness(image)

    def p99_steps(value):
        pairs = [(np.abs(np.diff(value, axis=a)), far[1:] & far[:-1] if a == 0
                  else far[:, 1:] & far[:, :-1]) for a in (0, 1)]
        return np.percentile(np.concatenate([d[m] for d, m in pairs]), 99)

    assert far.sum() > 0.3 * far.size
    assert p99_steps(change) <= p99_steps(lightness(image))
    assert np.abs(change[far]).max() < 0.5  # the clean plate far away stays as it was


def test_intermediate_degrees_are_the_boundarys_own_pixels(scene):
    image, _, spot, roi = scene
    session = WeatheringSession(image, roi, LEAST, MOST)
    table = session.new_table
    lab = rgb_to_lab(image)
    ring = band(spot, 2) & (roi > 0)
    # Between the materials the map holds the boundary's colours, not the grooves'
    # darker paint or the rust's pits that project part-way between the samples.
    low, high = np.percentile(lab[ring][:, 0], [1, 99])
    assert table[:, 0].min() >= low - 1 and table[:, 0].max() <= high + 1


def test_a_photo_of_stages_keeps_bandeira_and_walters_degrees():
    # Paint that turns to rust across the plate: every stage between the two is there.
    height, width = 48, 96
    t = np.clip((np.arange(width) - 16) / 64, 0, 1)[None, :, None]
    image = np.broadcast_to(PAINT * (1 - t) + RUST * t, (height, width, 3)).astype(np.float32)
    roi = np.ones((height, width), np.float32)
    session = WeatheringSession(image, roi, (8, 24), (88, 24))
    assert not session._target.two_materials
    lab = rgb_to_lab(image)
    colours = [sample_color(lab, sample_pixels(p, roi > 0, "pick")) for p in ((8, 24), (88, 24))]
    projected = degree_map(lab, *colours, luminance_weight=0.5)
    np.testing.assert_array_equal(session.d0, projected)
    assert np.all(np.diff(session.d0[24, 16:80]) > 0)  # every stage, in order


def test_deweathering_gives_the_clean_plate_without_a_ghost(scene, results):
    image, clean, spot, roi = scene
    dew = results["dew"]
    patch = (spot > 0) | band(spot, 2)
    lab_dew, lab_clean = rgb_to_lab(dew.image), rgb_to_lab(clean)
    error = np.linalg.norm(lab_dew - lab_clean, axis=-1)
    assert error[patch].mean() < 3.0 and np.percentile(error[patch], 95) < 6.0
    # Its texture is the paint's (smooth), not the rust's pits.
    assert relief(dew.image)[patch].std() < 1.5 * relief(clean)[patch].std() + 0.3
    base = patina.deweather(image, roi, LEAST, MOST, amount=1.0, geometric_details=False)
    assert relief(base.image)[patch].std() > 3 * relief(dew.image)[patch].std()


def test_amount_zero_brush_and_region_on_two_materials(scene):
    image, _, _, roi = scene
    session = WeatheringSession(image, roi, LEAST, MOST)
    np.testing.assert_array_equal(session.set_amount(0.0), image)
    out = session.set_amount(0.8)
    np.testing.assert_array_equal(out[roi == 0], image[roi == 0])
    session.set_amount(0.0)
    box = session.dab(40, 50, radius=10, speed=1.0, falloff="constant")
    changed = np.any(session.image != image, axis=-1)
    assert changed.any()
    ys, xs = np.nonzero(changed)
    assert box[0] <= ys.min() and ys.max() < box[1] and box[2] <= xs.min() and xs.max() < box[3]


@pytest.mark.parametrize("which", ["GEAR", "BARK"])
def test_the_demos_gear_and_bark_hold_stages(which):
    # Their photos hold every stage between clean and weathered: Bandeira and Walter's
    # degrees and appearance map stay as they were (outputs bit-identical to before).
    from patina.commands import weathering as command
    from patina.samples import load_sample

    scene = getattr(command, which)
    y0, y1, x0, x1 = scene["crop"]
    image = load_sample(scene["sample"])[y0:y1, x0:x1]
    session = WeatheringSession(image, scene["roi"](image.shape[:2]), scene["least"],
                                scene["most"], geometric_details=False)
    assert not session._target.two_materials


def test_dark_gaps_through_the_spot_stay_the_clean_material():
    # A deck's gaps, in the dark between its boards, were read as the grime they cross
    # and carried it along every board (growth 9.5x the patch on the held-out deck).
    image, _, spot = plate(grooves=False)
    gaps = ((np.arange(SIZE[0]) - 10) % 24 < 4)[:, None] & np.ones(SIZE, bool)
    image = np.where(gaps[:, :, None], image * np.float32(0.2),
                     image).astype(np.float32)
    roi = np.zeros(SIZE, np.float32)
    roi[2:-2, 2:-2] = 1
    out = patina.weather(image, roi, LEAST, MOST, amount=0.6)
    away = gaps & (ndimage.distance_transform_edt(spot == 0) > 4) & (roi > 0)
    assert out.initial_degree[away].max() < 0.01
    far = gaps & (ndimage.distance_transform_edt(spot == 0) > 2 * RADIUS) & (roi > 0)
    assert far.any() and out.degree[far].max() < 0.5


def test_a_cast_shadow_and_a_sunlit_face_are_the_clean_materials_light():
    # Grey stone with a light pinkish grime spot: in L* a shadow and a sunlit face lie
    # part-way to the grime, so the stone looked like a photo of stages (and kept Bandeira
    # and Walter's degrees); its chroma (Eq. 4.1 gives shading none) tells that the stone
    # in the shadow and in the sun is the stone.
    _, _, spot = plate(grooves=False)
    rng = np.random.default_rng(1)
    rough = 1 + 0.15 * ndimage.gaussian_filter(rng.standard_normal(SIZE), 1.0) / 0.28
    xx = np.arange(SIZE[1])[None, :] + np.zeros(SIZE)
    light = np.where(xx < 0.45 * SIZE[1], 0.45, 1.0) * np.where(xx > 0.85 * SIZE[1], 1.35, 1.0)
    colour = np.where(spot[:, :, None] > 0, np.array([0.72, 0.62, 0.58]) * rough[:, :, None],
                      np.array([0.42, 0.42, 0.43]))
    image = np.clip(colour * light[:, :, None], 0, 1).astype(np.float32)
    roi = np.zeros(SIZE, np.float32)
    roi[2:-2, 2:-2] = 1
    session = WeatheringSession(image, roi, (80, 20), MOST)
    assert session._target.two_materials
    away = (roi > 0) & ~band(spot)
    assert np.abs(session.d0 - spot)[away].max() < 0.01


def test_the_weathered_reflectance_is_the_spots():
    # A lighter area elsewhere that reads as the weathered material (a cement block's
    # sunlit face as light as its grime) is not the spot's material: in W_l(1) it made the
    # grown grime 4 L* lighter than the grime, past its own lightest pixels.
    image, _, spot = plate(grooves=False)
    yy, xx = np.mgrid[: SIZE[0], : SIZE[1]]
    other = (xx >= 8) & (xx < 48) & (yy >= 80) & (yy < 108)
    image = np.where(other[:, :, None], np.clip(RUST * np.float32(1.6), 0, 1),
                     image).astype(np.float32)
    roi = np.zeros(SIZE, np.float32)
    roi[2:-2, 2:-2] = 1
    session = WeatheringSession(image, roi, LEAST, MOST)
    assert session._target.two_materials
    assert session.d0[ndimage.binary_erosion(other, iterations=2)].min() >= 0.99
    rust = ndimage.binary_erosion(spot > 0, iterations=2)
    spots = np.median(rgb_to_lab(image)[rust][:, 0])
    assert abs(session.new_table[-1, 0] - spots) < 1.0


def test_parts_apart_from_the_spot_stay_unless_painted():
    # Parts read as the weathered material apart from the picked spot (a deck's gaps, a
    # siding's groove, a cement block's sunlit face) were filled with the clean material
    # when deweathering the region (p99 |dL*| 75, 51 far from the patch); the amount moves
    # the spot, the brush reaches every part.
    image, spot, other, roi = second_spot()
    session = WeatheringSession(image, roi, LEAST, MOST)
    part = ndimage.binary_dilation(other, iterations=3) & (session.initial_degree >= 0.5)
    assert part.sum() >= 0.9 * other.sum()
    rust = ndimage.binary_erosion(spot > 0, iterations=2)
    for mode in ("deweather", "weather"):
        out = session.set_amount(1.0, mode=mode)
        np.testing.assert_array_equal(out[part], image[part])
    out = session.set_amount(1.0, mode="deweather")
    assert np.abs(lightness(out) - lightness(image))[rust].mean() > 10  # the spot is gone
    session.set_amount(0.0, mode="deweather")
    session.dab(30, 95, radius=8, speed=1.0, mode="deweather", falloff="constant")
    inside = ndimage.binary_erosion(other, iterations=2)
    assert np.abs(lightness(session.image) - lightness(image))[inside].mean() > 10


def test_an_arm_off_the_spot_is_not_the_spot():
    # A 12-px band of the weathered look that touches the spot and runs on (a deck's gap,
    # read as its grime) carried the grime along every board: only what lies within 2 THIN
    # of the spot's body seeds the growth and is deweathered by the amount.
    image, _, _ = plate(grooves=False)
    yy, xx = np.mgrid[: SIZE[0], : SIZE[1]]
    arm = (np.abs(yy - CENTRE[1]) <= 6) & (xx < CENTRE[0])
    rust = image[CENTRE[1], CENTRE[0]]
    image = np.where(arm[:, :, None], rust, image).astype(np.float32)
    roi = np.zeros(SIZE, np.float32)
    roi[2:-2, 2:-2] = 1
    session = WeatheringSession(image, roi, (20, 20), MOST)
    far = arm & (xx < CENTRE[0] - RADIUS - 20) & (session.initial_degree >= 0.5)
    assert session.d0[ndimage.binary_erosion(far, iterations=2)].min() >= 0.99
    out = session.set_amount(1.0, mode="deweather")
    np.testing.assert_array_equal(out[far], image[far])
    session.set_amount(0.6)
    beside = (np.abs(yy - CENTRE[1]) > 16) & (xx < CENTRE[0] - RADIUS - 24) & (roi > 0)
    assert session.degree[beside].max() < 0.5  # no growth along the arm
