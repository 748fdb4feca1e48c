"""Renderer cost per frame in CPU instructions on llvmpipe, whole and part by part.

Run by hand (needs valgrind; not collected by pytest; a few minutes):

    python tests/bench/bench_render_instructions.py [--size 1280x720] [--frames 10]

The frame of bench_render.py (two 31-joint skeletons, no multisampling) is drawn with
LP_NUM_THREADS=0, so llvmpipe rasterises on the calling thread and callgrind's count is
the same on every run; with worker threads it varies with their scheduling. Each part's
cost is the frame's count minus the count with that part not drawn. See _callgrind.py.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve()
sys.path.insert(0, str(HERE.parent))

import _callgrind  # noqa: E402

CHILD = """
import sys
sys.path.insert(0, {bench!r})
import numpy as np
import bench_render as br
import eqapp.render.scene as scene_module
from eqapp.render import OrbitCamera, SkeletonScene, SkeletonStyle, headless

w, h, skip, n = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3], int(sys.argv[4])
if skip != "-":
    setattr(scene_module.SkeletonScene, "_draw_" + skip, lambda *args, **kwargs: None)
ctx = headless().__enter__()  # current for the whole child process
styles = (SkeletonStyle(), SkeletonStyle.ghost())
camera = OrbitCamera()
camera.frame(np.vstack([br.pose(0, -40), br.pose(0, 40)]), aspect=w / h)
fbo = ctx.framebuffer(
    color_attachments=[ctx.renderbuffer((w, h), 4)],
    depth_attachment=ctx.depth_renderbuffer((w, h)),
)
scene = SkeletonScene(ctx)
for i in range(1 + n):
    t = i / 60.0
    skeletons = [(br.pose(t, x), br.PARENTS, style) for x, style in zip((-40.0, 40.0), styles)]
    scene.render(fbo, (w, h), camera, skeletons)
    ctx.finish()
"""

PARTS = ("ground", "sky", "skeletons")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="1280x720")
    parser.add_argument("--frames", type=int, default=10, help="frames counted per process")
    args = parser.parse_args(argv)
    if not _callgrind.available():
        print("valgrind is not installed (apt-get install valgrind)", file=sys.stderr)
        return 1
    w, h = args.size.lower().split("x")
    env = {"LP_NUM_THREADS": "0"}
    with tempfile.TemporaryDirectory() as tmp:
        script = Path(tmp) / "child.py"
        script.write_text(CHILD.format(bench=str(HERE.parent)))

        def count(skip: str) -> float:
            per_frame = _callgrind.per_call(script, [w, h, skip], args.frames, env)
            if per_frame is None:
                raise SystemExit(f"the render child failed (skipping {skip!r})")
            return per_frame

        whole = count("-")
        print(f"frame {w}x{h}: {whole / 1e6:.1f} M instructions")
        for part in PARTS:
            cost = whole - count(part)
            print(f"  {part:10s} {cost / 1e6:6.1f} M ({cost / whole:.0%})", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
