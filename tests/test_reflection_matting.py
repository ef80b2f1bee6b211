"""Reflection matting (thesis §5.1) against synthetic scenes with a known answer."""

from __future__ import annotations

import numpy as np
import pytest
from reflection_scenes import filter_errors, make_scene, peer_filters

import patina
from patina.reflection.camera import Camera, fresnel_angle, reflectance_at_normal, schlick
from patina.reflection.filter import angle_bilateral, wave_kernel_size
from patina.reflection.matting import Strokes, downsample, shrink_mask, stroke_samples
from patina.reflection.transfer import reinhard_transfer


def _check(matte, scene, alpha_limit):
    region = scene.region
    assert abs(matte.theta_o_deg - scene.theta_o_deg) <= 2.0
    assert abs(matte.phi_deg - scene.phi_deg) <= 3.0
    assert np.abs(matte.transmission - scene.transmission).max() <= 0.02
    rmse = float(np.sqrt(np.mean((matte.alpha[region] - scene.alpha[region]) ** 2)))
    assert rmse <= alpha_limit, rmse
    assert np.all(matte.alpha[~region] == 0)


@pytest.mark.parametrize("theta, phi", [(78.0, 40.0), (74.0, 50.0)])
def test_flat_water_recovers_camera_transmission_and_alpha(theta, phi):
    scene = make_scene(theta_o_deg=theta, phi_deg=phi, seed=3)
    matte = patina.reflection_matte(scene.image, scene.region, scene.strokes, flat=True)
    _check(matte, scene, 0.03)
    assert matte.kernel is None


@pytest.mark.parametrize("waves", ["sine", "stokes"])
def test_wavy_water_recovers_camera_transmission_and_alpha(waves):
    scene = make_scene(waves=waves, tilt_deg=0.75, seed=5)
    matte = patina.reflection_matte(scene.image, scene.region, scene.strokes, kernel=15)
    _check(matte, scene, 0.06)
    assert matte.kernel == 15


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("waves", ["sine", "stokes"])
def test_steeper_waves_keep_the_camera(waves, seed):
    """At 1.5 degrees of wave tilt (alpha varies by +-0.1 row to row) over four seeds."""
    scene = make_scene(waves=waves, tilt_deg=1.5, seed=seed)
    matte = patina.reflection_matte(scene.image, scene.region, scene.strokes, kernel=15)
    _check(matte, scene, 0.06)


@pytest.mark.parametrize("theta, phi, shore, waves, seed, eq55_fails", [
    (88.5, 4.0, 0.2, None, 2, False),  # a long lens over a lake: alpha 0.74 to 0.98
    (87.0, 10.0, 0.225, "stokes", 5, True),  # wavy, alpha 0.48 to 0.99
])
def test_grazing_angles_recover_transmission_from_the_region(theta, phi, shore, waves, seed,
                                                             eq55_fails):
    """The strokes lie where alpha ~ 0.96, where Eq. 5.5 divides the noise by 1 - alpha."""
    scene = make_scene(theta_o_deg=theta, phi_deg=phi, shore=shore, waves=waves, tilt_deg=0.5,
                       noise=0.005, seed=seed)
    red = (scene.strokes[..., 0] > 0.5) & (scene.strokes[..., 1] < 0.5)
    assert scene.alpha[red].mean() > 0.95 and np.median(scene.alpha[scene.region]) > 0.69
    small = downsample(scene.image, 2)
    strokes = Strokes(shrink_mask(scene.strokes[..., 1] > 0.5, small.shape[:2], 0.2),
                      shrink_mask(red, small.shape[:2], 0.2))
    samples = stroke_samples(small, strokes)
    eq55 = np.inf if samples is None else np.abs(samples.transmission - scene.transmission).max()
    matte = patina.reflection_matte(scene.image, scene.region, scene.strokes,
                                    **({"flat": True} if waves is None else {"kernel": 9}))
    error = np.abs(matte.transmission - scene.transmission).max()
    print(f"T error: Eq. 5.5 from the strokes {eq55:.4f}, joint fit {error:.4f}")
    # The joint fit over the region meets point 4's limits where Eq. 5.5 alone need not.
    _check(matte, scene, 0.03 if waves is None else 0.06)
    assert (eq55 > 0.05) == eq55_fails


def test_estimated_kernel_follows_the_wavelength():
    sizes = [wave_kernel_size(s.image, s.transmission, s.region)
             for s in (make_scene(waves="sine", wavelength=w, seed=1) for w in (14, 24))]
    assert 7 <= sizes[0] <= 21 and sizes[0] < sizes[1] <= 31
    assert all(k % 2 == 1 for k in sizes)


