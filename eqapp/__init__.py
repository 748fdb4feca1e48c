"""eqapp: a motion equalizer for animators.

Open a BVH clip, boost or cut wavelet bands per joint, texture and blend clips band by band,
repair the feet, save BVH. See README.md for the API.
"""

from .core import BVHError, Motion, Skeleton, Units, guess_units, load_bvh, parse_bvh, save_bvh

__version__ = "0.1.0"

__all__ = [
    "BVHError",
    "Motion",
    "Skeleton",
    "Units",
    "guess_units",
    "load_bvh",
    "parse_bvh",
    "save_bvh",
]
