"""How the edit and its original share the stage: colours, and the ghost's place beside it.

Used by the window's viewport and by ``eqapp render``, so both draw the same picture.
"""

from __future__ import annotations

import numpy as np

from .scene import SkeletonStyle

EDITED_STYLE = SkeletonStyle(color=(0.95, 0.45, 0.12), alpha=1.0)
GHOST_STYLE = SkeletonStyle.ghost(color=(0.25, 0.55, 1.0), alpha=0.38)


def ghost_offset(points: np.ndarray) -> np.ndarray:
    """Where the original stands beside the edit: across its line of travel, a body apart.

    ``points``: (F, P, 3) display-frame points of the original (cm, Y up, root first).
    """
    if points is None or not np.size(points):
        return np.zeros(3)
    travel = points[-1, 0] - points[0, 0]
    across = np.array([-travel[2], 0.0, travel[0]])
    if np.linalg.norm(across) < 20.0:  # standing more or less still: step to the side
        across = np.array([-1.0, 0.0, 0.0])
    stature = float(np.ptp(points[0, :, 1]))
    return across / np.linalg.norm(across) * max(0.6 * stature, 60.0)


def stage(
    frame: int,
    parents: np.ndarray,
    original: np.ndarray,
    edited: np.ndarray | None,
    show_ghost: bool = True,
    side_by_side: bool = True,
) -> list:
    """The skeleton list for SkeletonScene.render at ``frame``.

    Without an edit the original is drawn solid; with one, the edit is solid and the
    original a translucent ghost, beside it or over it.
    """
    if edited is None:
        return [(original[frame], parents, EDITED_STYLE)]
    out = [(edited[min(frame, len(edited) - 1)], parents, EDITED_STYLE)]
    if show_ghost:
        offset = ghost_offset(original) if side_by_side else np.zeros(3)
        out.append((original[frame] + offset, parents, GHOST_STYLE))
    return out