@pytest.mark.parametrize("waves", ["sine", "stokes"])
def test_angle_filter_beats_gaussian_and_bilateral_on_waves(waves):
    """Fig. 5.5's claim: lower alpha and R error than a Gaussian and a bilateral filter."""
    scene = make_scene(waves=waves, tilt_deg=2.0, seed=7)
    kernel = 15
    filters = {"angle": lambda r, i, t, m: angle_bilateral(r, i, t, m, kernel)}
    filters.update(peer_filters(kernel))
    errors = filter_errors(scene, kernel, filters)
    print(waves, {k: (round(a, 4), round(r, 4)) for k, (a, r) in errors.items()})
    ours = errors["angle"]
    for peer in ("gaussian", "bilateral", "none"):
        assert ours[0] < errors[peer][0], (peer, errors)
        assert ours[1] < errors[peer][1], (peer, errors)
    assert ours[0] < 0.7 * errors["bilateral"][0]


def test_schlick_uses_the_squared_normal_reflectance_and_eq_5_16_inverts_it():
    # The thesis prints alpha_0 = (n - 1)/(n + 1); Schlick's formula squares it.
    assert reflectance_at_normal(1.33) == pytest.approx(0.02006, abs=1e-5)
    theta = np.radians(np.linspace(10, 90, 50))  # below 10 deg (1 - cos)^5 underflows
    alpha = schlick(theta, 0.02)
    assert np.all(np.diff(alpha) > 0) and alpha[-1] == pytest.approx(1.0)
    assert np.allclose(fresnel_angle(alpha, 0.02), theta, atol=1e-6)


def test_camera_rays_match_eq_5_7_and_project_back():
    camera = Camera(np.radians(75.0), np.radians(35.0), 64, 48)
    rows, cols = np.mgrid[30:48, 0:64].astype(float)
    rays = camera.rays(rows, cols)
    centre = camera.rays(rows[:, :1], np.full_like(rows[:, :1], 31.5))
    _, y = camera.centred(rows[:, 0], np.zeros(len(rows)))
    assert np.allclose(np.arccos(-centre[:, 0, 2]), camera.incident_angle(y), atol=1e-9)
    ground = camera.ground(rows, cols)
    assert np.allclose(ground[..., 2], 0) and np.all(np.isfinite(rays))
    back_rows, back_cols = camera.project(ground)
    assert np.allclose(back_rows, rows, atol=1e-6) and np.allclose(back_cols, cols, atol=1e-6)
    horizon = camera.rays(np.array([camera.horizon_row]), np.array([31.5]))
    assert abs(horizon[0, 2]) < 1e-9  # the ray through the horizon row is level


def test_filter_smooths_length_ripples_and_keeps_direction_edges():
    h, w = 40, 60
    t = np.array([0.1, 0.2, 0.3], np.float32)
    colour = np.where(np.arange(w)[None, :, None] < 30, [0.9, 0.3, 0.2], [0.2, 0.8, 0.4])
    reflection = np.broadcast_to(colour, (h, w, 3)).astype(np.float32)
    alpha = 0.3 * (1 + 0.2 * np.sin(np.arange(h) * 2 * np.pi / 8))[:, None, None]
    image = (alpha * reflection + (1 - alpha) * t).astype(np.float32)
    rough = ((image - (1 - 0.3) * t) / 0.3).astype(np.float32)  # R from a smooth alpha
    region = np.ones((h, w), bool)
    out = angle_bilateral(rough, image, t, region, 9)
    inner = (slice(8, -8), slice(8, 24))
    assert np.abs(out[inner] - reflection[inner]).max() < 0.25 * np.abs(
        rough[inner] - reflection[inner]).max()
    # The colour edge at column 30 survives: no mixing across it.
    assert np.abs(out[8:-8, 28] - reflection[8:-8, 28]).max() < 0.05
    assert np.abs(out[8:-8, 31] - reflection[8:-8, 31]).max() < 0.05
    # Outside the region nothing changes.
    part = region.copy()
    part[:, :10] = False
    assert np.array_equal(angle_bilateral(rough, image, t, part, 9)[:, :10], rough[:, :10])


def test_reinhard_transfer_inverts_an_affine_blend():
    rng = np.random.default_rng(0)
    objects = rng.uniform(0.2, 0.9, (500, 3))
    t = np.array([0.1, 0.2, 0.25])
    observed = 0.3 * objects + 0.7 * t
    assert np.allclose(reinhard_transfer(observed, observed, objects), objects, atol=1e-9)


def test_same_input_same_matte_and_input_untouched():
    scene = make_scene(waves="sine", seed=2)
    image = scene.image.copy()
    a = patina.reflection_matte(image, scene.region, scene.strokes, kernel=9)
    b = patina.reflection_matte(image, scene.region, scene.strokes, kernel=9)
    assert np.array_equal(image, scene.image)
    assert np.array_equal(a.alpha, b.alpha) and np.array_equal(a.reflection, b.reflection)


