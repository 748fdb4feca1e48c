"""Renderer frame rate: two 31-joint skeletons at 1280x720, the pose updated every frame.

Run by hand (pytest does not collect bench_*.py):
    python tests/bench/bench_render.py [--frames N] [--size 1280x720] [--samples 4]

Prints frames per second for
  * draw:  SkeletonScene.render into a multisampled offscreen framebuffer, then glFinish
           (what the viewport does per frame, without the swap);
  * image: render_image, i.e. draw + resolve + read the pixels back (the `eqapp render` path).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from eqapp.render import OrbitCamera, SkeletonScene, SkeletonStyle, headless, render_image

# A CMU-like 31-joint hierarchy: (parent, offset in cm).
_JOINTS = [
    (-1, (0, 95, 0)),  # 0 hips
    (0, (0, 0, 0)), (1, (9, -5, 0)), (2, (0, -42, 0)), (3, (0, -42, 0)), (4, (0, -6, 12)),
    (5, (0, 0, 5)),  # 1-6 left leg
    (0, (0, 0, 0)), (7, (-9, -5, 0)), (8, (0, -42, 0)), (9, (0, -42, 0)), (10, (0, -6, 12)),
    (11, (0, 0, 5)),  # 7-12 right leg
    (0, (0, 10, 0)), (13, (0, 12, 0)), (14, (0, 12, 0)), (15, (0, 8, 0)), (16, (0, 8, 0)),
    (17, (0, 10, 2)),  # 13-18 spine, neck, head
    (15, (5, 8, 0)), (19, (14, 0, 0)), (20, (28, 0, 0)), (21, (25, 0, 0)), (22, (4, 0, 0)),
    (23, (5, 0, 0)), (22, (3, 0, 4)),  # 19-25 left arm
    (15, (-5, 8, 0)), (26, (-14, 0, 0)), (27, (-28, 0, 0)), (28, (-25, 0, 0)),
    (29, (-4, 0, 0)),  # 26-30 right arm
]  # fmt: skip
PARENTS = np.array([p for p, _ in _JOINTS])
OFFSETS = np.array([o for _, o in _JOINTS], dtype=np.float64)


def pose(t: float, shift: float) -> np.ndarray:
    """Joint positions (31, 3) at time t: offsets wobbled, accumulated down the tree."""
    phase = np.arange(len(PARENTS)) * 0.7
    local = (
        OFFSETS
        + 3.0 * np.c_[np.sin(t * 6 + phase), np.cos(t * 5 + phase), np.sin(t * 4 + 0 * phase)]
    )
    out = np.zeros_like(local)
    for j, p in enumerate(PARENTS):
        out[j] = local[j] if p < 0 else out[p] + local[j]
    return out + np.array([shift, 0.0, 0.0])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--size", default="1280x720")
    ap.add_argument("--samples", type=int, default=4)
    args = ap.parse_args()
    with headless() as ctx:
        run(ctx, args)


def run(ctx, args: argparse.Namespace) -> None:
    w, h = (int(v) for v in args.size.lower().split("x"))
    print(f"GL: {ctx.info['GL_RENDERER']}  {w}x{h}  samples={args.samples}")
    styles = (SkeletonStyle(), SkeletonStyle.ghost())
    camera = OrbitCamera()
    camera.frame(np.vstack([pose(0, -40), pose(0, 40)]), aspect=w / h)

    def skeletons(i: int):
        t = i / 60.0
        return [(pose(t, -40.0), PARENTS, styles[0]), (pose(t, 40.0), PARENTS, styles[1])]

    samples = min(args.samples, ctx.max_samples)
    fbo = ctx.framebuffer(
        color_attachments=[ctx.renderbuffer((w, h), 4, samples=samples)],
        depth_attachment=ctx.depth_renderbuffer((w, h), samples=samples),
    )
    scene = SkeletonScene(ctx)
    for i in range(10):  # warm up: shader compilation, buffer allocation
        scene.render(fbo, (w, h), camera, skeletons(i))
    ctx.finish()
    start = time.perf_counter()
    for i in range(args.frames):
        scene.render(fbo, (w, h), camera, skeletons(i))
        ctx.finish()
    draw_fps = args.frames / (time.perf_counter() - start)

    n_image = max(args.frames // 3, 10)
    render_image(skeletons(0), size=(w, h), camera=camera, samples=args.samples)
    start = time.perf_counter()
    for i in range(n_image):
        render_image(skeletons(i), size=(w, h), camera=camera, samples=args.samples)
    image_fps = n_image / (time.perf_counter() - start)

    start = time.perf_counter()
    for i in range(args.frames):
        skeletons(i)
    pose_ms = 1e3 * (time.perf_counter() - start) / args.frames
    print(f"draw (render + finish):          {draw_fps:8.1f} fps")
    print(f"image (render + resolve + read): {image_fps:8.1f} fps")
    print(f"(of which the bench's own pose synthesis: {pose_ms:.3f} ms/frame)")
    ctx.detect_framebuffer(0).use()
    scene.release()
    fbo.release()


if __name__ == "__main__":
    main()
