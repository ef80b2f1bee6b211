"""The parameters of water-flow stains (thesis §3.1.2): :func:`patina.water_stains`."""

from __future__ import annotations

from . import Parameter, Spec

#: The simulation's models: "realistic", the thesis's model with the extensions of
#: :mod:`patina.stains.simulate`; "thesis", a faithful reading of §3.2 (Eqs. 3.1-3.11).
MODELS = (("realistic", "Realistic"), ("thesis", "As in the thesis"))

SPEC = Spec("stains", "Water stains (`patina.water_stains`, `patina stains`, Water Stains)", (
    Parameter("water_amount", "float", 600.0, 1.0, 10000.0, label="Water amount",
              help="Particles emitted per source-line length equal to the image's longer side.",
              symbol="§3.1.2"),
    Parameter("particle_size", "float", 0.5, 0.05, 5.0, label="Particle size (%)", unit="%",
              help="Particle diameter in percent of the image's longer side.",
              symbol="rho scales it, Eq. 3.11"),
    Parameter("absorptivity", "float", 0.2, 0.0, 1.0, label="Absorptivity",
              help="How fast the wall soaks up the water: larger values give shorter streaks.",
              symbol="k_a, Eq. 3.1"),
    Parameter("roughness", "float", 5.0, 0.0, 10.0, label="Surface roughness",
              help="How much the photograph's cracks and joints (its luminance variations) slow "
              "and scatter the water.", symbol="r, Eqs. 3.5-3.7"),
    Parameter("deposition_amount", "float", 0.15, 0.0, 1.0, label="Deposition amount",
              help="Deposit laid down per step: larger values give thicker stains.",
              symbol="I_D, Eq. 3.4"),
    Parameter("resolvability", "float", 0.3, 0.0, 1.0, label="Deposition resolvability",
              help="How easily deposits dissolve again and travel on: larger values blur the "
              "stain downwards.", symbol="k_D, Eqs. 3.3-3.4"),
    Parameter("color", "color", "#4b3f30", label="Stain colour",
              help="Colour of the deposits (a dirty-water brown by default).", metavar="HEX"),
    Parameter("model", "choice", "realistic", choices=MODELS, label="Model",
              help="realistic: drips, pooling, grime that darkens the wall; thesis: the "
              "thesis's model as printed, blended normally."),
))

#: The six parameters of thesis §3.1.2 (the fields of ``StainParameters``).
USER_PARAMETERS = SPEC.names()[:6]
