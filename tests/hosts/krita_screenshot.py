"""Take the README's Krita screenshots: Krita under Xvfb in the root (1280 x 800) with the
Patina docker, then with Tools > Patina open over it.

    sudo .venv/bin/python tests/hosts/krita_screenshot.py docs/krita-patina.png docs/krita-menu.png

The PNGs are reduced to 256 colours to stay small.
"""

import sys
from pathlib import Path

from krita_host import install, run_krita
from root import Root, build
from screenshot import save_small


def main(argv):
    target, menu_target = Path(argv[0]), Path(argv[1])
    shot, menu_shot = "/tmp/patina-krita-shot.png", "/tmp/patina-krita-menu-shot.png"
    with Root(build()) as root:
        root.install_patina(probe=False)
        root.set_in_process(True)
        install(root, "krita_ui")
        for path in (shot, menu_shot):
            root.host_path(path).unlink(missing_ok=True)
        run = run_krita(root, {"PATINA_KRITA_SHOT": shot, "PATINA_KRITA_MENU_SHOT": menu_shot},
                        timeout=300)
        for path, saved in ((shot, target), (menu_shot, menu_target)):
            if not root.host_path(path).exists():
                raise SystemExit(f"no {path}:\n{run.stdout[-2000:]}\n{run.stderr[-4000:]}")
            save_small(root.host_path(path), saved)


if __name__ == "__main__":
    main(sys.argv[1:])
