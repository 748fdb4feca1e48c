"""The session's edit in and out of files: recipes the window can edit, and the compact
edit records the autosave keeps of every undo step."""

from __future__ import annotations

import functools
import os
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path

from .operations import BASE, Blend, Source, Texture
from .sources import changed_sources, stamp_dict, stamp_file
from .state import Decomposition, EditState, Equalize, Repair


def recipe_state(session, path: str | Path) -> tuple[EditState, list[str]]:
    """(state, changes): the state a recipe describes (any recipe ``eqapp apply`` runs) and,
    per source that changed on disk since the recipe was saved, one message (the window asks
    before going on)."""
    from .recipe import read_recipe

    recipe, clips = read_recipe(path)
    base = recipe["base"]
    spec = recipe["sources"][base]
    state = with_frames(session.load(Path(spec["path"])), spec.get("frames"))
    motion = state.clip
    names = {n: (BASE if n == base else n) for n in recipe["sources"]}
    ops = tuple(_operation(op, names, motion) for op in recipe["operations"])
    used = {n for op in recipe["operations"] for n in _inputs(op)} - {base}
    specs = {n: spec for n, spec in recipe["sources"].items() if n in used}
    sources = tuple(_recipe_source(n, spec, clips[n]) for n, spec in specs.items())
    state = replace(
        state,
        operations=ops or (Equalize(),),
        sources=sources,
        decomposition=Decomposition.from_dict(recipe.get("decomposition", {})),
        **_rectify_fields(motion, recipe.get("rectify") or {}),
    )
    return state, changed_sources(recipe)


def _recipe_source(name: str, spec: Mapping, motion) -> Source:
    """A recipe's source as the stack holds it, its ``frames`` kept for the next save."""
    path = Path(spec["path"])
    return Source(name, path, motion, stamp_file(path), _frames(spec.get("frames")))


def _frames(frames) -> tuple[int, int] | None:
    return None if frames is None else (int(frames[0]), int(frames[1]))


def with_frames(state: EditState, frames) -> EditState:
    """``state`` (its clip the whole file) with only the file's ``frames`` [first, last]
    of the clip (None: all), as a recipe's ``sources.*.frames`` or a trim keeps them."""
    from .recipe import trimmed

    if frames is None or state.clip is None:
        return state
    frames = _frames(frames)
    return replace(state, clip=trimmed(state.clip, frames), clip_frames=frames)


def _inputs(op: Mapping) -> list[str]:
    return [op["texture"]] if op["op"] == "texture" else list(op.get("clips", []))


def _operation(op: Mapping, names: Mapping[str, str], motion):
    """One validated recipe operation as a stack value; ``names``: recipe source → clip name."""
    enabled = bool(op.get("enabled", True))
    if op["op"] == "texture":
        value = Texture.of(names[op["texture"]], op["joints"], op["weights"], op.get("warp"))
    elif op["op"] == "blend":
        clips = [names[c] for c in op["clips"]]
        value = Blend.of(clips, op["weights"], op.get("warp"))
    else:
        gains = _expand_star(op.get("gains", {}), motion.skeleton.names)
        root = op.get("root_gains")
        if root is None:  # as Equalizer.apply: the root travel follows the root joint
            root = gains.get(motion.skeleton.names[0], {})
        value = Equalize.of(gains, dict(root))
    return replace(value, enabled=enabled)


def _rectify_fields(motion, rectify: Mapping) -> dict:
    contacts = None
    if isinstance(rectify.get("contacts"), list):
        from ..feet.contacts import Contacts

        contacts = Contacts.from_list(motion, rectify["contacts"])
    repair = Repair(rectify.get("mode", "fast"), bool(rectify.get("limits", True)))
    return {"rectify": bool(rectify.get("enabled", False)), "repair": repair, "contacts": contacts}


def _expand_star(gains: dict, names) -> dict:
    star = gains.get("*", {})
    out = {name: dict(star) for name in names} if star else {}
    for joint, bands in gains.items():
        if joint != "*":
            out.setdefault(joint, {}).update(bands)
    return out


