"""What ``eqapp info`` reports about a clip."""

from __future__ import annotations

import numpy as np

from .cuts import body_cuts
from .motion import Motion
from .roles import find_roles
from .units import guess_units, unit_warnings


def clip_info(motion: Motion, unit: str | None = None, up_axis: str | None = None) -> dict:
    sk = motion.skeleton
    units = guess_units(motion, unit=unit, up_axis=up_axis)
    orders = sorted({o for o in sk.rotation_orders if o})
    six = [
        n
        for n, c in zip(sk.names, sk.channels, strict=True)
        if any(x.endswith("position") for x in c)
    ]
    return {
        "file": motion.source,
        "joints": sk.n_joints,
        "joint_names": list(sk.names),
        "end_sites": len(sk.end_sites),
        "frames": motion.n_frames,
        "frame_time": motion.frame_time,
        "fps": motion.fps,
        "duration": motion.duration,
        "channels": sk.n_channels,
        "rotation_orders": orders,
        "joints_with_position_channels": six,
        "unit": units.unit,
        "unit_scale_cm": units.scale_to_cm,
        "unit_guessed": units.guessed,
        "up_axis": ("-" if units.up_sign < 0 else "") + units.up_axis,
        "height_cm": units.height * units.scale_to_cm,
        "roles": find_roles(motion).summary(sk.names),
        "warnings": clip_warnings(motion, units),
    }


def clip_warnings(motion: Motion, units=None) -> list[str]:
    """What to know of a clip before editing it: its file's quirks, a unit guessed from a
    doubtful skeleton, a calibration frame, where its body jumps."""
    units = units or guess_units(motion)
    return list(motion.warnings) + unit_warnings(motion, units) + pose_warnings(motion)


def calibration_jump(motion: Motion) -> float | None:
    """Degrees from frame 0 to frame 1 when frame 0 is a calibration T-pose, else None.

    cgspeed's CMU conversions start with a T-pose written in whole degrees, far from the
    first real pose; a captured frame is never all whole degrees."""
    if motion.n_frames < 3:
        return None
    columns = np.concatenate(motion.skeleton.rotation_columns)
    if columns.size == 0:
        return None
    first, second = motion.channels[0, columns], motion.channels[1, columns]
    jump = float(np.abs(first - second).max())
    return jump if np.all(first == np.round(first)) and jump > 30.0 else None


def pose_warnings(motion: Motion) -> list[str]:
    """Converter artefacts an animator should know about before editing."""
    out = []
    jump = calibration_jump(motion)
    if jump is not None:
        out.append(
            f"frame 0 looks like a T-pose calibration frame (whole-degree angles, "
            f"{jump:.0f}° from frame 1); consider trimming it before editing"
        )
    cuts = body_cuts(motion)
    if cuts.size:
        out.append(cut_warning(cuts))
    return out


def cut_warning(cuts) -> str:
    """What an animator is told of a clip's cuts (frames the body jumps to): one status
    line. Contacts are found take by take; an edit's bands are not."""
    cuts = [int(c) for c in cuts]
    shown = ", ".join(str(c) for c in cuts[:4]) + (", …" if len(cuts) > 4 else "")
    return (
        f"the body jumps at {len(cuts)} frame(s) ({shown}): concatenated takes, or a glitch?"
        " Edits run over the jumps; split the takes to edit each alone"
    )


def _role_lines(roles: dict) -> list[str]:
    """ "roles:" lines: how they were found, then one line per chain."""
    if not roles:
        return []
    found = {"names": "by name", "motion": "from the motion", "none": "none"}
    lines = [f"roles:       {found.get(roles['found_by'], roles['found_by'])}"]
    for key in ("left leg", "right leg", "left arm", "right arm"):
        lines.append(f"  {key + ':':<11}{' > '.join(roles[key]) if key in roles else 'not found'}")
    trunk = [roles[k] for k in ("pelvis", "head") if roles.get(k)]
    lines.append(f"  {'trunk:':<11}{' … '.join(trunk) or 'not found'}")
    return lines


def format_info(info: dict) -> str:
    positions = info["joints_with_position_channels"]
    lines = [
        f"file:        {info['file']}",
        f"joints:      {info['joints']} (+{info['end_sites']} End Sites)",
        f"frames:      {info['frames']} at {info['fps']:.4g} fps "
        f"(frame time {info['frame_time']:.7g} s, {info['duration']:.2f} s)",
        f"channels:    {info['channels']}",
        f"rotations:   {', '.join(info['rotation_orders']) or 'none'}",
        f"positions:   {', '.join(positions[:6])}{' …' if len(positions) > 6 else ''}"
        f" ({len(positions)} joint(s) with position channels)",
        f"unit:        {info['unit']} (1 unit = {info['unit_scale_cm']:.4g} cm, "
        f"{'guessed' if info['unit_guessed'] else 'set'}; "
        f"height {info['height_cm']:.0f} cm)",
        f"up axis:     {info['up_axis'].upper()}",
        *_role_lines(info.get("roles", {})),
    ]
    lines += [f"warning:     {w}" for w in info["warnings"]] or ["warnings:    none"]
    return "\n".join(lines)
