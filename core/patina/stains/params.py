"""The six user parameters of thesis §3.1.2 and the model's fixed constants.

Every length is relative to the image (or to the control mesh's parameter
grid), so the same parameters give the same-looking stain at any resolution,
as in the thesis's Fig. 3.15.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

from ..validate import check_number

__all__ = ["RANGES", "StainParameters"]

# name -> (low, high) of each user parameter (inclusive).
RANGES: dict[str, tuple[float, float]] = {
    "water_amount": (1.0, 10000.0),
    "particle_size": (0.05, 5.0),
    "absorptivity": (0.0, 1.0),
    "roughness": (0.0, 10.0),
    "deposition_amount": (0.0, 1.0),
    "resolvability": (0.0, 1.0),
}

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


@dataclass(frozen=True)
class StainParameters:
    """The six parameters of the water-flow stain simulation (thesis §3.1.2).

    Parameters
    ----------
    water_amount : float, in [1, 10000], default 600
        Water Amount: particles emitted per source-line length equal to the
        image's longer side (a line across a square image's width emits this
        many). More particles give more, and more complex, streaks (Fig. 3.3).
    particle_size : float, in [0.05, 5], default 0.5
        Particle Size: the particle's diameter in percent of the image's
        longer side (a 1024 x 768 image gets 5-pixel particles by default);
        multiplied by rho (Eq. 3.11) under a control mesh (Fig. 3.4).
    absorptivity : float, in [0, 1], default 0.2
        Absorptivity k_a of Eq. 3.1: the rate at which a particle's mass
        soaks into the wall. At 1 a particle on a dry wall travels about a
        tenth of the image's longer side (less for lighter droplets); at 0 it flows
        until it leaves the image or meets a terminal line (Fig. 3.5).
    roughness : float, in [0, 10], default 5
        Surface Roughness r of Eqs. 3.5-3.7 (r_max = 10): how strongly the
        luminance variations of the photograph slow and scatter particles;
        larger values collect more deposits in cracks and joints (Fig. 3.6).
    deposition_amount : float, in [0, 1], default 0.15
        Deposition Amount I_D of Eq. 3.4: deposit laid down under a particle
        per step; one particle passing once leaves a density of about
        2 I_D at the centre of its track. Larger values give thicker stains
        (Fig. 3.7).
    resolvability : float, in [0, 1], default 0.3
        Deposition Resolvability k_D of Eqs. 3.3-3.4 (with k_S = 1 - k_D):
        how easily deposits dissolve back into passing water and travel
        on; larger values blur the stain downwards (Fig. 3.8).
    """

    water_amount: float = 600.0
    particle_size: float = 0.5
    absorptivity: float = 0.2
    roughness: float = 5.0
    deposition_amount: float = 0.15
    resolvability: float = 0.3

    def __post_init__(self) -> None:
        for field in fields(self):
            low, high = RANGES[field.name]
            value = check_number(getattr(self, field.name), field.name, low, high)
            object.__setattr__(self, field.name, value)
