"""The UI poster: callables from other threads run on the UI thread, in order, all of them
even when one raises, without the worker touching Qt (see eqapp.qt.bridge)."""

from __future__ import annotations

import threading

from PySide6.QtWidgets import QWidget

from eqapp.qt.bridge import UiPoster


def test_posts_from_threads_run_on_the_ui_thread_in_order(qtbot, monkeypatch):
    parent = QWidget()
    poster = UiPoster(parent)
    ran: list[tuple[int, int, bool]] = []
    ui = threading.get_ident()
    reported = []
    monkeypatch.setattr("sys.excepthook", lambda *info: reported.append(info[0]))

    def work(worker: int) -> None:
        for k in range(200):
            if worker == 0 and k == 50:
                poster.post(lambda: 1 / 0)  # one fails; the rest still run
            poster.post(lambda k=k: ran.append((worker, k, threading.get_ident() == ui)))

    threads = [threading.Thread(target=work, args=(w,)) for w in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert ran == []  # nothing runs on the posting threads
    qtbot.waitUntil(lambda: len(ran) == 600, timeout=5000)
    assert all(on_ui for _w, _k, on_ui in ran)
    for worker in range(3):
        assert [k for w, k, _ in ran if w == worker] == list(range(200))
    assert reported == [ZeroDivisionError]
    parent.deleteLater()
