"""Edit recipes (version 1): one JSON object that replays an edit headless or in the window.

A recipe names source clips (paths relative to the recipe file), a base clip, the decomposition,
a list of operations applied in order to the base — "equalize", "texture", "blend" — and
optional rectification. Validation names the key path of every problem
(``operations[0].gains.LeftUpLeg.Z: unknown band 'Z'; bands are A, D4..D1``): unknown keys,
joints and bands, weights outside [−0.5, 1.5], blend weights not summing to 1, non-monotone
warps, missing files. Nothing is silently defaulted.

In a "blend", a clip named like the base stands for the motion as edited so far.

A source may keep only some of its file's frames: ``"frames": [first, last]`` (inclusive,
counted from 0 in the file), as the window's Trim records a dropped calibration T-pose.
"""

from __future__ import annotations

import copy
import json
import math
import os
from collections.abc import Mapping
from pathlib import Path

import pywt

from ..edit.bands import MODES, TRANSFORMS, band_names, check_wavelet, default_levels, format_bands
from ..edit.retarget import lacking
from ..edit.signals import ROTATION_MODES
from ..motion.atomic import NotARegularFile, read_regular_file
from ..motion.bvh import load_bvh
from ..motion.motion import Motion
from . import sources as _stamps
from .state import RECIPE_GAIN_LIMIT as GAIN_LIMIT

VERSION = 1
WEIGHT_RANGE = (-0.5, 1.5)
_TOP_KEYS = {"eqapp_recipe", "sources", "base", "decomposition", "operations", "rectify"}
_DECOMPOSITION = {
    "wavelet": "db4",
    "transform": "swt",
    "levels": None,
    "rotations": "rotvec",
    "mode": "antireflect",
}
_OPS = {
    "equalize": ({"op"}, {"gains", "root_gains", "enabled"}),
    "texture": ({"op", "texture", "joints", "weights"}, {"warp", "enabled"}),
    "blend": ({"op", "clips", "weights"}, {"warp", "enabled"}),
}
_RECTIFY_KEYS = {"enabled", "contacts", "mode", "limits"}
#: Recipes are small; refuse larger files before reading them.
MAX_RECIPE_BYTES = 16 * 1024**2
#: The boundary padding of a decomposition, (filter length − 1) · 2^levels samples per side,
#: is its work; beyond this it runs for minutes (db38 at 12 levels pads 307,200 samples).
MAX_PADDING = 1 << 16


class RecipeError(ValueError):
    """A recipe that cannot run; the message starts with the key path of the problem, after
    the recipe file's name when it came from a file."""

    def __init__(self, key: str, message: str, file: str = ""):
        self.key, self.message, self.file = key, message, file
        where = ": ".join(part for part in (file, key) if part)
        super().__init__(f"{where}: {message}" if where else message)

    def in_file(self, path) -> RecipeError:
        """This error as read from the recipe at ``path`` (errors that name no key already
        name the file)."""
        if self.file or not self.key:
            return self
        return RecipeError(self.key, self.message, _shown(path))

    def __reduce__(self):  # a batch worker's error crosses to the client pickled
        return RecipeError, (self.key, self.message, self.file)


def load_recipe(path_or_dict, base_dir: str | os.PathLike | None = None) -> dict:
    """The recipe at ``path`` (or a dict, as for run_recipe), validated, with source paths
    made absolute."""
    recipe, _ = _load(path_or_dict, base_dir)
    return recipe


def read_recipe(path: str | os.PathLike) -> tuple[dict, dict[str, Motion]]:
    """(recipe, clips): the validated recipe at ``path`` and its source clips by name."""
    return _load(path, None)


def run_recipe(
    path_or_dict,
    base_dir: str | os.PathLike | None = None,
    *,
    sources: Mapping[str, Motion] | None = None,
) -> Motion:
    """Run a recipe (a path, or a dict whose paths are relative to ``base_dir``, default the
    current folder) and return the edited Motion.

    ``sources`` gives preloaded motions by source name; those sources are not read from
    their paths (the batch runs a recipe on each clip of a library without a shared disk).
    """
    recipe, clips = _load(path_or_dict, base_dir, sources)
    for name, spec in recipe["sources"].items():
        if sources is None or name not in sources:
            _stamps.warn_if_changed(spec["path"], spec)
    try:
        return _run(recipe, clips)
    except RecipeError as exc:
        raise (exc if isinstance(path_or_dict, Mapping) else exc.in_file(path_or_dict)) from None


