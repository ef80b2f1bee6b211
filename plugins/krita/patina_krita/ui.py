"""Krita's side of the user interface: one action per job in a Patina menu, and the docker.

Actions and fields are generated from ``patina.hosts.JOBS``: a new job appears
in the menu and the docker shows its parameters without a change here, and a
combo box of the document's layers or paths for each input it reads
(``hosts.choices``), the one named as the role wants chosen at first and
"(by name)" for the naming rule.
"""

from __future__ import annotations

from krita import DockWidget, Extension, Krita
from PyQt5.QtCore import Qt, QTimer, QUrl, pyqtSignal
from PyQt5.QtGui import QColor, QDesktopServices, QImage, QPixmap
from PyQt5.QtWidgets import (
    QApplication,
    QCheckBox,
    QColorDialog,
    QComboBox,
    QDoubleSpinBox,
    QFormLayout,
    QHBoxLayout,
    QLabel,
    QLineEdit,
    QMenu,
    QMessageBox,
    QProgressBar,
    QPushButton,
    QScrollArea,
    QSpinBox,
    QStackedWidget,
    QVBoxLayout,
    QWidget,
)

from .adapter import (
    BY_NAME,
    HERE,
    choice_items,
    chosen_item,
    glance,
    hosts,
    inputs_fingerprint,
    mode,
    named_key,
    prepare,
    preview,
    run,
)

DOCKER_ID = "patina_docker"
#: The docker's preview pane: its longest side, and how long after the last change of a
#: field it runs.
PREVIEW_SIDE = 180  # a docker shares its height with the fields and the Layers docker
PREVIEW_DELAY_MS = 60
#: How often the docker looks at the document for changes of the job's inputs.
WATCH_MS = 1000
#: How often it glances at the document (places, thumbnails, shapes: a few milliseconds).
GLANCE_MS = 100
MENU_ID = "patina"
#: Fields the docker asks to show above the preview where the dock area has room (the
#: Layers docker beside it still lists several layers at 1280 x 800), and the fewest it
#: shows (Krita's default layout stacks more dockers beside it; the rest scroll).
FIELD_ROWS = 4
FIELD_ROWS_LEAST = 2
#: Characters a combo box of the docker is sized for (its list shows whole names).
COMBO_CHARACTERS = 6
#: What the docker says of where the work runs, by :func:`mode`.
_WHERE = {"in-process": "Patina runs inside Krita.",
          "bridge": "Patina runs in its own Python, next to Krita."}


def _decimals(param) -> int:
    span = param.high - param.low
    return 3 if span <= 10 else 2 if span <= 1000 else 1


class ColorButton(QPushButton):
    """A button showing an RGB colour in [0, 1]; clicking it opens Qt's colour dialog.
    ``changed`` is sent when the user picks a colour."""

    changed = pyqtSignal()

    def __init__(self, rgb, parent=None):
        super().__init__(parent)
        self.set_value(rgb)
        self.clicked.connect(self._choose)

    def value(self) -> list[float]:
        return list(self._rgb)

    def set_value(self, rgb) -> None:
        self._rgb = [float(c) for c in rgb]
        name = QColor.fromRgbF(*self._rgb).name()
        self.setText(name)
        self.setStyleSheet(f"background-color: {name}; color: "
                           f"{'black' if sum(self._rgb) > 1.5 else 'white'};")

    def _choose(self) -> None:
        color = QColorDialog.getColor(QColor.fromRgbF(*self._rgb), self, self.toolTip())
        if color.isValid():
            self.set_value([color.redF(), color.greenF(), color.blueF()])
            self.changed.emit()


