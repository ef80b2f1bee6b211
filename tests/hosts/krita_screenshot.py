"""Take the README's Krita screenshot: Krita under Xvfb in the root with the Patina docker.

    sudo .venv/bin/python tests/hosts/krita_screenshot.py docs/krita-patina.png

The PNG is reduced to 256 colours to stay small.
"""

import sys
from pathlib import Path

from krita_host import install, run_krita
from root import Root, build
from screenshot import save_small


def main(argv):
    target = Path(argv[0])
    shot = "/tmp/patina-krita-shot.png"
    with Root(build()) as root:
        root.install_patina(probe=False)
        root.set_in_process(True)
        install(root, "krita_ui")
        root.host_path(shot).unlink(missing_ok=True)
        run = run_krita(root, {"PATINA_KRITA_SHOT": shot}, timeout=300)
        if not root.host_path(shot).exists():
            raise SystemExit(f"no screenshot:\n{run.stdout[-2000:]}\n{run.stderr[-4000:]}")
        save_small(root.host_path(shot), target)


if __name__ == "__main__":
    main(sys.argv[1:])
