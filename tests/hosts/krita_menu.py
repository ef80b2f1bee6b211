"""Inside Krita (startup module): Tools > Patina's actions driven from the menu bar.

``test_krita_menu.py`` starts Krita with a file or without one. Once the first
window exists this module takes the Tools menu of the window's menu bar, its
Patina submenu and a job's entry and triggers it as a click would; then it opens
a second window and does the same there. It records, for each, the job the
window's Patina docker then shows, whether the docker is visible, its status line, the
combo boxes of the layers and paths it reads (and the document's paint layers), the page its
Help button opens, and every
exception that reached Python's excepthook (what Krita shows as "Script error"),
in the JSON file ``PATINA_KRITA_MENU`` names, and quits.
"""

import json
import os
import sys
import time
import traceback

from krita import Krita
from PyQt5.QtCore import QObject, QTimer, QUrl, pyqtSlot
from PyQt5.QtGui import QDesktopServices
from PyQt5.QtWidgets import QApplication, QCheckBox, QWidget

#: The entries to click, by the job they open.
CLICKS = ("segment", "reflection_matte", "water_stains")


def _submenu(actions, name):
    return next(a for a in actions if a.objectName() == name).menu()


def _pane(docker):
    """What the docker's preview pane shows: its text, and its picture's size (or None)."""
    pixmap = docker.preview.pixmap()
    return {"shown": docker.preview.isVisible(), "text": docker.preview.text(),
            "size": None if pixmap is None or pixmap.isNull()
            else [pixmap.width(), pixmap.height()]}


class _Opened(QObject):
    """A URL handler that keeps the paths it is asked to open."""

    def __init__(self):
        super().__init__()
        self.paths = []

    @pyqtSlot(QUrl)
    def open(self, url):
        self.paths.append(url.toLocalFile())


def _title(path):
    """The <h1> of a help page."""
    with open(path, encoding="utf-8") as f:
        text = f.read()
    return text.split("<h1>", 1)[1].split("</h1>", 1)[0] if "<h1>" in text else None


