"""Joint names as the window shows them: without the namespace every joint shares.

A Mixamo clip names each joint ``mixamorig:LeftUpLeg``, a MotionBuilder character
``Character1:Hips``: the shared prefix told nothing and took half the joint tree's width
(a hand's chain was cut at the panel's edge). The full name stays the joint's identity
everywhere else (recipes, presets, saved BVH) and in each item's tooltip.
"""

from __future__ import annotations

from functools import lru_cache

#: Separators a namespace ends with: Maya/MotionBuilder/Mixamo ':' (a '|' DAG path too).
_SEPARATORS = (":", "|")


@lru_cache(maxsize=8)
def shown_names(names: tuple[str, ...]) -> dict[str, str]:
    """{name: the name shown}: the namespace all ``names`` share left out, when leaving it
    out keeps every name whole (not empty) and different from every other; else each as
    it is."""
    prefix = _shared_namespace(names)
    if not prefix:
        return {n: n for n in names}
    short = {n: n[len(prefix) :] for n in names}
    if not all(short.values()) or len(set(short.values())) < len(short):
        return {n: n for n in names}
    return short


def _shared_namespace(names: tuple[str, ...]) -> str:
    """The longest prefix ending at a separator that every name starts with, or ""."""
    if not names:
        return ""
    first = names[0]
    cuts = [i + 1 for i, ch in enumerate(first) if ch in _SEPARATORS]
    for cut in reversed(cuts):
        prefix = first[:cut]
        if all(n.startswith(prefix) for n in names):
            return prefix
    return ""


def shown(clip, name: str) -> str:
    """How ``name`` (a joint of ``clip``, a Motion or None, or a label such as the root
    travel) is shown."""
    names = clip.skeleton.names if clip is not None else ()
    return shown_names(names).get(name, name)
