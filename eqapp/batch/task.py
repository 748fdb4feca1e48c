"""What runs on a Dask worker: one clip's bytes in, the edited clip's bytes and metrics out.

Workers share no disk with the client. The recipe and its other sources (texture and blend
clips) reach every worker once, inside a worker plugin that parses them on arrival (and
again on any worker that joins or restarts later); each task then carries only its clip.
"""

from __future__ import annotations

import time

from distributed import WorkerPlugin, get_worker

from ..core.threads import limit_process_threads


class RecipePlugin(WorkerPlugin):
    """The validated recipe and its non-base sources as bytes; ``motions`` once set up.
    ``base``: the recipe's own base clip as bytes, whose joint names the recipe uses (carried
    to each clip's rig by role, :mod:`eqapp.core.document.carry`)."""

    def __init__(self, name: str, recipe: dict, sources: dict[str, bytes], base: bytes = b""):
        self.name = name
        self.recipe = recipe
        self.sources = sources
        self.base = base
        self.motions: dict = {}
        self.named_for = None

    def setup(self, worker=None) -> None:
        limit_process_threads()
        # Import the edit and feet code now, so no clip's time includes it.
        from ..core.document import recipe  # noqa: F401
        from ..core.edit import blend, equalizer, texture  # noqa: F401
        from ..core.feet import metrics, rectify  # noqa: F401
        from ..core.motion.bvh import parse_bvh

        self.motions = {n: parse_bvh(data, n) for n, data in self.sources.items()}
        self.named_for = parse_bvh(self.base, self.recipe["base"]) if self.base else None


def run_clip(plugin_name: str, rel: str, data: bytes) -> dict:
    """Edit one clip on this worker. Never raises for a bad clip: returns
    {"status": "ok", "output": bytes, "before", "after", "frames", "notes", "seconds"} or
    {"status": "failed", "error": one line, "seconds"}."""
    start = time.perf_counter()
    plugin = get_worker().plugins[plugin_name]
    try:
        result = edit_clip(plugin.recipe, plugin.motions, rel, data, plugin.named_for)
    except Exception as exc:  # one bad clip is a line in the report, never a stopped batch
        result = {"status": "failed", "error": one_line(exc)}
    result["seconds"] = time.perf_counter() - start
    return result


def edit_clip(recipe: dict, sources: dict, rel: str, data: bytes, named_for=None) -> dict:
    """The recipe run with ``data`` (BVH bytes) as its base clip; sources by name;
    ``named_for`` the clip whose joint names the recipe uses (None: the clip's own)."""
    from ..core.document.carry import for_clip
    from ..core.document.recipe import run_recipe
    from ..core.motion.bvh import format_bvh, parse_bvh
    from ..core.motion.info import clip_warnings

    clip = parse_bvh(data, rel)
    if named_for is not None and not _same_clip(named_for, clip):
        recipe = for_clip(recipe, named_for, clip)
    out = run_recipe(recipe, sources={**sources, recipe["base"]: clip})
    before, after = clip_metrics(clip, out)
    return {
        "status": "ok",
        "output": format_bvh(out).encode("utf-8"),
        "frames": out.n_frames,
        "before": before,
        "after": after,
        "notes": clip_warnings(clip),
    }


def _same_clip(named_for, clip) -> bool:
    """The library holds the recipe's own clip (the same skeleton and channels): the recipe
    runs on it as made, its frames and hand-set contacts included."""
    import numpy as np

    same_rig = named_for.skeleton.names == clip.skeleton.names
    return same_rig and np.array_equal(named_for.channels, clip.channels)


def clip_metrics(clip, out) -> tuple[dict, dict]:
    """foot_metrics of the input ``clip`` and of the edited ``out``, both labelled by the
    clip's contacts (detected once); ``after`` adds ``pelvis_drop_cm`` (the mean root height
    change from the clip). ({}, {}) for a clip without legs."""
    from ..core.feet.contacts import detect_contacts
    from ..core.feet.metrics import foot_metrics
    from ..core.motion.roles import FeetError, find_feet
    from ..core.motion.units import guess_units

    try:
        feet = find_feet(clip)
    except FeetError:
        return {}, {}
    contacts = detect_contacts(clip, feet, guess_units(clip))
    before = foot_metrics(clip, contacts=contacts, feet=feet)
    if out.n_frames != clip.n_frames:  # a warped blend: the clip's frames cannot label it
        return before, foot_metrics(out, feet=find_feet(out))
    after = foot_metrics(out, reference=clip, contacts=contacts, feet=feet)
    after["pelvis_drop_cm"] = after["root_height_change_cm"]
    return before, after


def one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    if isinstance(exc, ValueError) and text:
        return text  # BVHError and RecipeError messages name the file, line and key
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__
