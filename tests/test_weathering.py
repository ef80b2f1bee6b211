"""Weathering with geometric details (thesis chapter 4): invariants and synthetic scenes."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

import patina
from patina.weathering import WeatheringParameters, WeatheringSession
from patina.weathering.appearance import AppearanceMap, degree_map, like_the_samples
from patina.weathering.decompose import decompose, local_extrema
from patina.weathering.render import GAMMA_TABLE, RGB_FROM_XYZ, WHITE, lab_to_srgb
from patina.weathering.synthesis import synthesize

PAINT = np.array([0.30, 0.45, 0.30], np.float32)   # green paint
RUST = np.array([0.45, 0.22, 0.10], np.float32)    # rust brown
LEAST, MOST = (12, 32), (84, 32)


def rusty_plate(size: tuple[int, int] = (64, 96), seed: int = 1) -> np.ndarray:
    """A smoothly lit painted plate whose right third is rust with rough, pitted shading."""
    height, width = size
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[:height, :width]
    light = 0.85 + 0.15 * np.cos(yy / height * np.pi - 0.5)          # smooth shading
    rough = 1.0 + 0.35 * ndimage.gaussian_filter(rng.standard_normal(size), 0.8) / 0.3
    rusty = xx >= 2 * width // 3
    shade = np.where(rusty, light * rough, light)
    colour = np.where(rusty[..., None], RUST, PAINT)
    return np.clip(colour * shade[..., None], 0, 1).astype(np.float32)


def laplacian_energy(image: np.ndarray, mask: np.ndarray) -> float:
    """Mean squared Laplacian of the luminance over ``mask`` (high-frequency shading)."""
    lum = patina.image.luminance(image)
    return float(np.mean(ndimage.laplace(lum.astype(np.float64))[mask] ** 2))


@pytest.fixture(scope="module")
def plate():
    return rusty_plate()


@pytest.fixture(scope="module")
def roi(plate):
    mask = np.zeros(plate.shape[:2], np.float32)
    mask[4:-4, 4:-4] = 1
    return mask


@pytest.fixture(scope="module")
def session(plate, roi):
    return WeatheringSession(plate, roi, LEAST, MOST, seed=3)


def test_amount_zero_returns_input_and_outside_is_untouched(plate, roi, session):
    out = session.set_amount(0.0)
    assert np.abs(out - plate).max() <= 1 / 255
    weathered = session.set_amount(0.8)
    outside = roi == 0
    assert np.array_equal(weathered[outside], plate[outside])
    assert np.abs(weathered - plate)[roi > 0].max() > 0.1


def test_degree_is_0_at_least_and_1_at_most(session):
    degree = session.initial_degree
    assert degree[LEAST[1], LEAST[0]] == pytest.approx(0.0, abs=0.02)
    assert degree[MOST[1], MOST[0]] == pytest.approx(1.0, abs=0.15)
    means = [session.set_amount(a) is not None and session.result().degree[4:-4, 4:-4].mean()
             for a in (0.0, 0.25, 0.5, 1.0)]
    assert means[0] < means[1] < means[2] < means[3]
    assert means[3] == pytest.approx(1.0)


def test_degree_map_projection_is_exact():
    least, most = np.array([50.0, -20, 10]), np.array([40.0, 20, 40])
    lab = np.stack([least, most, 0.5 * (least + most), least - (most - least)]).astype(
        np.float32)[None]
    degree = degree_map(lab, least, most, luminance_weight=0.5)[0]
    np.testing.assert_allclose(degree, [0.0, 1.0, 0.5, 0.0], atol=1e-6)


def test_details_add_high_frequency_shading_against_the_baseline(plate, roi):
    paint = np.zeros(plate.shape[:2], bool)
    paint[8:-8, 8:56] = True                      # weathered from painted, smooth metal
    detailed = patina.weather(plate, roi, LEAST, MOST, amount=1.0, seed=0)
    baseline = patina.weather(plate, roi, LEAST, MOST, amount=1.0, geometric_details=False)
    ratio = laplacian_energy(detailed.image, paint) / laplacian_energy(baseline.image, paint)
    assert ratio >= 1.5
    assert (detailed.details[paint] == 1).mean() > 0.9
    assert not baseline.details.any()


def test_deweathering_lowers_high_frequency_energy(plate, roi):
    rusty = np.zeros(plate.shape[:2], bool)
    rusty[8:-8, 68:-8] = True
    detailed = patina.deweather(plate, roi, LEAST, MOST, amount=1.0)
    baseline = patina.deweather(plate, roi, LEAST, MOST, amount=1.0, geometric_details=False)
    # The baseline keeps the rust's rough shading under the paint's (brighter) colour.
    assert laplacian_energy(detailed.image, rusty) < 0.5 * laplacian_energy(baseline.image, rusty)
    # The reflectance moves to the paint's colour either way.
    assert np.abs(baseline.image[rusty].mean(0) - PAINT * 0.9).max() < 0.08


def test_synthesised_sources_lie_where_m_is_1(plate, roi, session):
    y0, y1, x0, x1 = session.window
    region = roi[y0:y1, x0:x1] > 0
    src = session.texture_source[region]
    assert (src >= 0).all()
    weathered = session.initial_degree >= session.params.threshold
    assert weathered[src[:, 0], src[:, 1]].all()
    # Deweathering samples the unweathered pixels (M' = 1 - M).
    session.set_amount(0.5, mode="deweather")
    src = session.texture_source[region]
    assert (~weathered[src[:, 0], src[:, 1]]).all()


def test_synthesis_copies_allowed_pixels_only():
    rng = np.random.default_rng(0)
    exemplar = rng.random((40, 40)).astype(np.float32)
    allowed = np.zeros((40, 40), bool)
    allowed[5:20, 10:30] = True
    target = np.ones((30, 50), bool)
    target[:3] = False
    values, source = synthesize(exemplar, allowed, target, seed=4)
    ys, xs = source[target][:, 0], source[target][:, 1]
    assert allowed[ys, xs].all()
    np.testing.assert_array_equal(values[target], exemplar[ys, xs])
    assert (source[~target] == -1).all()
    # Coherence: most pixels continue their left neighbour's source.
    right = (source[3:, 1:] - source[3:, :-1] == [0, 1]).all(axis=-1)
    assert right.mean() > 0.3
    again, _ = synthesize(exemplar, allowed, target, seed=4)
    np.testing.assert_array_equal(values, again)


def test_decomposition_reconstructs_exactly_and_separates_scales():
    yy, xx = np.mgrid[:64, :64]
    smooth = 1.0 + 0.3 * np.sin(xx / 20.0)
    texture = 0.1 * np.sin(xx * 1.3) * np.sin(yy * 1.1)
    shading = (smooth + texture).astype(np.float32)
    for scales in ((5,), (3, 7)):
        coarse, fine = decompose(shading, scales, 1.0)
        np.testing.assert_allclose(coarse + fine, shading, atol=2e-7)
    coarse, fine = decompose(shading, (5,), 1.0)
    # The fine layer holds the texture, the coarse layer the slow shading.
    assert np.corrcoef(fine.ravel(), texture.ravel())[0, 1] > 0.95
    assert np.abs(coarse - smooth).mean() < 0.25 * np.abs(texture).mean()


def test_local_extrema_rule():
    image = np.zeros((7, 7), np.float32)
    image[3, 3] = 1.0
    image[1, 1] = -1.0
    is_max, is_min = local_extrema(image, 3)
    assert is_max[3, 3] and not is_min[3, 3]
    assert is_min[1, 1] and not is_max[1, 1]
    image[4, 4] = image[4, 3] = 2.0   # two greater neighbours: still a maximum
    assert local_extrema(image, 3)[0][3, 3]
    image[2, 2] = 2.0                   # three greater: no longer (at most k - 1 = 2)
    assert not local_extrema(image, 3)[0][3, 3]


def test_lab_to_srgb_matches_scikit_image():
    from skimage.color import lab2rgb

    rng = np.random.default_rng(2)
    lab = np.column_stack([rng.uniform(20, 100, 500), rng.uniform(-60, 60, 500),
                           rng.uniform(-60, 60, 500)])
    ours = np.array([lab_to_srgb(*row, RGB_FROM_XYZ, WHITE, GAMMA_TABLE) for row in lab])
    np.testing.assert_allclose(ours, np.clip(lab2rgb(lab[None])[0], 0, 1), atol=1e-5)


def test_appearance_map_means_per_degree():
    lab = np.zeros((1, 200, 3), np.float32)
    lab[0, :100] = (60, -20, 10)
    lab[0, 100:] = (40, 20, 40)
    degree = np.r_[np.zeros(100), np.ones(100)].astype(np.float32)[None]
    amap = AppearanceMap.build(lab, degree, np.ones((1, 200), bool), 16)
    np.testing.assert_allclose(amap.lookup(np.array([0.0, 1.0])), [(60, -20, 10), (40, 20, 40)],
                               atol=1e-3)


def test_shadows_beyond_the_samples_leave_the_reflectance_alone():
    # Light paint, darker rust with black gaps (a gear's teeth): the gaps project beyond
    # the most-weathered sample, to degree 1, but lie far off the paint-rust line.
    # Averaged into W_l(1), they made the rust's S = I_l / W_l (Eq. 4.1) too large, and
    # deweathered rust came out a third lighter than the paint (white on a real gear).
    rng = np.random.default_rng(0)
    light = 1.0 + 0.3 * ndimage.gaussian_filter(rng.standard_normal((48, 64)), 1.0)
    rusty = np.arange(64)[None] >= 32
    image = (np.where(rusty[..., None], [0.42, 0.33, 0.30], [0.50, 0.60, 0.50])
             * light[..., None]).astype(np.float32)
    gaps = np.zeros((48, 64), bool)
    gaps[6:44:4, 36:60] = True
    image[gaps] = 0.03
    roi = np.zeros((48, 64), np.float32)
    roi[2:-2, 2:-2] = 1
    lab = patina.image.rgb_to_lab(image)
    least, most = (12, 24), (48, 25)
    alike = like_the_samples(lab, lab[24, 12], lab[25, 48], luminance_weight=0.5)
    rust, paint = (roi > 0) & ~gaps & rusty, (roi > 0) & ~rusty
    assert not alike[gaps].any() and alike[rust].mean() > 0.95 and alike[paint].mean() > 0.95
    session = WeatheringSession(image, roi, least, most, geometric_details=False)
    out = session.set_amount(1.0, mode="deweather")
    # W_l(1) is the rust's own mean L, so deweathered rust is as light as the paint.
    assert abs(session.new_table[-1, 0] - lab[rust, 0].mean()) < 1.5
    after = patina.image.rgb_to_lab(out)[rust, 0]
    assert after.mean() < 1.15 * lab[paint, 0].mean()


def test_same_seed_same_output_and_alpha_untouched(plate, roi):
    rgba = np.concatenate([plate, np.linspace(0, 1, plate.shape[1], dtype=np.float32)[None, :, None]
                           .repeat(plate.shape[0], 0)], axis=2)
    a = patina.weather(rgba, roi, LEAST, MOST, amount=0.7, seed=5)
    b = patina.weather(rgba, roi, LEAST, MOST, amount=0.7, seed=5)
    np.testing.assert_array_equal(a.image, b.image)
    np.testing.assert_array_equal(a.image[..., 3], rgba[..., 3])
    before = rgba.copy()
    patina.deweather(rgba, roi, LEAST, MOST, seed=5)
    np.testing.assert_array_equal(rgba, before)


def test_brush_dab_is_local_and_accumulates(plate, roi):
    session = WeatheringSession(plate, roi, LEAST, MOST, seed=1)
    start = session.image
    box = session.dab(30, 32, radius=10, speed=0.5)
    assert box == (22, 43, 20, 41)
    first = session.image
    changed = np.abs(first - start).max(axis=2) > 0
    ys, xs = np.nonzero(changed)
    assert ((ys - 32) ** 2 + (xs - 30) ** 2).max() <= 10**2
    degree = session.result().degree
    session.dab(30, 32, radius=10, speed=0.5)
    assert session.result().degree[32, 30] > degree[32, 30] > session.initial_degree[32, 30]
    session.dab(84, 32, radius=8, speed=1.0, mode="deweather", falloff="constant")
    assert session.result().degree[32, 84] == 0.0
    before = session.image
    assert session.dab(-500, -500, radius=10) == (0, 0, 0, 0)   # off the image: nothing
    np.testing.assert_array_equal(session.image, before)


def test_a_tiny_region_and_picks_next_to_an_edge():
    image = np.zeros((40, 40, 3), np.float32)
    image[:] = PAINT
    image[:, 20:] = RUST
    roi = np.zeros((40, 40), np.float32)
    roi[10:12, 19:21] = 1                    # 2 x 2 pixels: each pick's window covers both
    out = patina.weather(image, roi, (19, 10), (20, 11), amount=1.0)
    np.testing.assert_allclose(out.initial_degree[10:12, 19:21], [[0, 1], [0, 1]], atol=1e-6)
    np.testing.assert_allclose(out.image[10, 19], RUST, atol=2e-3)


def test_painted_mask_is_the_weathering_factor(plate, roi):
    brush = np.zeros(plate.shape[:2], np.float32)
    brush[:, :40] = 1.0
    out = patina.weather(plate, roi, LEAST, MOST, amount=1.0, brush=brush)
    assert out.degree[10:-10, 10:38].min() == 1.0
    np.testing.assert_array_equal(out.degree[:, 45:60], out.initial_degree[:, 45:60])


def test_transfer_brings_the_exemplars_rust(plate, roi):
    target = np.zeros((48, 48, 3), np.float32)
    target[:] = (0.8, 0.3, 0.1)                      # a clean orange object
    target_roi = np.zeros((48, 48), np.float32)
    target_roi[6:42, 6:42] = 1
    out = patina.weathering_transfer(target, target_roi, plate, roi, LEAST, MOST, seed=2)
    inside = target_roi > 0
    assert out.initial_degree.max() == 0.0
    assert 0.15 < out.degree[inside].mean() < 0.85       # the exemplar's mix of paint and rust
    assert laplacian_energy(out.image, inside) > 5 * laplacian_energy(target, inside)
    full = patina.weathering_transfer(target, target_roi, plate, roi, LEAST, MOST, amount=1.0)
    # Fully weathered, the target looks like the exemplar's most weathered pixels (degree 1).
    rust = patina.image.rgb_to_lab(full.image)[inside].mean(0)
    most = patina.weather(plate, roi, LEAST, MOST).initial_degree == 1
    exemplar_rust = patina.image.rgb_to_lab(plate)[most].mean(0)
    assert np.linalg.norm(rust - exemplar_rust) < 5.0
    np.testing.assert_array_equal(full.image[~inside], target[~inside])


def test_transfer_onto_a_target_with_its_own_degrees(plate, roi):
    # The plate onto itself, from its own degrees: no change at amount 0, rust at 1.
    same = patina.weathering_transfer(plate, roi, plate, roi, LEAST, MOST, least=LEAST,
                                      most=MOST)
    assert np.abs(same.image - plate).max() <= 1 / 255
    np.testing.assert_array_equal(same.degree, same.initial_degree)
    full = patina.weathering_transfer(plate, roi, plate, roi, LEAST, MOST, least=LEAST,
                                      most=MOST, amount=1.0)
    paint = full.image[8:-8, 8:56].mean((0, 1))
    assert paint[0] > 1.8 * paint[1]          # the painted part turned rust-coloured
    assert (full.details[8:-8, 8:56] == 1).mean() > 0.9


def test_parameters_dataclass_or_keywords(plate, roi):
    params = WeatheringParameters(threshold=0.9)
    out = patina.weather(plate, roi, LEAST, MOST, amount=0.6, params=params)
    default = patina.weather(plate, roi, LEAST, MOST, amount=0.6)
    assert (out.details == 1).sum() < (default.details == 1).sum()
    assert out.params == params and default.params == WeatheringParameters()
    by_keyword = patina.weather(plate, roi, LEAST, MOST, amount=0.6, threshold=0.9)
    np.testing.assert_array_equal(by_keyword.image, out.image)
    both = patina.weather(plate, roi, LEAST, MOST, amount=0.6, params=params, passes=2)
    assert both.params == WeatheringParameters(threshold=0.9, passes=2)


def test_seed_none_draws_a_recorded_seed(plate, roi):
    first = patina.weather(plate, roi, LEAST, MOST, amount=1.0, seed=None)
    second = patina.weather(plate, roi, LEAST, MOST, amount=1.0, seed=None)
    assert first.seed != second.seed
    assert not np.array_equal(first.image, second.image)
    again = patina.weather(plate, roi, LEAST, MOST, amount=1.0, seed=first.seed)
    np.testing.assert_array_equal(again.image, first.image)
    assert patina.weather(plate, roi, LEAST, MOST).seed == 0


def test_progress_ends_with_done(plate, roi):
    calls = []
    patina.weather(plate, roi, LEAST, MOST, progress=lambda f, m: calls.append((f, m)))
    fractions = [f for f, _ in calls]
    assert fractions == sorted(fractions) and calls[-1] == (1.0, "done")

    def cancel(fraction, message):
        if fraction > 0.2:
            raise patina.Cancelled("user stop")
    before = plate.copy()
    with pytest.raises(patina.Cancelled, match=r"^user stop$"):
        patina.weather(plate, roi, LEAST, MOST, progress=cancel)
    np.testing.assert_array_equal(plate, before)


def test_bad_input(plate, roi):
    with pytest.raises(patina.InputError, match="least: expected a sample inside the region"):
        patina.weather(plate, roi, (1, 1), MOST)
    with pytest.raises(patina.InputError, match="most: expected a most-weathered colour "
                       "different"):
        patina.weather(plate, roi, LEAST, (14, 34))
    with pytest.raises(patina.InputError, match="roi: expected a region of interest with at least"):
        patina.weather(plate, np.zeros(plate.shape[:2]), LEAST, MOST)
    with pytest.raises(patina.InputError, match="amount: expected a number in"):
        patina.weather(plate, roi, LEAST, MOST, amount=1.5)
    with pytest.raises(patina.InputError, match="roi: expected a mask of the image's size"):
        patina.weather(plate, roi[:10], LEAST, MOST)
    with pytest.raises(patina.InputError, match="mode: expected one of"):
        WeatheringSession(plate, roi, LEAST, MOST).dab(10, 10, mode="rust")
    with pytest.raises(patina.InputError, match="detail_scales: expected a non-empty tuple"):
        WeatheringParameters(detail_scales=(4,))
    with pytest.raises(patina.InputError, match=r"threshold: expected a number in \(0, 1\]"):
        patina.weather(plate, roi, LEAST, MOST, threshold=0.0)
    with pytest.raises(TypeError, match="thresold"):  # every option is a named keyword
        patina.weather(plate, roi, LEAST, MOST, thresold=0.4)
    with pytest.raises(patina.InputError, match="threshold: expected a threshold that leaves"):
        patina.deweather(plate, roi, LEAST, MOST, threshold=1e-300)
    with pytest.raises(patina.InputError, match="params: expected a WeatheringParameters"):
        patina.weather(plate, roi, LEAST, MOST, params={"threshold": 0.4})
    with pytest.raises(patina.InputError, match="sample_rect: expected a sampling rectangle"):
        patina.weather(plate, roi, LEAST, MOST, sample_rect=(5, 5, 20, 20))
    with pytest.raises(patina.InputError, match="most: expected both target samples or neither"):
        patina.weathering_transfer(plate, roi, plate, roi, LEAST, MOST, least=LEAST)
    with pytest.raises(patina.InputError, match="mode: expected 'weather' for a weathering-"):
        WeatheringSession.transfer(plate, roi, plate, roi, LEAST, MOST).set_amount(
            0.5, mode="deweather")
