"""Subcommands of the ``patina`` command, one module each.

A module here defines ``register(subparsers)``, adding its parsers with
``set_defaults(func=...)``; it may also define ``demo(progress)`` returning
:class:`._panels.Panel` entries for ``patina demo``'s contact sheet. Its
top-level imports are the standard library and :mod:`patina.specs` only
(numpy, OpenCV and the methods are imported by the functions that run), so
that building the parser for ``patina --version`` or ``--help`` stays fast.

- :mod:`.propagate`: ``segment``, ``colorize``, ``recolor``, ``tone`` (thesis chapter 6).
- :mod:`.reflection`: ``reflection-matte``, ``reflection-composite`` (chapter 5).
- :mod:`.stains`: ``stains`` (chapter 3).
- :mod:`.weathering`: ``weather``, ``deweather``, ``weather-transfer`` (chapter 4).
- :mod:`.demo`: ``demo``, every method's demo on the bundled samples.
- :mod:`.install_plugin`: ``install-plugin`` (:mod:`._plugins`, :mod:`._host_gimp`,
  :mod:`._host_krita`: the hosts it installs into).
- :mod:`.doctor`: ``doctor``, what this installation can run.
- :mod:`._common`: outputs written all or nothing, argument types, the progress bar;
  :mod:`._panels`: the demo's panels.
"""

#: The command modules, in the order ``patina --help`` lists their commands (the methods in
#: the hosts' menu order, then the tools).
MODULES = [
    "propagate",
    "reflection",
    "stains",
    "weathering",
    "demo",
    "install_plugin",
    "doctor",
]
#: The modules whose ``demo(progress)`` make ``patina demo``'s panels, in the contact
#: sheet's order (the same).
DEMOS = ["propagate", "reflection", "stains", "weathering"]