class ChoiceBox(QComboBox):
    """The active document's paint layers (or vector layers and their path shapes) for one
    ``hosts.Choice``, "(by name)" first.

    It lists them again each time it opens (and when the view changes), so it shows
    what the document has then; what was chosen stays chosen while it is there, else the
    one named as the role wants (where it reads one) is.
    """

    def __init__(self, choice, parent=None):
        super().__init__(parent)
        self.choice = choice
        self.setToolTip(choice.help)
        _compact(self)
        self.refill()

    @staticmethod
    def _document():
        return Krita.instance().activeDocument()

    def refill(self) -> None:
        document = self._document()
        kept = self.currentData() if self.count() else None
        self.blockSignals(True)
        self.clear()
        self.addItem("(by name)", BY_NAME)
        for label, key in choice_items(document, self.choice) if document is not None else []:
            self.addItem(label, key)
        index = self.findData(kept) if kept is not None else -1
        if index < 0 and document is not None:
            index = self.findData(named_key(document, self.choice))
        self.setCurrentIndex(max(index, 0))
        self.blockSignals(False)

    def showPopup(self) -> None:
        self.refill()
        super().showPopup()

    def value(self):
        """The chosen layer or shape of the active document; None: by name."""
        document = self._document()
        return None if document is None else chosen_item(document, self.currentData())


def _compact(box: QComboBox) -> None:
    """Size ``box`` for a few characters, not for its longest item (a layer's long name):
    the docker is narrow and its fields should not scroll sideways."""
    box.setSizeAdjustPolicy(QComboBox.AdjustToMinimumContentsLengthWithIcon)
    box.setMinimumContentsLength(COMBO_CHARACTERS)


def make_field(param):
    """A widget for one parameter, by its kind; returns (widget, read value)."""
    if param.kind == "float":
        widget = QDoubleSpinBox()
        widget.setDecimals(_decimals(param))
        widget.setRange(param.low, param.high)
        widget.setSingleStep((param.high - param.low) / 100)
        widget.setValue(param.default)
        read = widget.value
    elif param.kind == "int":
        widget = QSpinBox()
        widget.setRange(int(param.low), int(param.high))
        widget.setValue(param.default)
        read = widget.value
    elif param.kind == "bool":
        widget = QCheckBox()
        widget.setChecked(param.default)
        read = widget.isChecked
    elif param.kind == "choice":
        widget = QComboBox()
        for value, label in param.choices:
            widget.addItem(label, value)
        widget.setCurrentIndex([v for v, _ in param.choices].index(param.default))
        _compact(widget)
        read = widget.currentData
    elif param.kind == "color":
        widget = ColorButton(param.default)
        read = widget.value
    else:  # floats: a comma-separated list, checked by the job
        widget = QLineEdit(param.default)
        read = widget.text
    widget.setToolTip(param.help)
    return widget, read


def _changed_signal(widget):
    """The signal a field sends when the user changes it."""
    if isinstance(widget, QCheckBox):
        return widget.toggled
    if isinstance(widget, (QSpinBox, QDoubleSpinBox)):
        return widget.valueChanged
    if isinstance(widget, QComboBox):
        return widget.currentIndexChanged
    if isinstance(widget, QLineEdit):
        return widget.textChanged
    return widget.changed  # ColorButton


class _FieldsArea(QScrollArea):
    """The docker's scrolling fields: it asks Krita's dock area for ``rows_height`` (a few
    rows of fields) where there is room, and scrolls in less where there is not."""

    rows_height = 0

    def sizeHint(self):
        hint = super().sizeHint()
        hint.setHeight(max(hint.height(), self.rows_height))
        return hint


