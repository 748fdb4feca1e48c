"""Benchmark: texture and blend weight drags in the real window, and a DTW suggestion (by hand).

    xvfb-run -a -s "-screen 0 2400x1400x24" python tests/bench/bench_method.py \
        [CLIP.bvh] [--steps 45]

Opens the clip (cmu_01_01 by default) in ``eqapp.app.build_window`` and drags, as a mouse
would (one ``setValue`` every 16 ms), three sliders in turn: the equalizer's A on the legs
(the peer: the gain drag the budgets were set for), a texture weight (D1, texture from
cmu_01_14 on the legs and hips, warp auto) and a blend weight (A, the textured clip and the
clip itself read again: a blend needs the same joints, and cmu_01_14 has no fingers), then
the texture's D2 again with the blend after it (each step changes the blend's reference).
For each: slider → result delivered (median, p95) and the longest UI stall (5 ms heartbeat),
as tests/bench/bench_gui.py measures them, with the ratio to the peer measured in this run.
Then dynamic time warping of two 3,000-frame clips on a worker thread while the heartbeat
runs on the UI thread (its time, and the longest stall meanwhile).
"""

from __future__ import annotations

import argparse
import sys
import threading
import time
from pathlib import Path

import numpy as np

_HERE = Path(__file__).resolve()
sys.path.insert(0, str(_HERE.parent))
sys.path.insert(0, str(_HERE.parents[2]))

from bench_gui import Heartbeat, pump, wait  # noqa: E402

DATA = _HERE.parents[1] / "data"
RESULT_BUDGET_MS = 16.0
STALL_BUDGET_MS = 50.0
DTW_BUDGET_S = 1.0


class Timed:
    """The session's runner with each request's own compute time recorded (worker side)."""

    def __init__(self, runner):
        self.runner, self.times = runner, []
        self._submit = runner.submit
        runner.submit = self.submit

    def submit(self, kind, run, **meta):
        def timed():
            t = time.perf_counter()
            value = run()
            self.times.append((kind, (time.perf_counter() - t) * 1e3))
            return value

        return self._submit(kind, timed, **meta)


def drag(app, window, slider, values, QTimer, Qt) -> dict:
    """``slider`` dragged through ``values``; latencies of the results that arrived."""
    session = window.session
    timed = window.session.runner.submit.__self__
    timed.times.clear()
    sent, delivered = [], {}
    session_out = lambda: delivered.setdefault(len(sent) - 1, time.perf_counter())  # noqa: E731
    session.output_changed.connect(session_out)
    beat, mover, done = Heartbeat(QTimer, Qt), QTimer(), []
    mover.setTimerType(Qt.TimerType.PreciseTimer)
    mover.setInterval(16)

    def move() -> None:
        if len(sent) >= len(values):
            mover.stop()
            slider.setSliderDown(False)
            done.append(1)
            return
        sent.append(time.perf_counter())
        slider.setValue(int(values[len(sent) - 1]))

    beat.start()
    slider.setSliderDown(True)
    mover.timeout.connect(move)
    mover.start()
    wait(app, lambda: bool(done), timeout=300)
    wait(app, lambda: not session.busy, timeout=60)
    pump(app, 0.1)
    gaps = beat.stop()
    session.output_changed.disconnect(session_out)
    compute = np.array([delivered[k] - sent[k] for k in delivered if k >= 0]) * 1e3
    own = np.array([ms for kind, ms in timed.times if kind == "apply"])
    return {"compute": compute, "own": own, "stall": float(gaps.max()), "steps": len(sent)}


def sweep(lo: int, hi: int, steps: int) -> np.ndarray:
    up = np.linspace(lo, hi, steps).astype(int)
    return np.r_[up, up[::-1][1:]]


def set_up_texture(app, window, other: Path) -> None:
    from eqapp.core.document import stack
    from eqapp.core.document.operations import Texture

    s = window.session
    source = stack.load_source(s.state, other)
    legs = ("Hips", "LeftUpLeg", "RightUpLeg", "LeftLeg", "RightLeg")
    after = stack.with_operation(
        stack.with_source(s.state, source), Texture.of(source.name, legs, {})
    )
    s.set_state(after)
    wait(app, lambda: not s.busy, timeout=120)


def set_up_blend(app, window, other: Path) -> None:
    """A blend of the edit so far and ``other`` (a clip with the same joints)."""
    from eqapp.core.document import stack
    from eqapp.core.document.operations import BASE, Blend

    s = window.session
    source = stack.load_source(s.state, other)
    state = stack.with_source(s.state, source)
    s.set_state(stack.with_operation(state, Blend.of([BASE, source.name], {})))
    wait(app, lambda: not s.busy, timeout=120)


def drag_texture_again(app, window, steps: int, QTimer, Qt) -> dict:
    """The texture (an earlier operation) made active again and a weight of it dragged: the
    blend after it reads each step's result as its reference."""
    from eqapp.core.document import stack
    from eqapp.core.document.operations import Texture

    s = window.session
    index = next(k for k, op in enumerate(s.state.operations) if isinstance(op, Texture))
    s.set_state(stack.with_active(s.state, index))
    wait(app, lambda: not s.busy, timeout=120)
    pump(app, 0.2)
    slider = window.operations.panels[Texture].sliders["D2"].slider
    return drag(app, window, slider, sweep(0, 1000, steps), QTimer, Qt)


