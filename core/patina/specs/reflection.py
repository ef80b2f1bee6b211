"""The parameters of reflection matting and compositing (thesis chapter 5).

:data:`SPEC`: :func:`patina.reflection_matte` (``patina reflection-matte``,
Reflection Matte); :data:`COMPOSITE`: :meth:`patina.ReflectionMatte.composite`
(``patina reflection-composite``, Reflection Composite).
"""

from __future__ import annotations

from . import Parameter, Spec

SPEC = Spec("reflection_matte", "Reflection matte (`patina.reflection_matte`, "
            "`patina reflection-matte`, Reflection Matte)", (
    Parameter("ior", "float", 1.33, 1.0, 3.0, low_open=True, step=0.01,
              label="Index of refraction", symbol="n, Eq. 5.6",
              help="Index of refraction of the surface (water's by default, about 1.5 for glass "
              "or varnish); it fixes alpha_0."),
    Parameter("fit_ior", "bool", False, cli="", label="Fit the index of refraction",
              symbol="Eq. 5.8", help="Also fit n with the camera."),
    Parameter("phi_deg", "float", None, 1.0, 170.0, auto="fitted", unit="degrees",
              cli="", label="Vertical view angle", symbol="phi, Eq. 5.7",
              help="The camera's vertical view angle, when known (from EXIF)."),
    Parameter("flat", "bool", False, label="Flat water",
              help="Mirror-calm water: no wave filter, the alpha stays smooth."),
    Parameter("kernel", "int", None, 3, 99, odd=True, auto="from the waves", unit="px",
              label="Wave filter size (0: from the waves)", symbol="K, Eq. 5.12", metavar="K",
              help="Size of the wave filter, about one wavelength of the waves."),
    Parameter("sigma", "float", 0.01, 0.0, 10.0, low_open=True, unit="rad^2",
              cli="", label="Angle weight", symbol="sigma, Eq. 5.13",
              help="Variance of the filter's angle weight."),
    Parameter("downsample", "int", None, 1, 64, auto="longer side near 150 px",
              cli="", label="Downsampling", help="Downsampling factor of the transmission and "
              "camera steps (the thesis's 1/4 for 600 x 400)."),
    Parameter("window", "int", 7, 1, 99, odd=True, unit="px", cli="", label="Search window",
              symbol="Eq. 5.11", help="Side of the mirrored search window."),
    Parameter("keep", "float", 0.2, 0.0, 1.0, low_open=True, label="Training share",
              symbol="Eq. 5.9",
              help="Share of the region's pixels kept as training samples (the best ones)."),
    Parameter("transmission", "color", None, auto="fitted with the camera",
              label="Water colour", symbol="T, Eq. 5.5", metavar="HEX",
              help="The water's own colour T, if known."),
    Parameter("gradient_min", "float", 0.01, 0.0, 1.0, low_open=True, step=0.0001,
              label="Edge threshold", metavar="G", symbol="§5.1.2",
              help="Smallest squared gradient used under the strokes (per pixel of the "
              "downsampled image); lower it for a dark or misty photo."),
))

COMPOSITE = Spec("reflection_composite", "Reflection composite "
                 "(`patina.ReflectionMatte.composite`, `patina reflection-composite`, "
                 "Reflection Composite)", (
    Parameter("height", "float", 0.0, 0.0, 10000.0, unit="px", metavar="H",
              label="Height above the water (px)",
              help="Height of the objects' bottom above the surface, as for a bird in the air."),
    Parameter("blur", "float", 1.0, 0.0, 10.0, unit="px", metavar="S",
              label="Reflection blur (px)", symbol="§5.2",
              help="Sigma of the Gaussian prefilter of the reflected colours (small waves "
              "soften them)."),
))

SPECS = (SPEC, COMPOSITE)