class PatinaDocker(DockWidget):
    """The chosen job's parameters, Run, a progress bar and Cancel."""

    def __init__(self):
        super().__init__()
        self.setWindowTitle("Patina")
        self._cancel = False
        self._readers: dict = {}
        self._choices: dict[str, ChoiceBox] = {}
        body = QWidget(self)
        layout = QVBoxLayout(body)
        self.jobs = QComboBox()
        for job in hosts.JOBS.values():
            self.jobs.addItem(job.label, job.name)
        self.jobs.currentIndexChanged.connect(self._show_job)
        layout.addWidget(self.jobs)
        # The help and the fields scroll, so a job with many parameters neither squashes its
        # fields into the docker's height nor grows Krita's window past the screen; the job
        # list, Run and the status stay in view.
        self.fields = QWidget()
        inner = QVBoxLayout(self.fields)
        self.form = QFormLayout()
        inner.addLayout(self.form)
        # What the job does, under its fields: the fields come first in a short docker.
        self.help = QLabel()
        self.help.setWordWrap(True)
        inner.addWidget(self.help)
        inner.addStretch(1)
        scroll = _FieldsArea()
        scroll.setWidgetResizable(True)
        scroll.setFrameShape(QScrollArea.NoFrame)
        scroll.setWidget(self.fields)
        self.scroll = scroll  # it asks for FIELD_ROWS of the job's fields (_show_job)
        layout.addWidget(scroll, 1)
        # The preview pane: the job's result over the layer as the fields change, for the
        # jobs fast enough to follow a control (hosts.Job.preview); the document is not
        # touched (no layer, no undo step) until Run.
        self.preview_box = QCheckBox("Preview")
        self.preview_box.setChecked(True)
        self.preview_box.toggled.connect(self.schedule_preview)
        layout.addWidget(self.preview_box)
        self.preview = QLabel()
        self.preview.setWordWrap(True)
        self.preview.setAlignment(Qt.AlignCenter)
        layout.addWidget(self.preview)
        self._preview_timer = QTimer(self)
        self._preview_timer.setSingleShot(True)
        self._preview_timer.setInterval(PREVIEW_DELAY_MS)
        self._preview_timer.timeout.connect(self.update_preview)
        # What the job reads on the canvas (a brush layer painted on, an object layer moved, a
        # source line edited) changes without a field: looked at every WATCH_MS.
        self._watched = None
        self._watch = QTimer(self)
        self._watch.setInterval(WATCH_MS)
        self._watch.timeout.connect(self.watch_inputs)
        # ... and glanced at every GLANCE_MS (adapter.glance: the layers' places and
        # thumbnails, the shapes), read at once when the glance changes.
        self._glanced = None
        self._glance = QTimer(self)
        self._glance.setInterval(GLANCE_MS)
        self._glance.timeout.connect(self.glance_inputs)
        self.progress = QProgressBar()
        self.progress.setRange(0, 1000)
        self.progress.setValue(0)
        self.progress.setFormat("")
        self.progress.setTextVisible(True)
        buttons = QHBoxLayout()
        self.run_button = QPushButton("Run")
        self.run_button.clicked.connect(self.run_job)
        self.cancel_button = QPushButton("Cancel")
        self.cancel_button.setEnabled(False)
        self.cancel_button.clicked.connect(self.cancel)
        self.help_button = QPushButton("Help")
        self.help_button.setToolTip("Open this job's page of Patina's help")
        self.help_button.clicked.connect(self.open_help)
        buttons.addWidget(self.run_button)
        buttons.addWidget(self.cancel_button)
        buttons.addWidget(self.help_button)
        layout.addLayout(buttons)
        self.status = QLabel()
        self.status.setWordWrap(True)
        # The progress bar while a job runs, the status line (the last outcome) otherwise:
        # one row of the docker's height for both, which the fields get back.
        self.foot = QStackedWidget()
        self.foot.addWidget(self.status)
        self.foot.addWidget(self.progress)
        layout.addWidget(self.foot)
        self.setWidget(body)
        self._show_job()

    def canvasChanged(self, canvas) -> None:
        for box in self._choices.values():  # another document's layers and paths
            box.refill()

    def job(self):
        return hosts.get_job(self.jobs.currentData())

    def choose(self, name: str) -> None:
        """Show the job ``name`` (what the Patina menu's actions do), and start loading the
        methods while the user sets its parameters."""
        self.jobs.setCurrentIndex(self.jobs.findData(name))
        prepare()
        self.show()
        self.raise_()

    def _show_job(self) -> None:
        job = self.job()
        self.help.setText(job.help)
        self.status.setText(_WHERE[mode()])  # not the last job's outcome
        while self.form.rowCount():
            self.form.removeRow(0)
        self._readers = {}
        self._choices = {}
        for choice in hosts.choices(job):  # the inputs first, then the parameters
            self._choices[choice.name] = ChoiceBox(choice)
            self.form.addRow(choice.label, self._choices[choice.name])
        widgets = {}
        for param in job.params:
            widget, read = make_field(param)
            self.form.addRow(param.label, widget)
            self._readers[param.name] = read
            widgets[param.name] = widget
        for param in job.params:  # greyed while its switch makes it unused
            if param.unless:
                switch, widget = widgets[param.unless], widgets[param.name]
                widget.setEnabled(not switch.isChecked())
                switch.toggled.connect(lambda on, w=widget: w.setEnabled(not on))
        for widget in [*widgets.values(), *self._choices.values()]:
            _changed_signal(widget).connect(self.schedule_preview)
        self.scroll.rows_height = self._rows_height(FIELD_ROWS)
        self.scroll.setMinimumHeight(self._rows_height(FIELD_ROWS_LEAST))
        self.scroll.updateGeometry()
        self.preview_box.setVisible(bool(job.preview))
        self._clear_preview()
        self.preview.setVisible(bool(job.preview))
        self._watched = None
        for timer in (self._watch, self._glance):
            if job.preview:
                timer.start()
            else:
                timer.stop()
        self.schedule_preview()

    def _rows_height(self, rows: int) -> int:
        """The height the fields' first ``rows`` rows take in the scroll area, with the
        margins around them and room for a horizontal scroll bar."""
        heights = []
        for row in range(min(rows, self.form.rowCount())):
            items = [self.form.itemAt(row, role)
                     for role in (QFormLayout.LabelRole, QFormLayout.FieldRole)]
            heights.append(max(i.sizeHint().height() for i in items if i is not None))
        margins = self.fields.layout().contentsMargins()
        gaps = max(self.form.verticalSpacing(), 0) * max(len(heights) - 1, 0)
        return (sum(heights) + gaps + margins.top() + margins.bottom()
                + self.scroll.horizontalScrollBar().sizeHint().height())

    def _previewed_document(self):
        """The active document while the pane shows its preview (else None: nothing to
        watch)."""
        document = Krita.instance().activeDocument()
        return document if self.isVisible() and self.preview_box.isChecked() else None

    def watch_inputs(self) -> None:
        """Preview again when what the job reads from the document has changed."""
        document = self._previewed_document()
        if document is None:
            return
        seen = inputs_fingerprint(self.job().name, document, **self.values(), **self.chosen())
        if seen != self._watched:  # since the last preview
            self._watched = seen
            self.schedule_preview()

    def glance_inputs(self) -> None:
        """Look at what the job reads as soon as a glance at the document sees a change."""
        document = self._previewed_document()
        if document is None:
            return
        now = glance(document)
        if now != self._glanced:
            self._glanced = now
            self.watch_inputs()

    def schedule_preview(self, *_) -> None:
        """Preview again once the fields have not changed for a moment (a drag sends many
        changes)."""
        if self.job().preview and self.preview_box.isChecked():
            self._preview_timer.start()
        else:
            self._preview_timer.stop()
            self._clear_preview()

    def _clear_preview(self) -> None:
        self.preview.clear()
        self.preview.setMinimumHeight(0)

    def update_preview(self) -> None:
        """The shown job's preview on the active layer, or why there is none."""
        job, document = self.job(), Krita.instance().activeDocument()
        self._clear_preview()
        if document is None:
            self.preview.setText("Preview: open an image.")
            return
        try:
            raster, self._watched = preview(job.name, document, side=PREVIEW_SIDE,
                                            **self.values(), **self.chosen())
        except hosts.JobError as err:
            self._watched = inputs_fingerprint(job.name, document, **self.values(),
                                               **self.chosen())
            self.preview.setText(f"Preview: {err}")
            return
        image = QImage(raster.data, raster.width, raster.height, 3 * raster.width,
                       QImage.Format_RGB888)
        self.preview.setPixmap(QPixmap.fromImage(image))  # a copy: raster.data may go
        self.preview.setMinimumHeight(raster.height)  # the fields scroll above it instead

    def open_help(self) -> None:
        """The job's page (:mod:`patina.hosts.help`, written by install-plugin) in the
        desktop's browser."""
        QDesktopServices.openUrl(QUrl.fromLocalFile(str(hosts.help_page(HERE, self.job()))))

    def values(self) -> dict:
        """The parameters as the fields show them."""
        return {name: read() for name, read in self._readers.items()}

    def chosen(self) -> dict:
        """The layers and paths chosen for the job's inputs (None: by name), by choice name."""
        return {name: box.value() for name, box in self._choices.items()}

    def _progress(self, fraction: float, message: str) -> None:
        self.progress.setValue(round(1000 * max(0.0, min(1.0, fraction))))
        self.progress.setFormat(f"{message} %p%" if message else "%p%")
        QApplication.processEvents()  # draws the bar and lets Cancel be clicked
        if self._cancel:
            raise hosts.JobCancelled("cancelled")

    def cancel(self) -> None:
        self._cancel = True
        self.status.setText("Cancelling...")
        self.progress.setFormat("Cancelling... %p%")

    def run_job(self) -> None:
        """Run the shown job on the active layer; an error goes to a message box."""
        job = self.job()
        self._cancel = False
        self.run_button.setEnabled(False)
        self.cancel_button.setEnabled(True)
        self.status.setText(f"{job.label}: running")
        self.foot.setCurrentWidget(self.progress)
        try:
            added = run(job.name, Krita.instance().activeDocument(), progress=self._progress,
                        **self.values(), **self.chosen())
            self.status.setText(f"{job.label}: added {', '.join(n.name() for n in added)}")
        except hosts.JobCancelled:
            self.status.setText(f"{job.label}: cancelled, nothing changed")
        except hosts.JobError as err:
            self.status.setText(f"{job.label}: not run")
            QMessageBox.warning(self, f"Patina: {job.label}", str(err))
        except Exception as err:  # a bug: say so rather than lose it in Krita's log
            self.status.setText(f"{job.label}: failed")
            QMessageBox.critical(self, f"Patina: {job.label}",
                                 f"{job.label} failed: {type(err).__name__}: {err}")
        finally:
            self.run_button.setEnabled(True)
            self.cancel_button.setEnabled(False)
            self.progress.setValue(0)
            self.progress.setFormat("")
            self.foot.setCurrentWidget(self.status)