def dtw_bench(app, QTimer, Qt) -> dict:
    from eqapp.core.edit.warp import suggest_warp
    from eqapp.core.motion.bvh import load_bvh

    def frames3000(name: str):
        m = load_bvh(DATA / name)
        reps = int(np.ceil(3000 / m.n_frames))
        return m.with_channels(np.tile(m.channels, (reps, 1))[:3000])

    a = frames3000("cmu_01_01_playground_forward_jumps.bvh")
    b = frames3000("cmu_01_14_playground_climb_jump_down.bvh")
    out: dict = {}

    def run() -> None:
        t = time.perf_counter()
        out["pairs"] = suggest_warp(a, b)
        out["seconds"] = time.perf_counter() - t

    beat = Heartbeat(QTimer, Qt)
    beat.start()
    worker = threading.Thread(target=run)
    worker.start()
    wait(app, lambda: "seconds" in out, timeout=120)
    out["stall"] = float(beat.stop().max())
    worker.join()
    return out


def _row(name: str, run: dict, peer: float | None) -> str:
    comp, own, stall = run["compute"], run["own"], run["stall"]
    med, p95 = np.median(comp), np.percentile(comp, 95)
    ratio = "" if peer is None else f"{np.median(own) / peer:5.2f}x"
    verdict = "ok" if med <= RESULT_BUDGET_MS and stall < STALL_BUDGET_MS else "OVER"
    return (
        f"{name:26s} {med:6.1f} / {p95:6.1f} ms  {np.median(own):6.1f} ms {ratio:>6s}  "
        f"{len(comp):3d}/{run['steps']:3d}  {stall:6.1f} ms  {verdict}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "clip", nargs="?", type=Path, default=DATA / "cmu_01_01_playground_forward_jumps.bvh"
    )
    parser.add_argument(
        "--other", type=Path, default=DATA / "cmu_01_14_playground_climb_jump_down.bvh"
    )
    parser.add_argument("--steps", type=int, default=45, help="setValue steps each way")
    args = parser.parse_args()

    from PySide6.QtCore import QSettings, Qt, QTimer
    from PySide6.QtWidgets import QApplication

    from eqapp.app import build_window
    from eqapp.core.document.operations import Blend, Texture
    from eqapp.qt.band_slider import gain_to_position
    from eqapp.qt.viewport import prepare_application

    prepare_application()
    app = QApplication.instance() or QApplication([sys.argv[0]])
    settings = QSettings("/tmp/eqapp_bench_method.ini", QSettings.Format.IniFormat)
    window = build_window(args.clip, play=False, settings=settings)
    window.resize(1400, 900)
    window.show()
    Timed(window.session.runner)
    wait(app, lambda: window.session.output is not None and not window.session.busy, 60)
    window.joint_tree.select_group("legs")
    window.session.failed.connect(lambda msg: print("failed:", msg, file=sys.stderr))
    pump(app, 0.3)
    eq_slider = window.equalizer.sliders["A"].slider
    peer = drag(
        app,
        window,
        eq_slider,
        sweep(gain_to_position(1.0), gain_to_position(1.8), args.steps),
        QTimer,
        Qt,
    )
    set_up_texture(app, window, args.other)
    tex_slider = window.operations.panels[Texture].sliders["D1"].slider
    texture = drag(app, window, tex_slider, sweep(0, 1000, args.steps), QTimer, Qt)
    set_up_blend(app, window, args.clip)
    blend_slider = window.operations.panels[Blend].sliders["A", 0].slider
    blend = drag(app, window, blend_slider, sweep(1000, 300, args.steps), QTimer, Qt)
    then_blend = drag_texture_again(app, window, args.steps, QTimer, Qt)
    dtw = dtw_bench(app, QTimer, Qt)

    clip = window.session.clip
    print(
        f"clip: {args.clip.name} ({clip.n_frames} frames, {clip.skeleton.n_joints} joints); "
        f"other: {args.other.name}; {args.steps} steps each way, every 16 ms"
    )
    print(
        f"{'drag':26s} {'result median / p95':>20s}  {'compute (vs peer)':>17s}  "
        f"{'shown':>7s}  {'stall':>9s}"
    )
    p = float(np.median(peer["own"]))
    print(_row("equalize A (peer)", peer, None))
    print(_row("texture D1 (legs, auto)", texture, p))
    print(_row("blend A (2 clips)", blend, p))
    print(_row("texture D2, blend after it", then_blend, p))
    verdict = "ok" if dtw["seconds"] < DTW_BUDGET_S and dtw["stall"] < STALL_BUDGET_MS else "OVER"
    print(
        f"DTW 3000 x 3000 frames: {dtw['seconds']:.2f} s on a worker ({len(dtw['pairs'])} pairs), "
        f"longest UI stall meanwhile {dtw['stall']:.1f} ms; budget {DTW_BUDGET_S:g} s  {verdict}"
    )
    print(
        "result: newest setValue -> its output delivered on the UI thread; compute: one "
        "request's own time on the worker; budgets: result <= 16 ms median, stall < 50 ms"
    )
    window.session.mark_saved()
    window.close()
    window.session.runner.shutdown()


if __name__ == "__main__":
    main()
