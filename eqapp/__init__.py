"""eqapp: a motion equalizer for animators.

Open a BVH clip, boost or cut wavelet bands per joint, texture and blend clips band by band,
repair the feet, save BVH. See README.md for the API.
"""

from importlib import import_module

from .core import BVHError, Motion, Skeleton, Units, guess_units, load_bvh, parse_bvh, save_bvh

__version__ = "0.1.0"

# The rest of the public API is imported on first use, so `import eqapp` stays fast and the
# command line starts quickly.
_LAZY = {
    "Equalizer": "eqapp.core.edit.equalizer",
    "joint_groups": "eqapp.core.motion.roles",
    "mirror_joint": "eqapp.core.motion.roles",
    "suggest_warp": "eqapp.core.edit.warp",
    "time_warp": "eqapp.core.edit.warp",
    "texture": "eqapp.core.edit.texture",
    "blend": "eqapp.core.edit.blend",
    "run_recipe": "eqapp.core.document.recipe",
    "load_recipe": "eqapp.core.document.recipe",
    "RecipeError": "eqapp.core.document.recipe",
    "detect_contacts": "eqapp.core.feet.contacts",
    "Contacts": "eqapp.core.feet.contacts",
    "rectify": "eqapp.core.feet.rectify",
    "foot_metrics": "eqapp.core.feet.metrics",
    "batch": "eqapp.batch",
}

__all__ = [
    "BVHError",
    "Motion",
    "Skeleton",
    "Units",
    "guess_units",
    "load_bvh",
    "parse_bvh",
    "save_bvh",
    *_LAZY,
]


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'eqapp' has no attribute {name!r}")
    value = getattr(import_module(module), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(__all__)
