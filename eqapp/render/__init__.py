"""eqapp.render: moderngl drawing of skeletons, ground and contacts; knows no window.

Depends on numpy, moderngl and eqapp.core only (never Qt).
"""

from eqapp.render.camera import PITCH_LIMIT, OrbitCamera
from eqapp.render.offscreen import get_context, headless, render_image
from eqapp.render.png import encode_png, write_png
from eqapp.render.scene import SkeletonScene, SkeletonStyle, bone_instances

__all__ = [
    "PITCH_LIMIT",
    "OrbitCamera",
    "SkeletonScene",
    "SkeletonStyle",
    "bone_instances",
    "encode_png",
    "get_context",
    "headless",
    "render_image",
    "write_png",
]
