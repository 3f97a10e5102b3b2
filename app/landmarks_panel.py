"""The landmarks panel: several picked vertices in a table, each with its best match and error.

The table is drawn from the model (:meth:`ViewerModel.landmark_rows`) whenever the landmarks,
the descriptors or the ground truth change; selecting a row picks that landmark (the views
show its heatmap and markers). The buttons call the window's actions (add the pick, go to a
vertex id, save / load CSV, remove, clear).
"""
from __future__ import annotations

from PySide6.QtCore import Qt
from PySide6.QtWidgets import (
    QAbstractItemView,
    QGridLayout,
    QHeaderView,
    QPushButton,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from .model.texts import ERROR_UNIT

COLUMNS = ("#", "vertex", "best match", "distance", "true match", f"error ({ERROR_UNIT})")


class LandmarkPanel(QWidget):
    """Table of landmarks with buttons; ``window`` is the MainWindow (its model and actions)."""

    def __init__(self, window):
        super().__init__(window)
        self.window_ = window
        self.table = QTableWidget(0, len(COLUMNS))
        self.table.setHorizontalHeaderLabels(COLUMNS)
        self.table.verticalHeader().setVisible(False)
        self.table.setSelectionBehavior(QAbstractItemView.SelectRows)
        self.table.setSelectionMode(QAbstractItemView.SingleSelection)
        self.table.setEditTriggers(QAbstractItemView.NoEditTriggers)
        self.table.horizontalHeader().setSectionResizeMode(QHeaderView.Stretch)
        self.table.setToolTip("Select a row to pick that landmark; error = geodesic distance "
                              "from the best match to the true match, over sqrt(area)")
        self.table.itemSelectionChanged.connect(self._selected)
        # two rows of three: the panel shares the window's width with the controls
        buttons = QGridLayout()
        self.buttons = {}
        for k, (key, text, tip) in enumerate((
                ("add", "Add pick", "Add the picked vertex to the landmarks (L)"),
                ("goto", "Go to id…", "Pick a vertex by its id, optionally as a landmark (G)"),
                ("remove", "Remove", "Remove the selected landmark"),
                ("clear", "Clear", "Remove every landmark"),
                ("save", "Save…", "Write the landmarks as CSV (slot,vertex rows)"),
                ("load", "Load…", "Read landmarks from a slot,vertex CSV"))):
            b = QPushButton(text)
            b.setToolTip(tip)
            buttons.addWidget(b, k // 3, k % 3)
            self.buttons[key] = b
        buttons.setColumnStretch(3, 1)
        w = window
        self.buttons["add"].clicked.connect(w.add_landmark)
        self.buttons["goto"].clicked.connect(w.ask_go_to_vertex)
        self.buttons["remove"].clicked.connect(self._remove)
        self.buttons["clear"].clicked.connect(w.model.clear_landmarks)
        self.buttons["save"].clicked.connect(lambda: w.controller.save_landmarks())
        self.buttons["load"].clicked.connect(lambda: w.ask_load_landmarks())
        lay = QVBoxLayout(self)
        lay.setContentsMargins(2, 2, 2, 2)
        lay.addWidget(self.table, 1)
        lay.addLayout(buttons)
        self._filling = False
        self.rows: list[dict] = []

    def refresh(self) -> None:
        m = self.window_.model
        self.rows = m.landmark_rows()
        self._filling = True
        self.table.setRowCount(len(self.rows))
        for r, row in enumerate(self.rows):
            best, truth, err = row["best"], row["truth"], row["error"]
            cells = (str(r + 1), f"{row['slot']}:{row['vertex']}",
                     f"{best[0]}:{best[1]}" if best else "not computed",
                     f"{best[2]:.4g}" if best else "",
                     f"{truth[0]}:{truth[1]}" if truth else ("none" if m.ground_truth is not None
                                                             else "no ground truth"),
                     f"{err:.4f}" if err is not None else "")
            for c, text in enumerate(cells):
                item = QTableWidgetItem(text)
                item.setTextAlignment(Qt.AlignCenter)
                self.table.setItem(r, c, item)
        pick = m.pick
        sel = next((r for r, row in enumerate(self.rows)
                    if pick == (row["slot"], row["vertex"])), None)
        if sel is None:
            self.table.clearSelection()
        else:
            self.table.selectRow(sel)
        self._filling = False
        has = bool(self.rows)
        for k in ("remove", "clear", "save"):
            self.buttons[k].setEnabled(has)
        self.buttons["add"].setEnabled(pick is not None)

    def _selected(self) -> None:
        if self._filling:
            return
        rows = self.table.selectionModel().selectedRows()
        if rows:
            row = self.rows[rows[0].row()]
            self.window_.model.set_pick(row["slot"], row["vertex"])

    def _remove(self) -> None:
        rows = self.table.selectionModel().selectedRows()
        if rows:
            self.window_.model.remove_landmark(rows[0].row())
