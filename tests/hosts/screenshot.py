"""Take the README's GIMP screenshots under Xvfb in the root (1280 x 800): Filters > Patina
open with every filter, and Water Stains' dialog with its input choices over the image.

    sudo .venv/bin/python tests/hosts/screenshot.py docs/gimp-patina.png docs/gimp-dialog.png

The menu is opened with the mouse at ``FILTERS_AT`` and ``PATINA_AT`` (positions found
on the 1280 x 800 display) while the dialog waits off the screen; the PNGs are reduced to
256 colours to stay small.
"""

import sys
import time
from pathlib import Path

from PIL import Image
from root import Root, build
from ui import gimp_ui, poll

FILTERS_AT = (425, 12)
PATINA_AT = (449, 490)


def main(argv):
    menu_target, dialog_target = Path(argv[0]), Path(argv[1])
    shot, dialog_shot = "/tmp/patina-screenshot.png", "/tmp/patina-dialog-shot.png"
    with Root(build()) as root:
        root.install_patina(probe=False)
        root.set_in_process(True)
        ready = "/tmp/patina-ui-ready"
        with gimp_ui(root, "import gimp_ui; gimp_ui.dialog_case('/tmp/patina-ui-ready')",
                     ready) as display:
            on_display = display.run
            display.window("Patina: Water Stains")  # the plug-in starts and shows its dialog
            # No window manager: place the windows by hand.
            main_window = on_display("xdotool", "search", "--onlyvisible", "--name",
                                     "GNU Image Manipulation Program|GIMP").split()[0]
            dialog = on_display("xdotool", "search", "--onlyvisible", "--name",
                                "Patina: Water Stains").split()[0]
            on_display("xdotool", "windowsize", main_window, "1280", "800")
            # The preview pane fills once the session process has loaded the methods.
            poll(lambda: display.shows_photograph(dialog), 90)
            on_display("xdotool", "windowmove", dialog, "330", "20")
            on_display("xdotool", "mousemove", "--sync", "1270", "790")  # no tooltip
            time.sleep(1.5)
            root.host_path(dialog_shot).unlink(missing_ok=True)
            on_display("scrot", "-o", dialog_shot)
            on_display("xdotool", "windowmove", dialog, "1400", "0")  # off the screen
            time.sleep(1.0)
            on_display("xdotool", "mousemove", "--sync", *map(str, FILTERS_AT), "click", "1")
            time.sleep(1.5)
            on_display("xdotool", "mousemove", "--sync", *map(str, PATINA_AT))
            time.sleep(0.5)
            on_display("xdotool", "key", "Right")  # open the submenu
            time.sleep(1.5)
            root.host_path(shot).unlink(missing_ok=True)
            on_display("scrot", "-o", shot)
        save_small(root.host_path(shot), menu_target)
        save_small(root.host_path(dialog_shot), dialog_target)


def save_small(shot: Path, target: Path) -> None:
    """Save the screenshot ``shot`` as ``target`` in 256 colours, to keep the README small."""
    with Image.open(shot) as image:
        image.convert("RGB").quantize(256).save(target, optimize=True)
    print(f"{target}: {target.stat().st_size // 1024} KB")


if __name__ == "__main__":
    main(sys.argv[1:])
