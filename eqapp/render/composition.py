"""How the edit and its original share the stage: colours, the ghost's place beside it,
the selected joints' highlight and the footprints on the ground.

Used by the window's viewport and by ``eqapp render``, so both draw the same picture.
"""

from __future__ import annotations

import numpy as np

from .scene import SkeletonStyle

EDITED_STYLE = SkeletonStyle(color=(0.95, 0.45, 0.12), alpha=1.0)
GHOST_STYLE = SkeletonStyle.ghost(color=(0.25, 0.55, 1.0), alpha=0.38)
#: Selected joints: larger yellow spheres around the edit's joints.
SELECTED_STYLE = SkeletonStyle(color=(1.0, 0.86, 0.1), alpha=1.0, joint_scale=2.4)
#: Footprints: the current one bright, the others fading with distance (rgb; alpha varies).
FOOTPRINT_NOW = (1.0, 0.9, 0.1)
FOOTPRINT = (0.05, 0.85, 0.75)
#: Footprints farther than this many statures from the character are not drawn.
FOOTPRINT_REACH = 2.5


def ghost_offset(points: np.ndarray, body: int = 0) -> np.ndarray:
    """Where the original stands beside the edit: across its line of travel, a body apart.

    ``points``: (F, P, 3) display-frame points of the original (cm, Y up); ``body`` the
    point that travels with the body (the pelvis: a rig's root may be a static helper).
    """
    if points is None or not np.size(points):
        return np.zeros(3)
    travel = points[-1, body] - points[0, body]
    across = np.array([-travel[2], 0.0, travel[0]])
    if np.linalg.norm(across) < 20.0:  # standing more or less still: step to the side
        across = np.array([-1.0, 0.0, 0.0])
    return across / np.linalg.norm(across) * _spacing(points)


def screen_ghost_offset(points: np.ndarray, right: np.ndarray) -> np.ndarray:
    """The ghost a body apart along the view's horizontal ``right`` (3,): beside the edit on
    screen whichever way the character turns (a fixed world offset put it inside the edit
    once the character turned towards it)."""
    if points is None or not np.size(points):
        return np.zeros(3)
    flat = np.array([right[0], 0.0, right[2]], dtype=np.float64)
    norm = np.linalg.norm(flat)
    flat = flat / norm if norm > 1e-9 else np.array([1.0, 0.0, 0.0])
    return -flat * _spacing(points)


def _spacing(points: np.ndarray) -> float:
    stature = float(np.ptp(points[0, :, 1]))
    return max(0.6 * stature, 60.0)


def stage(
    frame: int,
    parents: np.ndarray,
    original: np.ndarray,
    edited: np.ndarray | None,
    show_ghost: bool = True,
    side_by_side: bool = True,
    offset: np.ndarray | None = None,
    selected: np.ndarray | None = None,
    body: int = 0,
) -> list:
    """The skeleton list for SkeletonScene.render at ``frame``.

    Without an edit the original is drawn solid; with one, the edit is solid and the
    original a translucent ghost, beside it (by ``offset``, or :func:`ghost_offset`) or over
    it. ``selected``: indices of points to highlight on the solid figure.
    """
    if edited is None:
        out = [(original[frame], parents, EDITED_STYLE)]
    else:
        out = [(edited[min(frame, len(edited) - 1)], parents, EDITED_STYLE)]
        if show_ghost:
            if not side_by_side:
                offset = np.zeros(3)
            elif offset is None:
                offset = ghost_offset(original, body)
            out.append((original[frame] + offset, parents, GHOST_STYLE))
    if selected is not None and len(selected):
        pose = out[0][0][np.asarray(selected, dtype=np.intp)]
        out.insert(1, (pose, np.full(len(pose), -1, dtype=np.intp), SELECTED_STYLE))
    return out


def foot_points(motion) -> np.ndarray:
    """Figure indices (K,) of what leaves a footprint: each foot's ankle (from the
    skeleton's roles) and everything below it — toe joints, toe digits, their End Sites.
    Not the lowest points: a low-hanging helper, a skirt bone or a finger would count as a
    foot. Empty without two legs.

    Figure points are the joints, then the End Sites (see ``display.figure_of``)."""
    from ..core.motion.roles import FeetError, find_feet

    try:
        feet = find_feet(motion)
    except FeetError:
        return np.zeros(0, dtype=np.intp)
    sk = motion.skeleton
    joints = {foot.ankle for foot in feet}
    for j, parent in enumerate(sk.parents):  # parents come before their children
        if parent in joints:
            joints.add(j)
    sites = [sk.n_joints + k for k, site in enumerate(sk.end_sites) if site.parent in joints]
    return np.array(sorted(joints) + sites, dtype=np.intp)


def feet_now(pose: np.ndarray, feet: np.ndarray) -> np.ndarray:
    """(K, 3) where the feet are in ``pose`` (P, 3): the ``feet`` points (:func:`foot_points`),
    or, for a figure without legs, its lowest 15 % of points."""
    if len(feet):
        return pose[feet]
    return pose[pose[:, 1] <= np.percentile(pose[:, 1], 15)]


def planted_now(stances: np.ndarray, frame: int) -> np.ndarray:
    """(N,) bool: the footprints whose stance [first, last] (``stances`` (N, 2) frames, the
    contact intervals they were planted for) holds ``frame``: those a foot stands on now."""
    stances = np.asarray(stances).reshape(-1, 2)
    return (stances[:, 0] <= frame) & (frame <= stances[:, 1])


def footprints(anchors: np.ndarray, feet_now: np.ndarray, stature: float, now: np.ndarray):
    """(points (N', 3), colours (N', 4)) of the footprints worth drawing now.

    ``anchors`` (N, 3): every stance's anchor of the clip; ``feet_now`` (K, 3): where the
    feet are this frame; ``now`` (N,) bool: the footprints a foot is planted on this frame
    (:func:`planted_now`), bright yellow. Not the footprints a foot is near: a foot swinging
    over an old footprint does not stand on it. The others fade out with distance and are
    left out beyond FOOTPRINT_REACH statures."""
    anchors = np.asarray(anchors, dtype=np.float64).reshape(-1, 3)
    feet = np.asarray(feet_now, dtype=np.float64).reshape(-1, 3)
    if not len(anchors) or not len(feet):
        return anchors, np.zeros((len(anchors), 4))
    gap = anchors[:, None, [0, 2]] - feet[None, :, [0, 2]]
    near = np.linalg.norm(gap, axis=2).min(axis=1)  # (N,) horizontal, to the nearest foot
    reach = FOOTPRINT_REACH * max(stature, 1.0)
    now = np.asarray(now, dtype=bool).reshape(len(anchors))
    keep = (near < reach) | now
    alpha = np.clip(1.0 - near / reach, 0.0, 1.0) * 0.9 + 0.1
    colours = np.tile((*FOOTPRINT, 1.0), (len(anchors), 1))
    colours[:, 3] = alpha
    colours[now] = (*FOOTPRINT_NOW, 1.0)
    return anchors[keep], colours[keep]
