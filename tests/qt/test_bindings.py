"""signals_blocked: nothing emitted inside, the previous blocking restored, even on errors."""

from __future__ import annotations

import pytest
from PySide6.QtWidgets import QSpinBox

from eqapp.qt.bindings import signals_blocked


def test_signals_blocked_restores_what_each_object_had(qtbot):
    a, b = QSpinBox(), QSpinBox()
    seen = []
    a.valueChanged.connect(seen.append)
    b.valueChanged.connect(seen.append)
    b.blockSignals(True)  # already blocked before: stays blocked after
    with pytest.raises(RuntimeError), signals_blocked(a, b):
        a.setValue(3)
        with signals_blocked(a):
            a.setValue(4)
        assert a.signalsBlocked()  # the inner block gave back the outer's blocking
        raise RuntimeError("boom")
    assert seen == [] and not a.signalsBlocked() and b.signalsBlocked()
    a.setValue(5)
    assert seen == [5]
