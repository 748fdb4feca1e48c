"""The rest skeleton: channel layout, orders, topology, read-only arrays."""

from __future__ import annotations

import numpy as np
import pytest

from eqapp.core.motion.skeleton import EndSite, Skeleton


@pytest.fixture
def sk():
    # root (6 ch) -> a (3 ch, ZXY) -> b (0 ch); root -> c (6 ch: translation below the root)
    return Skeleton(
        names=("root", "a", "b", "c"),
        parents=[-1, 0, 1, 0],
        offsets=[[0, 0, 0], [0, 1, 0], [0, 2, 0], [1, 0, 0]],
        channels=(
            ("Xposition", "Yposition", "Zposition", "Zrotation", "Yrotation", "Xrotation"),
            ("Zrotation", "Xrotation", "Yrotation"),
            (),
            ("Zrotation", "Xposition", "Yrotation", "Zposition", "Xrotation", "Yposition"),
        ),
        end_sites=(EndSite(2, (0.0, 1.0, 0.0)),),
    )


def test_channel_layout(sk):
    assert sk.n_joints == 4 and sk.n_channels == 15
    np.testing.assert_array_equal(sk.channel_starts, [0, 6, 9, 9])
    assert sk.rotation_orders == ("ZYX", "ZXY", "", "ZYX")
    np.testing.assert_array_equal(sk.rotation_columns[3], [9, 11, 13])
    assert sk.position_columns[3] == {0: 10, 2: 12, 1: 14}
    assert sk.position_columns[1] == {}
    labels = sk.channel_labels()
    assert len(labels) == 15 and labels[6] == "a.Zrotation" and labels[14] == "c.Yposition"


def test_topology(sk):
    assert sk.children(0) == [1, 3] and sk.children(2) == []
    np.testing.assert_array_equal(sk.depths, [0, 1, 2, 1])
    assert [list(level) for level in sk.levels] == [[0], [1, 3], [2]]
    np.testing.assert_allclose(sk.rest_positions(), [[0, 0, 0], [0, 1, 0], [0, 3, 0], [1, 0, 0]])


def test_index_names_the_missing_joint(sk):
    assert sk.index("c") == 3
    with pytest.raises(KeyError, match="no joint named 'd'"):
        sk.index("d")


def test_arrays_are_read_only_and_typed(sk):
    assert sk.parents.dtype == np.intp and sk.offsets.dtype == np.float64
    with pytest.raises(ValueError):
        sk.offsets[0, 0] = 5.0
    with pytest.raises(ValueError):
        sk.parents[1] = 2