# -- loading and validation -----------------------------------------------------------------


def _load(path_or_dict, base_dir, preloaded=None) -> tuple[dict, dict[str, Motion]]:
    if isinstance(path_or_dict, Mapping):
        try:
            raw = copy.deepcopy(dict(path_or_dict))
        except RecursionError:
            raise RecipeError("", "the recipe is nested too deeply") from None
        base = Path(base_dir) if base_dir is not None else Path.cwd()
    else:
        path = Path(path_or_dict)
        raw = _parse_json(_read_text(path), path)
        base = Path(base_dir) if base_dir is not None else path.resolve().parent
        try:
            return _validate(raw, base, preloaded or {})
        except RecipeError as exc:
            raise exc.in_file(path) from None
    return _validate(raw, base, preloaded or {})


def _read_text(path: Path) -> str:
    try:
        return read_regular_file(path, MAX_RECIPE_BYTES).decode("utf-8")
    except NotARegularFile as exc:
        raise RecipeError("", f"{_shown(path)}: {exc}") from None
    except UnicodeDecodeError as exc:
        raise RecipeError("", f"{_shown(path)}: not UTF-8 text (byte {exc.start})") from None
    except (OSError, ValueError) as exc:  # ValueError: a NUL in the name
        reason = getattr(exc, "strerror", None) or exc
        raise RecipeError("", f"cannot read recipe {_shown(path)}: {reason}") from None


def _parse_json(text: str, path: Path):
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise RecipeError(
            "", f"{_shown(path)}:{exc.lineno}:{exc.colno}: not valid JSON: {exc.msg}"
        ) from None
    except RecursionError:
        raise RecipeError("", f"{_shown(path)}: JSON nested too deeply to be a recipe") from None
    except ValueError as exc:  # e.g. an integer of more than 4,300 digits
        raise RecipeError("", f"{_shown(path)}: not a readable JSON recipe: {exc}") from None


