"""Inside Krita (startup module): a photograph with strokes and the Patina docker, grabbed as PNG.

``krita_screenshot.py`` installs this as the startup extension; once the first
window exists it opens the cement-block sample with a ``source`` vector layer,
shows the docker with Water Stains chosen, runs it once (so the new layer shows
in the Layers docker), grabs the screen with Qt; with ``PATINA_KRITA_MENU_SHOT`` it then
opens Tools > Patina and grabs the screen again; and quits.
"""

import os

import numpy as np
from krita import Krita
from krita_cases import add_lines, encode_u8, sample
from PyQt5.QtCore import QTimer
from PyQt5.QtWidgets import QApplication

W, H = 640, 480


def show():
    app = Krita.instance()
    out = os.environ["PATINA_KRITA_SHOT"]
    window = app.activeWindow()
    window.qwindow().setGeometry(0, 0, 1280, 800)
    doc = app.createDocument(W, H, "cement wall", "RGBA", "U8", "", 300.0)
    view = window.addView(doc)
    window.showView(view)
    photo = doc.rootNode().childNodes()[0]
    photo.setName("photo")
    rgb = sample("cement_blocks.jpg", W, H)
    photo.setPixelData(encode_u8(np.concatenate([rgb, np.ones((H, W, 1), np.float32)], 2)),
                       0, 0, W, H)
    add_lines(doc, "source", [[(60, 40), (580, 40)]])
    add_lines(doc, "terminal", [[(20, 440), (620, 440)]])
    import patina_krita

    for other in window.dockers():  # room for the Patina docker's Run and Cancel
        if other.objectName() not in ("KisLayerBox", "ToolBox") and \
                not isinstance(other, patina_krita.ui.PatinaDocker):
            other.hide()
    docker = patina_krita.docker(window)
    docker.choose("water_stains")
    patina_krita.run("water_stains", doc, node=photo, **docker.values())
    # The photograph active again once Krita has made the new layer active (it does so
    # after the run returns), then the docker's preview on it.
    QTimer.singleShot(1000, lambda: doc.setActiveNode(photo))
    QTimer.singleShot(2000, docker.schedule_preview)
    doc.refreshProjection()
    QApplication.processEvents()

    def grab():
        QApplication.primaryScreen().grabWindow(0).save(out, "PNG")
        menu_shot = os.environ.get("PATINA_KRITA_MENU_SHOT")
        if not menu_shot:
            os._exit(0)
        open_menu(window)

        def grab_menu():
            QApplication.primaryScreen().grabWindow(0).save(menu_shot, "PNG")
            os._exit(0)

        QTimer.singleShot(1500, grab_menu)

    QTimer.singleShot(8000, grab)  # the preview's first run loads the methods


def open_menu(window):
    """Tools > Patina open in ``window``, as a click on Tools and a pause on Patina leave it."""
    bar = window.qwindow().menuBar()
    tools = next(a for a in bar.actions() if a.objectName() == "tools")
    bar.setActiveAction(tools)  # the menu bar's action highlighted and its menu shown
    menu = tools.menu()
    patina = next(a for a in menu.actions() if a.objectName() == "patina")
    menu.setActiveAction(patina)  # highlighted, its submenu shown at once


def start():
    Krita.instance().notifier().windowCreated.connect(lambda: QTimer.singleShot(1500, show))
