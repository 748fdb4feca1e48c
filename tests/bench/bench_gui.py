"""Benchmark: the real window under a slider drag and during playback (run by hand).

    xvfb-run -a -s "-screen 0 2400x1400x24" python tests/bench/bench_gui.py \
        [CLIP.bvh] [--steps 90] [--play 3]

Opens the clip in ``eqapp.app.build_window``, selects the legs and drags the A slider as a
mouse would (``setSliderDown(True)``, one ``setValue`` every 16 ms from a QTimer, release).
Measures:

* slider → new frame: from each ``setValue`` to the viewport's first paint after the
  session delivered that result (``output_changed`` then ``frames_drawn``); median and p95.
  Steps whose result was superseded before it arrived (newest wins) are counted, not timed.
  A result is counted for the newest step when it arrives, though it may have been computed
  for an older request (the session shows any result newer than the one on screen), so a
  window that skips requests looks faster than it is; "its request → its result" times each
  shown result from the setValue that asked for it: how old the picture is when it shows.
* UI stall: a 5 ms QTimer heartbeat; the longest gap between two ticks during the drag.
* playback: viewport draws per second with two skeletons at 1280×720 while the timeline
  plays, and how many clip frames were skipped (the clock follows the wall, drawing may not).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("QT_QPA_PLATFORM", "xcb")

_HERE = Path(__file__).resolve()
sys.path.insert(0, str(_HERE.parents[2]))
_DATA = [_HERE.parents[1] / "data"]

LATENCY_BUDGET_MS = 8.0  # the engine's compute budget; what we see end to end adds the paint
STALL_BUDGET_MS = 50.0
PLAY_SIZE = (1280, 720)


def _clip() -> Path:
    folder = next((d for d in _DATA if d.is_dir()), _DATA[-1])
    return folder / "cmu_01_01_playground_forward_jumps.bvh"


class Heartbeat:
    """A 5 ms timer on the UI thread; a long gap between ticks is a stall."""

    def __init__(self, QTimer, Qt):
        self.times: list[float] = []
        self.timer = QTimer()
        self.timer.setTimerType(Qt.TimerType.PreciseTimer)
        self.timer.setInterval(5)
        self.timer.timeout.connect(lambda: self.times.append(time.perf_counter()))

    def start(self) -> None:
        self.times = [time.perf_counter()]
        self.timer.start()

    def stop(self) -> np.ndarray:
        self.timer.stop()
        self.times.append(time.perf_counter())
        return np.diff(self.times) * 1e3


def wait(app, condition, timeout: float = 30.0) -> None:
    """Run the event loop (as the app does) until ``condition()``; polled every 2 ms."""
    from PySide6.QtCore import QEventLoop, QTimer

    loop = QEventLoop()
    end = time.perf_counter() + timeout
    poll = QTimer()
    poll.setInterval(2)

    def check() -> None:
        if condition() or time.perf_counter() > end:
            loop.quit()

    poll.timeout.connect(check)
    poll.start()
    if not condition():
        loop.exec()
    poll.stop()
    if not condition():
        raise TimeoutError("the window did not get there in time")


def pump(app, seconds: float) -> None:
    end = time.perf_counter() + seconds
    wait(app, lambda: time.perf_counter() >= end, timeout=seconds + 5)


def thread_cpu() -> dict[str, float]:
    """CPU seconds so far of the UI thread, the session's workers and the whole process
    (llvmpipe's threads included): far less sensitive to a busy machine than wall clock."""
    import threading

    worker = 0.0
    for thread in threading.enumerate():
        if thread.name.startswith("eqapp") and thread.ident is not None:
            worker += time.clock_gettime(time.pthread_getcpuclockid(thread.ident))
    return {"ui": time.thread_time(), "worker": worker, "process": time.process_time()}


def drag_bench(app, window, steps: int, QTimer, Qt) -> dict:
    from eqapp.qt.band_slider import gain_to_position

    session, viewport = window.session, window.viewport
    slider = window.equalizer.sliders["A"].slider
    positions = np.linspace(gain_to_position(1.0), gain_to_position(1.8), steps).astype(int)
    positions = np.r_[positions, positions[::-1][1:]]  # up and back down, as a hand does
    sent: list[float] = []  # perf_counter of each setValue
    asked: dict[int, float] = {}  # request serial -> when the setValue that made it ran
    # Keyed by the newest step when a result arrives (the bench's figure before round 6)
    # and by the request the result was computed for (its real age): a window that skips
    # requests shows results older than the newest step, which the first key hides.
    delivered: dict[int, float] = {}
    shown: dict[int, float] = {}
    delivered_own: dict[int, float] = {}
    shown_own: dict[int, float] = {}
    waiting: list[tuple[int, int]] = []

    def on_output() -> None:
        now, serial = time.perf_counter(), session._shown_serial
        delivered[len(sent) - 1] = now
        delivered_own[serial] = now
        waiting.append((len(sent) - 1, serial))

    def on_drawn(_count: int) -> None:
        now = time.perf_counter()
        while waiting:
            step, serial = waiting.pop()
            shown.setdefault(step, now)
            shown_own.setdefault(serial, now)

    session.output_changed.connect(on_output)
    viewport.frames_drawn.connect(on_drawn)
    beat = Heartbeat(QTimer, Qt)
    mover = QTimer()
    mover.setTimerType(Qt.TimerType.PreciseTimer)
    mover.setInterval(16)
    done = []

    def move() -> None:
        k = len(sent)
        if k >= len(positions):
            mover.stop()
            slider.setSliderDown(False)
            done.append(time.perf_counter())
            return
        sent.append(time.perf_counter())
        slider.setValue(int(positions[k]))
        asked.setdefault(session.runner.latest_serials().get("apply", 0), sent[-1])

    undo_before = window.undo.count()
    cpu_before = thread_cpu()
    beat.start()
    slider.setSliderDown(True)
    mover.timeout.connect(move)
    started = time.perf_counter()
    mover.start()
    wait(app, lambda: bool(done), timeout=120)
    wait(app, lambda: not session.busy and not waiting, timeout=30)
    pump(app, 0.1)
    gaps = beat.stop()
    elapsed = time.perf_counter() - started
    cpu = {k: (v - cpu_before[k]) * 1e3 / len(sent) for k, v in thread_cpu().items()}
    session.output_changed.disconnect(on_output)
    viewport.frames_drawn.disconnect(on_drawn)
    latency = np.array([shown[k] - sent[k] for k in shown]) * 1e3
    compute = np.array([delivered[k] - sent[k] for k in delivered]) * 1e3
    age = np.array([shown_own[k] - asked[k] for k in shown_own if k in asked]) * 1e3
    age_compute = np.array([delivered_own[k] - asked[k] for k in delivered_own if k in asked])
    return {
        "steps": len(sent),
        "shown": len(shown),
        "latency": latency,
        "compute": compute,
        "age": age,
        "age_compute": age_compute * 1e3,
        "gaps": gaps,
        "elapsed": elapsed,
        "undo_steps": window.undo.count() - undo_before,
        "gain": session.gain("LeftUpLeg", "A"),
        "cpu": cpu,
    }


def play_bench(app, window, seconds: float) -> dict:
    session, viewport = window.session, window.viewport
    frames: list[int] = []
    session.frame_changed.connect(frames.append)
    session.set_frame(0)
    pump(app, 0.2)
    start_draws = viewport.draw_count
    from PySide6.QtCore import Qt, QTimer

    beat = Heartbeat(QTimer, Qt)
    beat.start()
    started = time.perf_counter()
    window.timeline.set_playing(True)
    pump(app, seconds)
    window.timeline.set_playing(False)
    elapsed = time.perf_counter() - started
    gaps = beat.stop()
    session.frame_changed.disconnect(frames.append)
    draws = viewport.draw_count - start_draws
    steps = np.diff(np.r_[0, frames]) if frames else np.zeros(0)
    steps = steps[steps > 0]  # a loop back to 0 is not a skip
    return {
        "fps": draws / elapsed,
        "clip_fps": session.clip.fps,
        "frames_advanced": int(steps.sum()),
        "frames_shown": len(frames),
        "skipped": int(np.maximum(steps - 1, 0).sum()),
        "elapsed": elapsed,
        "size": (viewport.width(), viewport.height()),
        "gaps": gaps,
    }


def size_viewport(app, window, size: tuple[int, int]) -> None:
    """Grow the window until the viewport itself is ``size``."""
    for _ in range(4):
        dw, dh = size[0] - window.viewport.width(), size[1] - window.viewport.height()
        if not dw and not dh:
            return
        window.resize(window.width() + dw, window.height() + dh)
        pump(app, 0.15)


def _row(name: str, value: str, budget: str, ok: bool | None) -> str:
    verdict = "" if ok is None else ("ok" if ok else "OVER")
    return f"{name:44s} {value:>22s} {budget:>14s} {verdict:>5s}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("clip", nargs="?", type=Path, default=_clip())
    parser.add_argument("--steps", type=int, default=90, help="setValue steps each way")
    parser.add_argument("--play", type=float, default=3.0, help="seconds of playback")
    parser.add_argument("--rectify", action="store_true", help="drag with foot repair on")
    args = parser.parse_args()

    from PySide6.QtCore import QSettings, Qt, QTimer
    from PySide6.QtWidgets import QApplication

    from eqapp.app import build_window
    from eqapp.qt.viewport import prepare_application

    prepare_application()
    app = QApplication.instance() or QApplication([sys.argv[0]])
    settings = QSettings(str(Path("/tmp/eqapp_bench_settings.ini")), QSettings.Format.IniFormat)
    opened = time.perf_counter()
    window = build_window(args.clip, play=False, settings=settings)
    window.resize(1400, 900)
    window.show()
    wait(app, lambda: window.session.output is not None and not window.session.busy, 60)
    open_s = time.perf_counter() - opened
    window.joint_tree.select_group("legs")
    if args.rectify:
        window.rectify_action.setChecked(True)
        wait(app, lambda: window.session.result.rectified and not window.session.busy, 60)
    pump(app, 0.3)
    clip = window.session.clip
    ctx = window.viewport.ctx
    renderer = ctx.info["GL_RENDERER"] if ctx is not None else "no GL"

    drag = drag_bench(app, window, args.steps, QTimer, Qt)
    size_viewport(app, window, PLAY_SIZE)
    play = play_bench(app, window, args.play)

    lat, comp, gaps = drag["latency"], drag["compute"], drag["gaps"]
    print(
        f"clip: {args.clip.name} ({clip.n_frames} frames, {clip.skeleton.n_joints} joints, "
        f"{clip.fps:g} fps); opened in {open_s:.2f} s; GL: {renderer}"
    )
    print(
        f"drag: {drag['steps']} setValue steps every 16 ms over {drag['elapsed']:.2f} s, "
        f"legs selected, band A, rectify {'on' if args.rectify else 'off'}; "
        f"{drag['shown']} results painted, {drag['steps'] - drag['shown']} superseded; "
        f"{drag['undo_steps']} undo step(s)"
    )
    print(_row("measure", "value", "budget", None))
    print("-" * 88)
    print(
        _row(
            "slider → result delivered (median / p95)",
            f"{np.median(comp):.1f} / {np.percentile(comp, 95):.1f} ms",
            f"{LATENCY_BUDGET_MS:g} ms compute",
            None,
        )
    )
    print(
        _row(
            "slider → new frame painted (median / p95)",
            f"{np.median(lat):.1f} / {np.percentile(lat, 95):.1f} ms",
            "(end to end)",
            None,
        )
    )
    for name, values in (("delivered", drag["age_compute"]), ("painted", drag["age"])):
        print(
            _row(
                f"its request → its result {name} (median / p95)",
                f"{np.median(values):.1f} / {np.percentile(values, 95):.1f} ms",
                "",
                None,
            )
        )
    print(
        _row(
            "longest UI-thread stall during the drag",
            f"{gaps.max():.1f} ms",
            f"< {STALL_BUDGET_MS:g} ms",
            gaps.max() < STALL_BUDGET_MS,
        )
    )
    print(
        _row(
            "heartbeat gaps over 20 ms during the drag",
            f"{int((gaps > 20).sum())} of {len(gaps)}",
            "",
            None,
        )
    )
    cpu = drag["cpu"]
    print(
        _row(
            "CPU per step: UI thread / worker / process",
            f"{cpu['ui']:.1f} / {cpu['worker']:.1f} / {cpu['process']:.1f} ms",
            "",
            None,
        )
    )
    w, h = play["size"]
    print(
        _row(
            f"playback draws/s, 2 skeletons, {w}×{h}",
            f"{play['fps']:.1f} /s",
            "≥ 60 /s",
            play["fps"] >= 60,
        )
    )
    print(
        _row(
            f"clip frames skipped in {play['elapsed']:.1f} s playback",
            f"{play['skipped']} of {play['frames_advanced']}",
            f"(clip {play['clip_fps']:g} fps)",
            None,
        )
    )
    print(
        _row(
            "longest UI-thread stall during playback",
            f"{play['gaps'].max():.1f} ms",
            f"< {STALL_BUDGET_MS:g} ms",
            play["gaps"].max() < STALL_BUDGET_MS,
        )
    )
    window.session.mark_saved()
    window.close()


if __name__ == "__main__":
    main()
