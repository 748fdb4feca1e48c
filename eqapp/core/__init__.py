"""eqapp's numerical core: numpy, scipy and PyWavelets only, no Qt and no OpenGL."""

from .motion.bvh import BVHError, load_bvh, parse_bvh, save_bvh
from .motion.motion import Motion, forward_kinematics, motion_from_local
from .motion.skeleton import EndSite, Skeleton
from .motion.units import Units, guess_units

__all__ = [
    "BVHError",
    "EndSite",
    "Motion",
    "Skeleton",
    "Units",
    "forward_kinematics",
    "guess_units",
    "load_bvh",
    "motion_from_local",
    "parse_bvh",
    "save_bvh",
]