def recipe_of(state: EditState, bands: list[str], recipe_path: str | Path | None = None) -> dict:
    """``state`` as a version-1 recipe: source paths relative to ``recipe_path``'s folder,
    with the size and hash each clip had when it was read; mute and solo baked into the
    edited equalize; a disabled operation kept with ``"enabled": false``."""
    if state.clip_path is None:
        raise ValueError("the clip has no file yet; save it as BVH first")
    folder = None if recipe_path is None else Path(recipe_path).resolve().parent
    base = _base_name(state)
    sources = {base: _source_spec(state.clip_path, state.clip_stamp, state.clip_frames, folder)}
    for s in state.sources:
        sources[s.name] = _source_spec(s.path, s.stamp, s.frames, folder)
    names = {BASE: base, **{s.name: s.name for s in state.sources}}
    rectify: dict = {
        "enabled": state.rectify,
        "contacts": "auto",
        "mode": state.repair.mode,
        "limits": state.repair.limits,
    }
    if state.contacts is not None:
        rectify["contacts"] = state.contacts.to_list()
    return {
        "eqapp_recipe": 1,
        "sources": sources,
        "base": base,
        "decomposition": state.decomposition.as_dict(),
        "operations": _recipe_operations(state, bands, names),
        "rectify": rectify,
    }


def _base_name(state: EditState) -> str:
    taken = {s.name for s in state.sources}
    name, k = "clip", 2
    while name in taken:
        name, k = f"clip_{k}", k + 1
    return name


def _source_spec(path, stamp, frames, folder: Path | None) -> dict:
    """A recipe's source: its path, the file's size and hash, the frames the clip keeps."""
    source = Path(path).resolve()
    spec: dict = {"path": str(source if folder is None else _relative(source, folder))}
    if stamp is not None:
        spec.update(stamp_dict(stamp))
    if frames is not None:
        spec["frames"] = list(frames)
    return spec


def _recipe_operations(state: EditState, bands: list[str], names: Mapping[str, str]) -> list:
    out = []
    edited = state.equalize_index()
    for index, op in enumerate(state.operations):
        if not isinstance(op, Equalize):
            out.append(op.recipe(names))
            continue
        if index == edited:
            gains, root = baked_gains(state, bands)
        else:
            gains, root = op.gains_dict(), op.root_dict()
        entry = {"op": "equalize", "gains": gains, "root_gains": root}
        out.append(entry if op.enabled else {**entry, "enabled": False})
    return out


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
        "repair": {"mode": state.repair.mode, "limits": state.repair.limits},
        "contacts": None if state.contacts is None else state.contacts.to_list(),
        "operations": [_record_operation(op) for op in state.operations],
        "sources": {s.name: str(s.path) for s in state.sources},
        "source_frames": {s.name: list(s.frames) for s in state.sources if s.frames},
        "active": state.active,
        "frames": None if state.clip_frames is None else list(state.clip_frames),
    }


def _record_operation(op) -> dict:
    if isinstance(op, Equalize):
        entry = {"op": "equalize", "gains": op.gains_dict(), "root_gains": op.root_dict()}
        return entry if op.enabled else {**entry, "enabled": False}
    return op.recipe(_Same())


class _Same(dict):
    """A name map that maps every name to itself."""

    def __missing__(self, key):
        return key


def state_from_record(base: EditState, record: Mapping) -> EditState:
    """``base`` (the clip as loaded) with an :func:`edit_record` laid over it.
    Raises ValueError/KeyError/TypeError on a record that is not one."""
    base = with_frames(base, record.get("frames"))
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
        repair=Repair(**record.get("repair", {})),
        contacts=contacts,
    )
    if "operations" not in record:  # a record from before the operation stack
        return state.with_equalize(Equalize.of(record["gains"], record["root_gains"]))
    trims = dict(record.get("source_frames", {}))  # none in records before source trims
    sources = tuple(
        _recorded_source(n, str(p), _frames(trims.get(n))) for n, p in record["sources"].items()
    )
    ops = tuple(_operation(op, _Same(), base.clip) for op in record["operations"])
    return replace(state, operations=ops, sources=sources, active=int(record["active"]))


@functools.lru_cache(maxsize=8)
def _recorded_source(name: str, path: str, frames: tuple[int, int] | None) -> Source:
    """One Source per file for all the records of an autosave (their states then share it,
    as the undo steps did); ``frames``: the file's frames it keeps, None for all."""
    from ..motion.bvh import load_bvh
    from .recipe import trimmed

    motion = trimmed(load_bvh(path), frames)
    return Source(name, Path(path), motion, stamp_file(path), frames)
