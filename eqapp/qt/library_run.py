"""File ▸ Apply Edit to Clips…: the edit on screen run over a library of clips, from the window.

The same batch as ``eqapp batch`` (:func:`eqapp.batch.runner.run_job`: a local Dask cluster,
each output written atomically, a report as CSV and JSON beside the outputs, no input ever
overwritten), with the window's edit as its recipe: what the animator sees is what every clip
gets, its joints carried to other rigs by role. Everything is checked before any work (the
outputs against the inputs and the recipe's clips): a problem is one line and nothing runs.
The batch runs on a thread of its own, the dialog over the window lists each clip as it is
done, and Stop lets the clips in flight finish and sends no more.
"""

from __future__ import annotations

import threading
from pathlib import Path

from PySide6.QtCore import Qt
from PySide6.QtWidgets import (
    QDialog,
    QDialogButtonBox,
    QLabel,
    QListWidget,
    QProgressBar,
    QPushButton,
    QVBoxLayout,
)

from ..batch.report import CANCELLED, FAILED, OK, REPORT_CSV, SKIPPED
from .loader import one_line

#: Each clip's row begins with its status's mark.
MARKS = {OK: "✓", FAILED: "✗", SKIPPED: "=", CANCELLED: "–"}


def start(window, inputs: list[Path], out_dir: Path, workers: int | None = None):
    """Check the batch and open its dialog running it; None (after one error box) when
    the check fails."""
    from ..batch.runner import prepare

    try:
        job = prepare(window.session.to_recipe(None), inputs, out_dir)
    except (ValueError, OSError) as exc:
        window.show_error("Cannot apply the edit to these clips", one_line(exc))
        return None
    if not job.clips:
        window.show_error("No clips to apply the edit to", "The files chosen hold no .bvh clip.")
        return None
    dialog = LibraryRun(window, job, workers)
    dialog.show()
    dialog.run()
    return dialog


class LibraryRun(QDialog):
    def __init__(self, window, job, workers: int | None = None):
        super().__init__(window)
        self.setWindowTitle("Apply Edit to Clips")
        # over the window while it runs: the window cannot close under a running batch
        self.setWindowModality(Qt.WindowModality.WindowModal)
        self.window_ = window
        self.job, self.workers = job, workers
        total = len(job.clips)
        self.report = None
        self.error = ""
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.heading = QLabel(f"{total} clips → {job.out_dir}")
        self.heading.setWordWrap(True)
        self.bar = QProgressBar()
        self.bar.setRange(0, total)
        self.bar.setValue(0)
        self.rows = QListWidget()
        self.summary = QLabel("Starting the workers…")
        self.summary.setWordWrap(True)
        buttons = QDialogButtonBox()
        self.stop_button = QPushButton("Stop")
        self.stop_button.setToolTip("Send no more clips; those running finish and are written")
        self.stop_button.clicked.connect(self.stop)
        self.close_button = buttons.addButton(QDialogButtonBox.StandardButton.Close)
        self.close_button.setEnabled(False)
        self.close_button.clicked.connect(self.accept)
        buttons.addButton(self.stop_button, QDialogButtonBox.ButtonRole.ActionRole)
        layout = QVBoxLayout(self)
        for widget in (self.heading, self.bar, self.rows, self.summary, buttons):
            layout.addWidget(widget)
        self.resize(560, 360)

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def run(self) -> None:
        self._thread = threading.Thread(target=self._work, name="eqapp-library", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self.stop_button.setEnabled(False)
        self.summary.setText("Stopping: the clips running finish and are written…")

    def _work(self) -> None:
        from ..batch.runner import run_job

        post = self.window_.poster.post
        try:
            report = run_job(
                self.job,
                workers=self.workers,
                on_result=lambda row: post(lambda: self._add(row)),
                stop=self._stop.is_set,
            )
        except Exception as exc:  # a cluster that cannot start: one line, never a crash
            error = one_line(exc)
            post(lambda: self._done(None, error))
        else:
            post(lambda: self._done(report, ""))

    def _add(self, row) -> None:
        name = Path(row.input).name
        text = f"{MARKS.get(row.status, '?')} {name}"
        if row.error:
            text += f": {row.error}"
        elif row.notes:  # the clip's warnings, as eqapp info gives them: on hover
            text += f" (note{'s' if len(row.notes) > 1 else ''}: {row.notes[0][:60]}…)"
        self.rows.addItem(text)
        tip = "\n".join([f"{row.input}\n→ {row.output}", *(f"Note: {n}" for n in row.notes)])
        self.rows.item(self.rows.count() - 1).setToolTip(tip)
        self.rows.scrollToBottom()
        self.bar.setValue(self.bar.value() + 1)
        self.summary.setText(f"{self.bar.value()} of {self.bar.maximum()} done")

    def _done(self, report, error: str) -> None:
        self.report, self.error = report, error
        self.stop_button.setEnabled(False)
        self.close_button.setEnabled(True)
        if report is None:
            self.summary.setText(f"The batch could not run: {error}")
            return
        self.bar.setValue(self.bar.maximum())
        first = report.summary().splitlines()[0]
        self.summary.setText(f"{first}. The report is {REPORT_CSV} in {self.job.out_dir}.")
        self.window_.statusBar().showMessage(f"Applied the edit: {first}", 8000)

    def reject(self) -> None:  # Escape or the title bar's close: never while running
        if self.running:
            self.stop()
            return
        super().reject()

    def closeEvent(self, event) -> None:
        if self.running:
            self.stop()
            event.ignore()
            return
        super().closeEvent(event)
