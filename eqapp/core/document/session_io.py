"""Recipes into the window's session: which recipes the window can edit, and how."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from ..motion.bvh import load_bvh
from .session import EditState, Session, freeze_gains


def state_from_recipe(session: Session, path: str | Path) -> EditState:
    """The edit state a recipe describes; raises ValueError naming what the window can't edit."""
    from .recipe import load_recipe

    recipe = load_recipe(path)
    ops = recipe.get("operations", [])
    others = [op["op"] for op in ops if op["op"] != "equalize"]
    if others:
        raise ValueError(
            f"{path}: the window edits equalize recipes; this one also has "
            f"{', '.join(sorted(set(others)))} — run it with `eqapp apply`"
        )
    if len(ops) > 1:
        raise ValueError(
            f"{path}: the window edits one equalize operation; this recipe has {len(ops)}"
        )
    source = Path(recipe["sources"][recipe["base"]]["path"])
    motion = load_bvh(source)
    state = session.with_clip(motion, source)
    gains, root = {}, {}
    if ops:
        gains = _expand_star(ops[0].get("gains", {}), motion.skeleton.names)
        root = dict(ops[0].get("root_gains") or {})
    decomposition = {**dict(state.decomposition), **recipe.get("decomposition", {})}
    rectify = recipe.get("rectify") or {}
    contacts = None
    if isinstance(rectify.get("contacts"), list):
        from ..feet.contacts import Contacts

        contacts = Contacts.from_list(motion, rectify["contacts"])
    return replace(
        state,
        gains=freeze_gains(gains),
        root_gains=tuple(sorted(root.items())),
        decomposition=tuple(decomposition.items()),
        rectify=bool(rectify.get("enabled", False)),
        contacts=contacts,
    )


def _expand_star(gains: dict, names) -> dict:
    star = gains.get("*", {})
    out = {name: dict(star) for name in names} if star else {}
    for joint, bands in gains.items():
        if joint != "*":
            out.setdefault(joint, {}).update(bands)
    return out