def click(window, job):
    """Trigger Tools > Patina > the job's entry in ``window``'s menu bar; what it showed."""
    tools = _submenu(window.qwindow().menuBar().actions(), "tools")
    patina = _submenu(tools.actions(), "patina")
    entry = next(a for a in patina.actions() if a.objectName() == f"patina_{job}")
    import patina_krita

    docker = patina_krita.docker(window)
    docker.choose(next(name for name in CLICKS if name != job))  # another job shown first,
    docker.status.setText("Earlier Job: not run")  # as a failed run of it leaves the status
    entry.trigger()
    for _ in range(3):  # the new rows are laid out over a few passes of the event loop
        QApplication.processEvents()
    status = docker.status.text()  # as the job is shown (a Run below changes it)
    shot = os.environ.get("PATINA_KRITA_MENU_SHOT")
    if shot and job == CLICKS[-1]:
        QApplication.primaryScreen().grabWindow(0).save(shot, "PNG")
    main = window.qwindow()
    screen = QApplication.primaryScreen().geometry()
    run_bottom = docker.run_button.mapToGlobal(docker.run_button.rect().bottomLeft()).y()
    squashed = [(docker.form.labelForField(w).text(), w.height(), w.minimumSizeHint().height())
                for w in docker.fields.findChildren(QWidget)
                if docker.form.labelForField(w) is not None
                and w.height() < w.minimumSizeHint().height()]
    fields = [w for w in docker.fields.findChildren(QWidget)
              if docker.form.labelForField(w) is not None]
    viewport = docker.scroll.viewport().height()
    in_view = sum(w.geometry().bottom() < viewport for w in fields)

    def disabled():
        return [docker.form.labelForField(w).text() for w in fields if not w.isEnabled()]

    # The preview pane runs once the fields have settled (its timer): wait for it.
    end = time.time() + 60
    while docker._preview_timer.isActive() and time.time() < end:
        QApplication.processEvents()
        time.sleep(0.02)
    preview = _pane(docker)
    document = Krita.instance().activeDocument()
    glance_s = None
    if document is not None:  # what the docker's glance every 100 ms costs here
        begun = time.perf_counter()
        patina_krita.adapter.glance(document)
        glance_s = time.perf_counter() - begun
    if job == "water_stains" and document is not None:
        # A source line drawn on the canvas, no field changed: the docker, looking at the
        # document every second, previews again.
        from krita_cases import add_lines

        lines = add_lines(document, "source", [[(4, 4), (60, 4)]])
        end = time.time() + 30
        while _pane(docker)["size"] is None and time.time() < end:
            QApplication.processEvents()
            time.sleep(0.05)
        preview["after_a_source_line"] = _pane(docker)
        # Run, clicked: the foot of the docker shows the progress bar while the job runs,
        # then the status line with the outcome; the new layer is taken away again.
        shown = []
        reports = docker._progress

        def progress(fraction, message):
            shown.append(docker.foot.currentWidget() is docker.progress)
            reports(fraction, message)

        docker._progress = progress
        before = [n.name() for n in document.rootNode().childNodes()]
        docker.run_button.click()
        del docker._progress
        added = [n for n in document.rootNode().childNodes() if n.name() not in before]
        preview["run"] = {"status": docker.status.text(), "bar_while_running": shown,
                          "status_after": docker.foot.currentWidget() is docker.status,
                          "added": [n.name() for n in added]}
        for node in added:
            node.remove()
        lines.remove()  # the document as it was, for the next window's clicks
        document.waitForDone()
        QApplication.processEvents()
    handler = _Opened()  # what Help asks the desktop to open (instead of a browser)
    QDesktopServices.setUrlHandler("file", handler, "open")
    try:
        docker.help_button.click()
    finally:
        QDesktopServices.unsetUrlHandler("file")
    opened = handler.paths
    switches = [w for w in fields if isinstance(w, QCheckBox)]
    greyed = [disabled()]
    for switch in switches:  # each switch flipped, then back
        switch.toggle()
        greyed.append(disabled())
        switch.toggle()
    document = Krita.instance().activeDocument()
    boxes = docker.fields.findChildren(patina_krita.ui.ChoiceBox)
    choices = [(docker.form.labelForField(box).text(),
                [box.itemText(i) for i in range(box.count())], box.currentText())
               for box in boxes]
    picked = []  # each item picked in turn: the name of the layer the docker then runs with
    for box in boxes:
        for i in range(1, box.count()):
            box.setCurrentIndex(i)
            picked.append([box.itemText(i), box.value().name()])
        box.setCurrentIndex(0)
    return {"job": job, "label": entry.text(), "shown": docker.jobs.currentData(),
            "greyed": greyed, "choices": choices, "picked": picked,
            "paint_layers": [] if document is None else [
                n.name() for n in document.rootNode().childNodes() if n.type() == "paintlayer"],
            "help": opened, "help_title": _title(opened[0]) if opened else None,
            "preview": preview,
            "visible": docker.isVisible(), "status": status,
            "window": [main.frameGeometry().width(), main.frameGeometry().height()],
            "screen": [screen.width(), screen.height()], "run_bottom": run_bottom,
            "squashed": squashed, "fields": len(fields), "fields_in_view": in_view,
            "viewport": viewport, "docker_height": docker.height(), "glance_s": glance_s}


def main(out):
    errors = []
    sys.excepthook = lambda *exc: errors.append("".join(traceback.format_exception(*exc)))
    app = Krita.instance()
    report = {"windows": [], "errors": errors, "documents": len(app.documents())}

    def in_window(window):
        for job in CLICKS:
            try:
                report["windows"].append(click(window, job))
            except Exception:
                errors.append(traceback.format_exc())

    def second():
        window = app.openWindow()
        window.qwindow().show()
        QApplication.processEvents()
        QTimer.singleShot(1000, lambda: finish(window))

    def finish(window):
        in_window(window)
        with open(out, "w") as f:
            json.dump(report, f, indent=1)
        os._exit(0)

    in_window(app.activeWindow())
    QTimer.singleShot(500, second)


def start():
    out = os.environ["PATINA_KRITA_MENU"]
    started = []

    def once():  # the second window opened later creates a window too: no second run
        if not started:
            started.append(True)
            QTimer.singleShot(1500, lambda: main(out))

    Krita.instance().notifier().windowCreated.connect(once)