def test_matte_saves_and_loads(tmp_path):
    scene = make_scene(seed=4)
    matte = patina.reflection_matte(scene.image, scene.region, scene.strokes, flat=True)
    matte.save(tmp_path / "m")
    back = patina.ReflectionMatte.load(tmp_path / "m")
    assert back.kernel is None and back.ior == pytest.approx(1.33)
    assert back.theta_o_deg == pytest.approx(matte.theta_o_deg)
    assert np.abs(back.alpha - matte.alpha).max() <= 0.5 / 65535 + 1e-7
    assert np.abs(back.reflection - matte.reflection).max() <= 0.5 / 65535 + 1e-7
    assert np.array_equal(back.region, matte.region)
    with pytest.raises(patina.InputError, match=r"missing matte\.json"):
        patina.ReflectionMatte.load(tmp_path)
    kept = patina.ReflectionMatte.from_arrays(matte.to_arrays())
    assert np.array_equal(kept.alpha, matte.alpha) and kept.to_json() == matte.to_json()
    with pytest.raises(patina.InputError, match=r"a matte from ReflectionMatte\.to_arrays"):
        patina.ReflectionMatte.from_arrays({"alpha": matte.alpha})


def _bad(scene, **changes):
    image = changes.pop("image", scene.image)
    region = changes.pop("region", scene.region)
    strokes = changes.pop("strokes", scene.strokes)
    return lambda: patina.reflection_matte(image, region, strokes, flat=True, **changes)


def test_input_errors_name_the_fix():
    scene = make_scene(seed=6)
    top = scene.region.copy()
    top[0, :] = True
    with pytest.raises(patina.InputError, match=r"region: .*not touching the image's top edge"):
        _bad(scene, region=top)()
    green_in = scene.strokes.copy()
    green_in[150:153, 100:140] = (0, 1, 0, 1)
    with pytest.raises(patina.InputError, match="green stroke on the real object, outside"):
        _bad(scene, strokes=green_in)()
    red_out = scene.strokes.copy()
    red_out[40:43, 100:140] = (1, 0, 0, 1)
    with pytest.raises(patina.InputError, match="red stroke on the reflection, inside"):
        _bad(scene, strokes=red_out)()
    with pytest.raises(patina.InputError, match="strokes outside the image"):
        _bad(scene, strokes=scene.strokes[:-10])()
    far = scene.strokes.copy()
    far[190:193, 100:140] = (1, 0, 0, 1)
    with pytest.raises(patina.InputError, match=r"mirror image .* inside the image"):
        _bad(scene, strokes=far)()
    no_red = scene.strokes.copy()
    no_red[no_red[..., 0] > 0.5] = 0
    with pytest.raises(patina.InputError, match=r"a red \(reflection\) stroke"):
        _bad(scene, strokes=no_red)()
    flat = scene.image.copy()
    flat[scene.shore - 30:] = flat[scene.shore + 30, 150]
    with pytest.raises(patina.InputError, match="too flat"):
        _bad(scene, image=flat)()
    mirror = scene.image.copy()
    rows = np.arange(scene.shore, 200)
    mirror[rows] = scene.image[np.clip(2 * scene.shore - 1 - rows, 0, None)]  # alpha = 1
    with pytest.raises(patina.InputError, match="fainter than its object"):
        _bad(scene, image=mirror)()
    with pytest.raises(patina.InputError,
                       match=r"kernel: expected an odd integer in \[3, 99\], got 4"):
        patina.reflection_matte(scene.image, scene.region, scene.strokes, kernel=4)


def test_params_keywords_progress_and_cancel():
    scene = make_scene(seed=8)
    calls = []
    a = patina.reflection_matte(scene.image, scene.region, scene.strokes,
                                params=patina.MattingParameters(flat=True, ior=1.5),
                                progress=lambda f, m: calls.append((f, m)))
    b = patina.reflection_matte(scene.image, scene.region, scene.strokes, flat=True, ior=1.5)
    assert np.array_equal(a.alpha, b.alpha) and a.ior == 1.5
    fractions = [f for f, _ in calls]
    assert calls[-1] == (1.0, "done") and fractions == sorted(fractions)
    for bad in (lambda: patina.MattingParameters(ior=0.5),
                lambda: patina.reflection_matte(scene.image, scene.region, scene.strokes,
                                                ior=0.5)):
        with pytest.raises(patina.InputError, match=r"ior: expected a number in \(1, 3\]"):
            bad()

    def cancel(fraction, message):
        if fraction > 0.3:
            raise patina.Cancelled("user stop")

    with pytest.raises(patina.Cancelled, match=r"^user stop$"):
        patina.reflection_matte(scene.image, scene.region, scene.strokes, progress=cancel)


def test_index_of_refraction_can_be_fitted_and_phi_given():
    scene = make_scene(seed=3, ior=1.5)
    fitted = patina.reflection_matte(scene.image, scene.region, scene.strokes, flat=True,
                                     fit_ior=True)
    assert abs(fitted.ior - 1.5) < 0.05 and abs(fitted.theta_o_deg - 78) < 1
    given = patina.reflection_matte(scene.image, scene.region, scene.strokes, flat=True,
                                    phi_deg=40.0, ior=1.5)
    assert given.phi_deg == 40.0 and abs(given.theta_o_deg - 78) < 1
