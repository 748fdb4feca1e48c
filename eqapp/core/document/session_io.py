"""The session's edit in and out of files: recipes the window can edit, and the compact
edit records the autosave keeps of every undo step."""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path

from .sources import changed_sources, stamp_dict
from .state import Decomposition, EditState, Equalize


def state_from_recipe(session, path: str | Path) -> EditState:
    """The edit state a recipe describes; raises ValueError naming what the window can't edit."""
    return recipe_state(session, path)[0]


def recipe_state(session, path: str | Path) -> tuple[EditState, list[str]]:
    """(state, changes): the state a recipe describes and, per source that changed on disk
    since the recipe was saved, one message (the window asks before going on)."""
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
    state = session.load(source)
    motion = state.clip
    gains, root = {}, {}
    if ops:
        gains = _expand_star(ops[0].get("gains", {}), motion.skeleton.names)
        root = dict(ops[0].get("root_gains") or {})
    state = replace(
        state.with_equalize(Equalize.of(gains, root)),
        decomposition=Decomposition.from_dict(recipe.get("decomposition", {})),
        **_rectify_fields(motion, recipe.get("rectify") or {}),
    )
    return state, changed_sources(recipe)


def _rectify_fields(motion, rectify: Mapping) -> dict:
    contacts = None
    if isinstance(rectify.get("contacts"), list):
        from ..feet.contacts import Contacts

        contacts = Contacts.from_list(motion, rectify["contacts"])
    return {"rectify": bool(rectify.get("enabled", False)), "contacts": contacts}


def _expand_star(gains: dict, names) -> dict:
    star = gains.get("*", {})
    out = {name: dict(star) for name in names} if star else {}
    for joint, bands in gains.items():
        if joint != "*":
            out.setdefault(joint, {}).update(bands)
    return out


def recipe_of(state: EditState, bands: list[str], recipe_path: str | Path | None = None) -> dict:
    """``state`` as a version-1 recipe: source paths relative to ``recipe_path``'s folder,
    with the size and hash the clip had when it was read; mute and solo baked in."""
    if state.clip_path is None:
        raise ValueError("the clip has no file yet; save it as BVH first")
    source = Path(state.clip_path).resolve()
    if recipe_path is not None:
        source = _relative(source, Path(recipe_path).resolve().parent)
    spec: dict = {"path": str(source)}
    if state.clip_stamp is not None:
        spec.update(stamp_dict(state.clip_stamp))
    gains, root = baked_gains(state, bands)
    rectify: dict = {"enabled": state.rectify, "contacts": "auto", "mode": "fast"}
    if state.contacts is not None:
        rectify["contacts"] = state.contacts.to_list()
    return {
        "eqapp_recipe": 1,
        "sources": {"clip": spec},
        "base": "clip",
        "decomposition": state.decomposition.as_dict(),
        "operations": [{"op": "equalize", "gains": gains, "root_gains": root}],
        "rectify": rectify,
    }


def baked_gains(state: EditState, bands: list[str]) -> tuple[dict, dict]:
    """Gains as the recipe stores them, mute and solo applied (what you see is saved).
    ``bands``: the decomposition's (a recipe names only bands it has), or [] if unknown."""
    gains = state.equalize.gains_dict()
    root = state.equalize.root_dict()
    if bands:
        keep = set(bands)
        gains = {j: {b: g for b, g in r.items() if b in keep} for j, r in gains.items()}
        gains = {j: r for j, r in gains.items() if r}
        root = {b: g for b, g in root.items() if b in keep}
    bands = bands or sorted({b for g in gains.values() for b in g} | set(root))
    silent = [b for b in bands if not state.band_audible(b)]
    if silent:
        gains.setdefault("*", {})
        for b in silent:
            root[b] = 0.0
            for joint_gains in gains.values():
                joint_gains[b] = 0.0
    return gains, root


def _relative(path: Path, folder: Path) -> Path:
    try:
        return path.relative_to(folder)
    except ValueError:
        try:
            return Path(os.path.relpath(path, folder))
        except ValueError:  # another drive on Windows
            return path


# -- edit records: one undo step of the autosave, without the clip ---------------------------


def edit_record(state: EditState) -> dict:
    """The JSON-able part of ``state`` an undo step changes (not baked: mute stays mute)."""
    eq = state.equalize
    return {
        "decomposition": state.decomposition.as_dict(),
        "gains": eq.gains_dict(),
        "root_gains": eq.root_dict(),
        "muted": sorted(state.muted),
        "soloed": sorted(state.soloed),
        "rectify": state.rectify,
        "contacts": None if state.contacts is None else state.contacts.to_list(),
    }


def state_from_record(base: EditState, record: Mapping) -> EditState:
    """``base`` (the clip as loaded) with an :func:`edit_record` laid over it.
    Raises ValueError/KeyError/TypeError on a record that is not one."""
    contacts = record.get("contacts")
    if contacts is not None:
        from ..feet.contacts import Contacts

        contacts = Contacts.from_list(base.clip, contacts)
    state = replace(
        base,
        decomposition=Decomposition.from_dict(record["decomposition"]),
        muted=frozenset(record["muted"]),
        soloed=frozenset(record["soloed"]),
        rectify=bool(record["rectify"]),
        contacts=contacts,
    )
    return state.with_equalize(Equalize.of(record["gains"], record["root_gains"]))
