"""The PySide6 + pyqtgraph shell: widgets bound to the core's Session; no numerics here."""
