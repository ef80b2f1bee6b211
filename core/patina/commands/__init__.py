"""Subcommands of the ``patina`` command, one module each.

A module here defines ``register(subparsers)``, adding its parser with
``set_defaults(func=...)``; it may also define ``demo(samples, progress)``
returning ``[(title, image), ...]`` panels for ``patina demo``'s contact sheet.
"""
