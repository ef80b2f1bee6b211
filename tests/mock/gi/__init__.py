"""Mock of PyGObject's ``gi`` for GIMP 3's API: see ``tests/mock/README.md``."""

_VERSIONS = {"Gimp": "3.0", "GimpUi": "3.0", "Gegl": "0.4", "Babl": "0.1", "Gio": "2.0",
             "Gtk": "3.0", "GdkPixbuf": "2.0"}


def require_version(namespace: str, version: str) -> None:
    """As PyGObject's: refuse a namespace or version the mock does not provide."""
    if _VERSIONS.get(namespace) != version:
        raise ValueError(f"Namespace {namespace} not available for version {version}")