def docker(window=None):
    """The Patina docker of ``window`` (default: the active window), or None."""
    window = window or Krita.instance().activeWindow()
    if window is None:
        return None
    return next((d for d in window.dockers() if isinstance(d, PatinaDocker)), None)


class PatinaExtension(Extension):
    """A Patina menu under Tools with one action per job; each shows the job in the docker."""

    def setup(self) -> None:
        pass

    def createActions(self, window) -> None:
        main = window.qwindow()
        menu_action = window.createAction(MENU_ID, "Patina", "tools")
        menu = QMenu("Patina", main)
        menu_action.setMenu(menu)
        for job in hosts.JOBS.values():
            action = window.createAction(hosts.action_name(job), job.label + "...",
                                         f"tools/{MENU_ID}")
            action.setToolTip(job.help)
            # The Window that createActions gets is a wrapper Krita may delete once the call
            # returns (a session started with a file): keep its main window, whose docker the
            # action shows (the active window may be another one).
            action.triggered.connect(lambda _=False, name=job.name: self.show_job(main, name))

    @staticmethod
    def show_job(main_window, name: str) -> None:
        """Show job ``name`` in the Patina docker of ``main_window`` (a QMainWindow)."""
        found = main_window.findChild(PatinaDocker)
        if found is not None:
            found.choose(name)


__all__ = ["DOCKER_ID", "ChoiceBox", "ColorButton", "PatinaDocker", "PatinaExtension", "docker",
           "make_field"]
