"""The six user parameters of thesis §3.1.2 and the model's fixed constants.

Every length is relative to the image (or to the control mesh's parameter
grid), so the same parameters give the same-looking stain at any resolution,
as in the thesis's Fig. 3.15.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

from ..specs.stains import SPEC, USER_PARAMETERS
from ..validate import check_parameters

__all__ = ["MODELS", "RANGES", "SPEC", "StainParameters"]

# "realistic" (default): the thesis's model with the extensions of :mod:`.simulate`;
# "thesis": a faithful reading of §3.2 (Eqs. 3.1-3.11) and nothing more.
MODELS = SPEC["model"].values()

# name -> (low, high) of each user parameter (inclusive), from the spec.
RANGES: dict[str, tuple[float, float]] = {name: (SPEC[name].low, SPEC[name].high)
                                          for name in USER_PARAMETERS}

# Fixed constants of the model (not user parameters; the thesis does not give values).
ROUGHNESS_MAX = RANGES["roughness"][1]  # r_max of Eqs. 3.6-3.7
GRAVITY = 0.2            # downward acceleration, parameter cells per step^2 (added to Eq. 3.7)
MAX_SPEED = 1.0          # run-off speed limit, cells per step: keeps tracks continuous
DIFFUSE_B = 0.1          # the constant b of Eq. 3.5
VARIATION_GAIN = 8.0     # M = min(1, gain * |dY/dx|), Y the luminance in [0, 1]
ABSORB_SCALE = 10.0      # k_a = 1 absorbs a unit mass over 1/10 of the image's longer side
MASS_MIN = 0.02          # particles lighter than this are removed (§3.2.1)
MASS_START = (0.5, 1.0)  # initial droplet masses, uniform in this range
SATURATION = 3.0         # a of Eqs. 3.1-3.2: unit masses one particle footprint can absorb
DRYING_STEPS = 1.0       # I_sun of Eq. 3.2: a saturated pixel dries in this many image sides

# Extensions of the "realistic" model (see .simulate); lengths in particle radii R.
DRIP_SPACING = 7.0       # mean distance of drip points on a source line at WATER_REF, in R
DRIP_WEIGHT_SIGMA = 0.8  # lognormal spread of the share of the water each drip point gets
DRIP_SIZE_SIGMA = 0.45   # lognormal spread of drip sizes (radius factor) between drip points
DROP_SIZE_SIGMA = 0.15   # and of droplet sizes within one drip
SIZE_LIMITS = (0.35, 2.5)  # radius factors are clipped to this range
START_FRACTION = 0.025   # a streak fades in over this share of the image's longer side
SHRINK_MIN = 0.3         # a droplet narrows with its mass down to this share of its radius
WATER_REF = 600.0        # the water amount the drip spacing and deposit share refer to
DEPOSIT_SHARE = 0.55     # share of I_D a droplet lays at WATER_REF (~ 1 / sqrt(water))
FOOTPRINT_REACH = 1.5    # the soft footprint (1 - (d / reach)^2)^2 reaches this many radii
WANDER_SLOPE = 0.15      # slow random wander of smooth walls: sideways slope amplitude
WANDER_WAVELENGTH = (60.0, 19.0)  # its two wavelengths along the track, in R
KICK_WAVELENGTH = 7.0    # wavelength in R of the random sign xi of Eq. 3.5
FRICTION = 1.0 / 3.0     # sideways speed relaxes to the wander over 1 / FRICTION radii
KICK = 0.2               # b of Eq. 3.5 at r = r_max, per radius travelled
STEER = 0.6              # pull towards grooves (up the gradient of M) at r = r_max
SLOW = 1.5               # at r = r_max, M_y = 1 slows water to 1 / (1 + SLOW)
WET_PULL = 0.12          # sideways pull towards wetter wall (rivulets merge), per radius
GRIP = 2.5               # rough pixels hold up to 1 + GRIP times the deposit at r = r_max
EDGE_RELEASE = 1.5       # extra load release per radius on a horizontal edge at r = r_max
POOL_STEPS = 12.0        # a particle stopped by a terminal line lays this many steps' deposit
DENSITY_CAP = (0.4, 1.0)  # the wall holds at most cap0 + cap1 * I_D of deposit density
POOL_CAP = 2.0           # ... and twice that where water pools at a terminal line
POOL_GAP = 2.0           # pixels between the pool's centre and the terminal line
VARIATION_PERCENTILE = 97.0  # M is |grad Y| over this percentile of the photo's |grad Y|
VARIATION_BLUR = 0.6     # ... after a Gaussian blur of this many particle radii


@dataclass(frozen=True)
class StainParameters:
    """The six parameters of the water-flow stain simulation (thesis §3.1.2).

    Their defaults and ranges are those of :mod:`patina.specs.stains`.

    Parameters
    ----------
    water_amount : float
        Water Amount: particles emitted per source-line length equal to the
        image's longer side (a line across a square image's width emits this
        many). More particles give more, and more complex, streaks (Fig. 3.3).
        In the realistic model more water also means more drip points
        (their spacing goes as 1 / sqrt(water)), so it wets more of the wall
        rather than darkening it.
    particle_size : float
        Particle Size: the particle's diameter in percent of the image's
        longer side (a 1024 x 768 image gets 5-pixel particles by default);
        multiplied by rho (Eq. 3.11) under a control mesh (Fig. 3.4).
    absorptivity : float
        Absorptivity k_a of Eq. 3.1: the rate at which a particle's mass
        soaks into the wall. At 1 a particle on a dry wall travels about a
        tenth of the image's longer side (less for lighter droplets); at 0 it flows
        until it leaves the image or meets a terminal line (Fig. 3.5).
    roughness : float
        Surface Roughness r of Eqs. 3.5-3.7 (r_max = 10): how strongly the
        luminance variations of the photograph slow and scatter particles;
        larger values collect more deposits in cracks and joints (Fig. 3.6).
    deposition_amount : float
        Deposition Amount I_D of Eq. 3.4: deposit laid down under a particle
        per step; one particle passing once leaves a density of about
        2 I_D at the centre of its track. Larger values give thicker stains
        (Fig. 3.7). The realistic model shares it among the droplets of a
        drip (``DEPOSIT_SHARE`` of it at the default water amount) and lets the density approach
        ``DENSITY_CAP[0] + DENSITY_CAP[1] * I_D``, so the stain never turns
        into an opaque sheet.
    resolvability : float
        Deposition Resolvability k_D of Eqs. 3.3-3.4 (with k_S = 1 - k_D):
        how easily deposits dissolve back into passing water and travel
        on; larger values blur the stain downwards (Fig. 3.8).
    """

    water_amount: float = SPEC["water_amount"].default
    particle_size: float = SPEC["particle_size"].default
    absorptivity: float = SPEC["absorptivity"].default
    roughness: float = SPEC["roughness"].default
    deposition_amount: float = SPEC["deposition_amount"].default
    resolvability: float = SPEC["resolvability"].default

    def __post_init__(self) -> None:
        checked = check_parameters(SPEC, {f.name: getattr(self, f.name) for f in fields(self)})
        for name, value in checked.items():
            object.__setattr__(self, name, value)