def _shown(path, limit: int = 200) -> str:
    """A path as the user wrote it, cut short if absurdly long (the message stays a line)."""
    text = str(path)
    return text if len(text) <= limit else text[: limit // 2] + "…" + text[-limit // 2 :]


def source_paths(path: str | os.PathLike) -> list[Path]:
    """The resolved paths a recipe file names under "sources", best effort (no validation:
    what cannot be read is left for :func:`run_recipe` to report). For the CLI's check that it
    never writes over its inputs."""
    path = Path(path)
    try:
        raw = _parse_json(_read_text(path), path)
    except RecipeError:
        return []
    sources = raw.get("sources") if isinstance(raw, dict) else None
    if not isinstance(sources, dict):
        return []
    paths = []
    for spec in sources.values():
        if isinstance(spec, dict) and isinstance(spec.get("path"), str):
            try:
                paths.append((path.resolve().parent / spec["path"]).resolve())
            except (OSError, ValueError):
                continue
    return paths


def _validate(raw, base_dir: Path, preloaded: Mapping) -> tuple[dict, dict[str, Motion]]:
    if not isinstance(raw, dict):
        raise RecipeError("", "a recipe is a JSON object")
    _keys(raw, "", _TOP_KEYS, {"eqapp_recipe", "sources", "base"})
    if raw["eqapp_recipe"] != VERSION or isinstance(raw["eqapp_recipe"], bool):
        raise RecipeError(
            "eqapp_recipe",
            f"unsupported version {raw['eqapp_recipe']!r}; this build reads version {VERSION}",
        )
    clips = _sources(raw["sources"], base_dir, preloaded)
    out: dict = {
        "eqapp_recipe": VERSION,
        "sources": {n: {**raw["sources"][n], "path": str(c.source)} for n, c in clips.items()},
    }
    base = raw["base"]
    if not isinstance(base, str) or base not in clips:
        raise RecipeError("base", f"unknown source {base!r}; sources are {', '.join(clips)}")
    out["base"] = base
    out["decomposition"] = _decomposition(raw.get("decomposition", {}))
    levels = _check_work(out["decomposition"], clips, base)
    bands = band_names(levels)
    ops = raw.get("operations", [])
    if not isinstance(ops, list):
        raise RecipeError("operations", "must be a list of operations")
    out["operations"] = [
        _operation(op, f"operations[{i}]", clips, base, bands) for i, op in enumerate(ops)
    ]
    out["rectify"] = _rectify(raw.get("rectify", {"enabled": False}), clips[base].n_frames)
    return out, clips


def _check_work(deco: dict, clips: dict[str, Motion], base: str) -> int:
    """The levels the recipe decomposes into, refused when the clips are too short for them
    (pywt's maximum level) or the padding would take minutes."""
    wavelet = check_wavelet(deco["wavelet"])
    levels = deco["levels"]
    if levels is not None:
        shortest = min(clips.values(), key=lambda c: c.n_frames)
        most = pywt.dwt_max_level(shortest.n_frames, wavelet.dec_len)
        if levels > most:
            raise RecipeError(
                "decomposition.levels",
                f"{levels} levels need a longer clip: {wavelet.name} allows at most {most} on "
                f"{shortest.n_frames} frames (pywt.dwt_max_level)",
            )
    else:
        levels = default_levels(clips[base].fps)
    if (wavelet.dec_len - 1) * 2**levels > MAX_PADDING:
        raise RecipeError(
            "decomposition",
            f"{wavelet.name} ({wavelet.dec_len} taps) at {levels} levels is too much work; "
            f"use a shorter wavelet or fewer levels",
        )
    return levels


def _keys(obj, where: str, allowed: set[str], required: set[str]) -> None:
    if not isinstance(obj, dict):
        raise RecipeError(where, "must be a JSON object")
    for key in obj:
        if key not in allowed:
            known = ", ".join(sorted(allowed))
            raise RecipeError(_join(where, key), f"unknown key {key!r}; expected one of {known}")
    for key in sorted(required - set(obj)):
        raise RecipeError(_join(where, key), "missing")


def _join(where: str, key) -> str:
    if isinstance(key, int):
        return f"{where}[{key}]"
    return f"{where}.{key}" if where else str(key)


def _sources(sources, base_dir: Path, preloaded: Mapping) -> dict[str, Motion]:
    if not isinstance(sources, dict) or not sources:
        raise RecipeError("sources", 'must map names to {"path": ...}')
    clips = {}
    for name, spec in sources.items():
        where = f"sources.{name}"
        _keys(spec, where, {"path", "frames", *_stamps.STAMP_KEYS}, {"path"})
        try:
            _stamps.check_stamp_keys(spec, where)
        except ValueError as exc:
            raise RecipeError("", str(exc)) from None
        if not isinstance(spec["path"], str):
            raise RecipeError(f"{where}.path", "must be a string")
        clips[name] = _framed(_source_clip(name, spec, where, base_dir, preloaded), spec, where)
    return clips


def _source_clip(name, spec, where: str, base_dir: Path, preloaded: Mapping) -> Motion:
    """The file's whole clip (or the preloaded one)."""
    if name in preloaded:
        return preloaded[name]
    try:
        path = (base_dir / spec["path"]).resolve()
        exists = path.exists()
    except (OSError, ValueError) as exc:  # a name too long, a NUL in it
        reason = getattr(exc, "strerror", None) or exc
        shown = _shown(spec["path"])
        raise RecipeError(f"{where}.path", f"cannot use {shown}: {reason}") from None
    if not exists:
        raise RecipeError(f"{where}.path", f"no such file: {_shown(path)}")
    try:
        return load_bvh(path)
    except ValueError as exc:
        raise RecipeError(f"{where}.path", str(exc)) from None


def _framed(clip: Motion, spec: Mapping, where: str) -> Motion:
    """``clip`` cut to the source's ``frames`` [first, last], if it names them."""
    if "frames" not in spec:
        return clip
    frames = spec["frames"]
    n = clip.n_frames
    ok = isinstance(frames, list) and len(frames) == 2
    ok = ok and all(isinstance(f, int) and not isinstance(f, bool) for f in frames)
    if not ok or not 0 <= frames[0] <= frames[1] < n:
        raise RecipeError(
            f"{where}.frames",
            f"must be [first, last] with 0 <= first <= last < {n} (the file's frames), "
            f"got {_short(frames)}",
        )
    return trimmed(clip, (frames[0], frames[1]))


def trimmed(clip: Motion, frames: tuple[int, int] | None) -> Motion:
    """Frames ``first..last`` (inclusive) of ``clip``, or the clip itself for None or all."""
    if frames is None or (frames[0] == 0 and frames[1] == clip.n_frames - 1):
        return clip
    return clip.with_channels(clip.channels[frames[0] : frames[1] + 1])


def _decomposition(spec) -> dict:
    _keys(spec, "decomposition", set(_DECOMPOSITION), set())
    out = {**_DECOMPOSITION, **spec}
    if not isinstance(out["wavelet"], str):
        raise RecipeError(
            "decomposition.wavelet", f"must be a wavelet name, got {_short(out['wavelet'])}"
        )
    try:
        check_wavelet(out["wavelet"])
    except ValueError as exc:
        raise RecipeError("decomposition.wavelet", str(exc)) from None
    choices = {"transform": TRANSFORMS, "rotations": ROTATION_MODES, "mode": MODES}
    for key, allowed in choices.items():
        if not isinstance(out[key], str) or out[key] not in allowed:
            raise RecipeError(
                f"decomposition.{key}", f"{out[key]!r} is not one of {', '.join(allowed)}"
            )
    levels = out["levels"]
    if levels is not None and (
        not isinstance(levels, int) or isinstance(levels, bool) or not 1 <= levels <= 12
    ):
        raise RecipeError(
            "decomposition.levels", f"must be null or a whole number 1..12, got {levels!r}"
        )
    return out


def _operation(op, where: str, clips, base: str, bands: list[str]) -> dict:
    if not isinstance(op, dict) or "op" not in op:
        raise RecipeError(where, 'an operation is an object with an "op" key')
    kind = op["op"]
    if not isinstance(kind, str) or kind not in _OPS:
        raise RecipeError(
            f"{where}.op", f"unknown operation {kind!r}; expected one of {', '.join(_OPS)}"
        )
    required, optional = _OPS[kind]
    _keys(op, where, required | optional, required)
    skeleton = clips[base].skeleton
    out: dict = {"op": kind}
    if "enabled" in op:  # a disabled operation is kept in the recipe and skipped
        if not isinstance(op["enabled"], bool):
            raise RecipeError(f"{where}.enabled", "must be true or false")
        out["enabled"] = op["enabled"]
    if kind == "equalize":
        out["gains"] = _gains(op.get("gains", {}), f"{where}.gains", skeleton.names, bands)
        if op.get("root_gains") is not None:
            out["root_gains"] = _band_values(op["root_gains"], f"{where}.root_gains", bands, _gain)
        return out
    if kind == "texture":
        out["texture"] = _source(op["texture"], f"{where}.texture", clips)
        if "warp" in op:
            frames = (clips[base].n_frames, clips[out["texture"]].n_frames)
            out["warp"] = _warp(op["warp"], f"{where}.warp", frames)
        joints = op["joints"]
        if not isinstance(joints, list) or not all(isinstance(j, str) for j in joints):
            raise RecipeError(f"{where}.joints", "must be a list of joint names")
        for i, j in enumerate(joints):
            if j not in skeleton.names:
                raise RecipeError(f"{where}.joints[{i}]", f"unknown joint {j!r}")
        absent = {skeleton.names[j] for j in lacking(clips[base], clips[out["texture"]])}
        for i, j in enumerate(joints):  # another rig's clip matches by name or by role
            if j in absent:
                message = f"the texture clip has no joint matching {j!r} (by name or by role)"
                raise RecipeError(f"{where}.joints[{i}]", message)
        out["joints"] = list(joints)
        out["weights"] = _band_values(op["weights"], f"{where}.weights", bands, _weight)
        out.setdefault("warp", "auto")
        return out
    names = op["clips"]
    if not isinstance(names, list) or not names:
        raise RecipeError(f"{where}.clips", "must be a non-empty list of source names")
    out["clips"] = [_source(n, f"{where}.clips[{i}]", clips) for i, n in enumerate(names)]
    out["weights"] = _blend_weights(op["weights"], f"{where}.weights", bands, len(names))
    if "warp" in op:
        lengths = [clips[n].n_frames for n in out["clips"]]
        out["warp"] = _warp(op["warp"], f"{where}.warp", (lengths[0], max(lengths[1:] or lengths)))
    out.setdefault("warp", None)
    return out


def _source(name, where: str, clips) -> str:
    if not isinstance(name, str) or name not in clips:
        raise RecipeError(where, f"unknown source {name!r}; sources are {', '.join(clips)}")
    return name


def _gains(gains, where: str, joints, bands) -> dict:
    if not isinstance(gains, dict):
        raise RecipeError(where, 'must map joint names (or "*") to {band: gain}')
    out = {}
    for joint, row in gains.items():
        if joint != "*" and joint not in joints:
            raise RecipeError(f"{where}.{joint}", f"unknown joint {joint!r}")
        out[joint] = _band_values(row, f"{where}.{joint}", bands, _gain)
    return out


def _band_values(row, where: str, bands, check) -> dict:
    if not isinstance(row, dict):
        raise RecipeError(where, "must map band names to numbers")
    out = {}
    for band, value in row.items():
        if band not in bands:
            raise RecipeError(
                f"{where}.{band}", f"unknown band {band!r}; bands are {format_bands(bands)}"
            )
        out[band] = check(value, f"{where}.{band}")
    return out


def _number(value, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise RecipeError(where, f"must be a finite number, got {_short(value)}")
    try:
        number = float(value)
    except OverflowError:
        number = math.inf
    if not math.isfinite(number):
        raise RecipeError(where, f"must be a finite number, got {_short(value)}")
    return number


def _short(value, limit: int = 60) -> str:
    huge = isinstance(value, int) and value.bit_length() > 200
    text = "a huge number" if huge else repr(value)
    return text if len(text) <= limit else text[:limit] + "…"


def _gain(value, where: str) -> float:
    value = _number(value, where)
    if abs(value) > GAIN_LIMIT:
        raise RecipeError(where, f"gain {value:g} is outside [-{GAIN_LIMIT:g}, {GAIN_LIMIT:g}]")
    return value


def _weight(value, where: str) -> float:
    value = _number(value, where)
    lo, hi = WEIGHT_RANGE
    if not lo <= value <= hi:
        raise RecipeError(where, f"weight {value:g} is outside [{lo}, {hi}]")
    return value


def _blend_weights(weights, where: str, bands, n_clips: int) -> dict:
    if not isinstance(weights, dict):
        raise RecipeError(where, "must map band names to one weight per clip")
    out = {}
    for band, row in weights.items():
        key = f"{where}.{band}"
        if band not in bands:
            raise RecipeError(key, f"unknown band {band!r}; bands are {format_bands(bands)}")
        if not isinstance(row, list) or len(row) != n_clips:
            raise RecipeError(key, f"must be a list of {n_clips} weights, one per clip")
        values = [_weight(v, f"{key}[{i}]") for i, v in enumerate(row)]
        if abs(sum(values) - 1.0) > 1e-6:
            raise RecipeError(key, f"weights sum to {sum(values):g}, not 1")
        out[band] = values
    return out


def _warp(warp, where: str, frames: tuple[int, int]):
    """``frames``: the lengths of the reference clip and of the (longest) other clip."""
    if warp is None or warp == "auto":
        return warp
    if isinstance(warp, dict):
        _keys(warp, where, {"pairs"}, {"pairs"})
        return _pairs(warp["pairs"], f"{where}.pairs", frames)
    if isinstance(warp, list):
        return _pairs(warp, where, frames)
    raise RecipeError(where, 'must be "auto", {"pairs": [[t_ref, t_other], ...]} or absent')


def _pairs(pairs, where: str, frames: tuple[int, int]) -> list[list[float]]:
    if not isinstance(pairs, list) or not pairs:
        raise RecipeError(where, "must be a non-empty list of [t_ref, t_other] frame pairs")
    out: list[list[float]] = []
    for i, p in enumerate(pairs):
        if not isinstance(p, list) or len(p) != 2:
            raise RecipeError(f"{where}[{i}]", f"must be a [t_ref, t_other] pair, got {p!r}")
        a, b = (_number(v, f"{where}[{i}]") for v in p)
        if a < 0 or b < 0:
            raise RecipeError(f"{where}[{i}]", "frame times cannot be negative")
        if a > frames[0] - 1 or b > frames[1] - 1:
            raise RecipeError(
                f"{where}[{i}]",
                f"{p!r} lies outside the clips (frames 0..{frames[0] - 1} and 0..{frames[1] - 1})",
            )
        if out and not (a > out[-1][0] and b > out[-1][1]):
            raise RecipeError(
                f"{where}[{i}]",
                f"warp is not monotone: {p!r} does not come after {out[-1]!r} in both times",
            )
        out.append([a, b])
    return out


def _rectify(spec, n_frames: int) -> dict:
    _keys(spec, "rectify", _RECTIFY_KEYS, {"enabled"})
    if not isinstance(spec["enabled"], bool):
        raise RecipeError("rectify.enabled", "must be true or false")
    out = {
        "enabled": spec["enabled"],
        "contacts": spec.get("contacts", "auto"),
        "mode": spec.get("mode", "fast"),
        "limits": spec.get("limits", True),
    }
    if not isinstance(out["limits"], bool):
        raise RecipeError("rectify.limits", "must be true or false")
    if out["mode"] not in ("fast", "optimize"):
        raise RecipeError("rectify.mode", f"{out['mode']!r} is not one of fast, optimize")
    contacts = out["contacts"]
    if contacts != "auto":
        if not isinstance(contacts, list):
            raise RecipeError(
                "rectify.contacts", 'must be "auto" or a list of {"foot", "start", "end"} intervals'
            )
        for i, c in enumerate(contacts):
            where = f"rectify.contacts[{i}]"
            _keys(c, where, {"foot", "start", "end"}, {"foot", "start", "end"})
            if c["foot"] not in ("left", "right"):
                raise RecipeError(f"{where}.foot", f"{_short(c['foot'])} is not left or right")
            for key in ("start", "end"):
                v = c[key]
                if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v < n_frames:
                    raise RecipeError(
                        f"{where}.{key}", f"must be a frame 0..{n_frames - 1}, got {_short(v)}"
                    )
            if c["end"] < c["start"]:
                raise RecipeError(
                    f"{where}.end", f"ends ({c['end']}) before it starts ({c['start']})"
                )
    return out


# -- running --------------------------------------------------------------------------------


def _run(recipe: dict, clips: dict[str, Motion]) -> Motion:
    from ..edit.blend import blend
    from ..edit.equalizer import Equalizer
    from ..edit.texture import texture

    deco = recipe["decomposition"]
    base = clips[recipe["base"]]
    current = base
    for i, op in enumerate(recipe["operations"]):
        where = f"operations[{i}]"
        if not op.get("enabled", True):
            continue
        try:
            if op["op"] == "equalize":
                # the equalizer is not kept: its bands (1x the channels on a long clip) would
                # stay alive through rectify and the save
                current = Equalizer(current, **deco).apply(op["gains"], op.get("root_gains"))
            elif op["op"] == "texture":
                current = texture(
                    current,
                    clips[op["texture"]],
                    op["joints"],
                    op["weights"],
                    warp=op["warp"],
                    **deco,
                )
            else:
                seq = [current if n == recipe["base"] else clips[n] for n in op["clips"]]
                # another rig's clip carried by the base clip's motion, as the window does
                carried_from = base if op["clips"][0] == recipe["base"] else None
                current = blend(
                    seq, op["weights"], warp=op["warp"], **deco, carried_from=carried_from
                )
        except (KeyError, ValueError) as exc:
            if isinstance(exc, RecipeError):
                raise
            text = exc.args[0] if isinstance(exc, KeyError) and exc.args else str(exc)
            raise RecipeError(where, str(text)) from None
    rect = recipe["rectify"]
    if rect["enabled"]:
        try:
            from ..feet.rectify import rectify
        except ImportError:
            raise RecipeError("rectify", "rectification is not available in this build") from None
        contacts = None
        if rect["contacts"] != "auto":
            from ..feet.contacts import Contacts

            try:
                contacts = Contacts.from_list(base, rect["contacts"])
            except ValueError as exc:
                raise RecipeError("rectify.contacts", str(exc)) from None
        try:
            current = rectify(
                current,
                reference=base,
                contacts=contacts,
                mode=rect["mode"],
                limits=rect.get("limits", True),
            )
        except ValueError as exc:  # no feet, contacts that cannot be repaired
            raise RecipeError("rectify", str(exc)) from None
    return current
