"""A long clip's repaired result: what it keeps, and that its outputs are the same bits."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from eqapp.core.edit import equalizer
from eqapp.core.edit.equalizer import Equalizer
from eqapp.core.feet import rectify as rect
from eqapp.core.feet import repaired
from eqapp.core.motion import motion as motion_module
from eqapp.core.motion.bvh import load_bvh
from eqapp.core.motion.kinematics import LazyPiece, descendants
from eqapp.core.motion.roles import find_feet

DATA = Path(__file__).resolve().parents[1] / "data"


def _outputs(result):
    """Every array a reader can ask a result for: per joint, then whole."""
    sk = result.skeleton
    out = {}
    for j in range(sk.n_joints):
        out[f"channels {j}"] = result.joint_channels([j])
        out[f"world rotations {j}"] = result.joint_pieces("rotations_fl")[j]
        out[f"positions {j}"] = result.joint_pieces("positions_fl")[j]
    out["end sites"] = result.end_site_positions()
    out["channels"] = result.channels
    out["positions"] = result.global_positions()
    out["world rotations"] = result.world_fl()[0]
    out["local rotations"] = result.local_rotations_fl()
    return out


def _repaired(name, mode, long_edit, monkeypatch, compact):
    monkeypatch.setattr(rect, "COMPACT_RESULT_BYTES", 0 if compact else 2**62)
    if long_edit:  # the edit a long clip's equalizer gives: rotations rebuilt when read
        monkeypatch.setattr(motion_module, "WORLD_WHOLE_BYTES", 0)
        monkeypatch.setattr(equalizer, "DENSE_ROTATIONS_BYTES", 0)
    m = load_bvh(DATA / f"{name}.bvh")
    eq = Equalizer(m)
    G = np.ones((len(eq.joint_names), len(eq.bands)))
    G[:, 0] = 1.3
    G[:, 1] = 1.6  # large enough for the elbows' limits to turn the arms too
    result = rect.rectify(eq.apply_matrix(G), m, mode=mode)
    monkeypatch.undo()
    return m, result


@pytest.mark.parametrize(
    ("name", "mode", "long_edit"),
    [
        ("cmu_02_01_walk", "fast", False),
        ("cmu_02_01_walk", "fast", True),
        ("cmu_01_01_playground_forward_jumps", "fast", True),
        ("cmu_131_03_mj_start_hop_stop", "optimize", False),
    ],
)
def test_a_compact_result_gives_the_dense_result_s_bits(monkeypatch, name, mode, long_edit):
    """Above COMPACT_RESULT_BYTES a result keeps what rebuilds its turned joints' world
    rotations, not them: every array it gives, per joint and whole, is the same to the bit,
    read in any order (one joint's first, then the whole array built in one pass)."""
    _, dense = _repaired(name, mode, long_edit, monkeypatch, compact=False)
    _, compact = _repaired(name, mode, long_edit, monkeypatch, compact=True)
    want = _outputs(dense)
    for key, value in _outputs(compact).items():
        np.testing.assert_array_equal(value, want[key], err_msg=key)


def test_a_compact_result_keeps_only_the_ik_s_arrays(monkeypatch):
    """What a long result holds of its new world rotations: the hips' and ankles' (the IK's
    own), nothing for the knees, toes, arms and hands below the turned joints (rebuilt when
    read); the dense result holds every one of them."""
    m, compact = _repaired("cmu_02_01_walk", "fast", True, monkeypatch, compact=True)
    _, dense = _repaired("cmu_02_01_walk", "fast", True, monkeypatch, compact=False)
    feet = find_feet(m)
    ik_joints = {j for f in feet for j in (f.hip, f.ankle)}
    own = compact._pieces["rotations_fl"].own
    arrays = {j for j, v in own.items() if isinstance(v, np.ndarray)}
    assert arrays == ik_joints
    knees = [f.knee for f in feet]
    assert set(descendants(m.skeleton.parents, knees).tolist()) <= set(own)
    # positions: none kept, the turned joints' made again when read, the others moved
    below = set(descendants(m.skeleton.parents, [*own]).tolist())
    positions = compact._pieces["positions_fl"].own
    assert not any(isinstance(v, np.ndarray) for v in positions.values())
    assert len(positions) == m.skeleton.n_joints > len(below)
    dense_own = dense._pieces["rotations_fl"].own
    assert len(dense_own) == len(own)
    # every one an array, but the childless joints' (made when first read, as the
    # equalizer's: a drawn frame's End Sites read them for that frame alone)
    childless = set(range(m.skeleton.n_joints)) - {int(p) for p in m.skeleton.parents}
    for j, v in dense_own.items():
        assert isinstance(v, (np.ndarray, LazyPiece) if j in childless else np.ndarray), j


def test_a_compact_result_holds_no_solver(monkeypatch):
    """The functions a result keeps for its channels hold arrays and the edit's pieces,
    never the solver (its plan and caches were most of what a long result held)."""
    import gc

    _, result = _repaired("cmu_02_01_walk", "fast", False, monkeypatch, compact=True)
    seen, stack = set(), [result]
    while stack:
        obj = stack.pop()
        if id(obj) in seen or isinstance(obj, (type, np.ndarray)):
            continue
        seen.add(id(obj))
        assert not isinstance(obj, rect._Solver)
        if callable(obj) and hasattr(obj, "__closure__"):
            stack.extend(cell.cell_contents for cell in obj.__closure__ or ())
        elif not isinstance(obj, dict) or "__builtins__" not in obj:  # not a module's globals
            stack.extend(gc.get_referents(obj))


def test_a_compact_result_s_positions_are_made_once_for_a_reader_of_them_all(monkeypatch):
    """Reading every joint's positions (the window's points of a result) runs the turned
    joints' kinematics once; once the reader lets them go the result holds none of them,
    and a later read gives the same values."""
    _, result = _repaired("cmu_02_01_walk", "fast", False, monkeypatch, compact=True)
    own = result._pieces["positions_fl"].own
    fk = next(v.fk for v in own.values() if isinstance(v, repaired._BelowJoint))
    runs = []
    make = fk.positions
    monkeypatch.setattr(fk, "positions", lambda: runs.append(1) or make())
    first = tuple(result.joint_pieces("positions_fl"))
    again = tuple(result.joint_pieces("positions_fl"))  # held by the reader: the same arrays
    assert len(runs) == 1 and all(first[j] is again[j] for j in fk.below)
    values = [p.copy() for p in first]
    del first, again
    assert not fk._pending and all(ref() is None for ref in fk._made.values())
    for p, want in zip(result.joint_pieces("positions_fl"), values, strict=True):
        np.testing.assert_array_equal(p, want)


def test_a_plan_for_contacts_detected_in_the_call_goes_with_them():
    """rectify without contacts detects them per call: the reference's plan made for them
    is let go when the call returns (a long clip's: 1x its channels, held through a save),
    not at the next call; a plan for contacts the caller holds is kept for its next call."""
    from eqapp.core.feet import reference
    from eqapp.core.feet.contacts import detect_contacts
    from eqapp.core.motion.units import guess_units

    m = load_bvh(DATA / "cmu_02_01_walk.bvh")
    reference._PREPARED.clear()
    rect.rectify(m, m)
    assert reference._PREPARED == []
    contacts = detect_contacts(m, find_feet(m), guess_units(m))
    rect.rectify(m, m, contacts)
    (entry,) = reference._PREPARED
    rect.rectify(m, m, contacts)
    assert len(reference._PREPARED) == 1 and reference._PREPARED[0] is entry
    del contacts
    assert reference._PREPARED == []
