import numpy as np
import pytest

from eqapp.render import OrbitCamera, SkeletonStyle, bone_instances, render_image
from eqapp.render.scene import SHADER_NAMES, _capsule_mesh, load_program, shader_source

RED = SkeletonStyle(color=(0.9, 0.12, 0.1))
BLUE = SkeletonStyle(color=(0.1, 0.3, 1.0))
SIZE = (320, 240)


def side_camera(target=(0.0, 89.0, 0.0), distance=450.0) -> OrbitCamera:
    return OrbitCamera(target=np.array(target), distance=distance, yaw=0.0, pitch=0.1)


def test_skeleton_is_drawn_near_the_centre(stick_figure, colour_mask):
    img = render_image([(*stick_figure, RED)], size=SIZE)
    assert img.shape == (240, 320, 3) and img.dtype == np.uint8
    centre = colour_mask(img, RED.color)[90:150, 130:190]
    assert centre.sum() >= 20
    assert colour_mask(img, RED.color).sum() < 0.2 * 320 * 240  # a figure, not a red screen


def test_default_style_stands_out_from_the_background(stick_figure, colour_mask):
    img = render_image([(*stick_figure, SkeletonStyle())], size=SIZE)
    assert colour_mask(img, SkeletonStyle().color, tol=0.2)[90:150, 130:190].sum() >= 20


def test_background_is_a_sky_and_a_ground_not_black(stick_figure):
    img = render_image([(*stick_figure, RED)], size=SIZE).astype(int)
    top, bottom = img[:10].reshape(-1, 3), img[-10:].reshape(-1, 3)
    assert img.max(axis=-1).min() > 40  # no black pixel anywhere
    assert top.mean() > 120 and bottom.mean() > 80
    assert top[:, 2].mean() > top[:, 0].mean() + 15  # the sky is blue at the top
    assert abs(top.mean() - bottom.mean()) > 10  # sky and ground differ


def test_ghost_is_blended_where_it_stands(stick_figure):
    positions, parents = stick_figure
    cam = side_camera(target=(40.0, 89.0, 0.0))
    body = (positions, parents, RED)
    shifted = positions + np.array([80.0, 0.0, 0.0])
    background = render_image([body], size=SIZE, camera=cam).astype(float)
    solid = render_image([body, (shifted, parents, BLUE)], size=SIZE, camera=cam).astype(float)
    ghost_style = SkeletonStyle(color=BLUE.color, alpha=0.4)
    ghost = render_image([body, (shifted, parents, ghost_style)], size=SIZE, camera=cam)
    where = np.abs(solid - background).sum(axis=-1) > 120
    assert where.sum() > 50
    columns = np.flatnonzero(where.any(axis=0))
    assert columns.min() > 160  # the ghost stands to the right of the centre
    expected = 0.4 * solid[where] + 0.6 * background[where]
    error = np.abs(ghost[where].astype(float) - expected).max(axis=-1)
    assert np.median(error) < 12
    ghost_px, bg_px = ghost[where].astype(float), background[where]
    assert np.abs(ghost_px - bg_px).sum(axis=-1).mean() > 40  # visible
    assert (
        np.mean(ghost_px[:, 2] - ghost_px[:, 0]) > np.mean(bg_px[:, 2] - bg_px[:, 0]) + 20
    )  # bluer


def test_ghost_in_front_does_not_hide_the_body(stick_figure, colour_mask):
    positions, parents = stick_figure
    cam = side_camera()
    front = (
        positions + np.array([0.0, 0.0, 30.0]),
        parents,
        SkeletonStyle(color=BLUE.color, alpha=0.3),
    )
    img = render_image([front, (positions, parents, RED)], size=SIZE, camera=cam)
    assert colour_mask(img, (0.9, 0.3, 0.4), tol=0.35)[60:200, 140:180].sum() > 10


def test_contacts_are_discs_on_the_ground(stick_figure):
    positions, parents = stick_figure
    cam = OrbitCamera(target=np.array([0.0, 40.0, 0.0]), distance=300.0, yaw=0.0, pitch=0.6)
    anchors = np.array([[60.0, 9.0, 30.0]])  # x, z matter; the disc lies on the ground
    skeletons = [(positions, parents, RED)]
    without = render_image(skeletons, size=SIZE, camera=cam)
    green = render_image(skeletons, size=SIZE, camera=cam, contacts=(anchors, [0.0, 0.9, 0.0]))
    changed = np.abs(green.astype(int) - without).sum(axis=-1) > 60
    assert changed.sum() > 20
    rows, cols = np.nonzero(changed)
    assert cols.mean() > 160 and rows.mean() > 120  # right of the figure, below its middle
    assert (green[changed][:, 1].astype(int) > green[changed][:, 0]).all()
    plain = render_image(skeletons, size=SIZE, camera=cam, contacts=anchors)
    assert (np.abs(plain.astype(int) - without).sum(axis=-1) > 60).sum() > 20


def test_ground_height_moves_the_ground(stick_figure):
    cam = side_camera()
    low = render_image([(*stick_figure, RED)], size=SIZE, camera=cam, ground_height=-60.0)
    high = render_image([(*stick_figure, RED)], size=SIZE, camera=cam, ground_height=0.0)
    assert np.abs(low.astype(int) - high).sum(axis=-1).max() > 30


def test_bone_instances_skip_zero_length_bones():
    positions = np.array([[0, 90, 0], [0, 90, 0], [0, 120, 0], [np.nan, 0, 0]], float)
    parents = np.array([-1, 0, 1, 0])
    rows = bone_instances(positions, parents, SkeletonStyle(bone_radius=2.0, joint_scale=1.5))
    assert rows.dtype == np.float32 and rows.shape == (1 + 3, 8)  # one bone, three joints
    np.testing.assert_allclose(rows[0], [0, 90, 0, 0, 120, 0, 2.0, 1.0])
    np.testing.assert_allclose(rows[1:, 6], 3.0)
    np.testing.assert_array_equal(rows[1:, 0:3], rows[1:, 3:6])


def test_bone_instances_reject_mismatched_shapes():
    with pytest.raises(ValueError, match="parents"):
        bone_instances(np.zeros((4, 3)), np.array([-1, 0, 1]))
    with pytest.raises(ValueError, match="parents"):
        bone_instances(np.zeros((2, 3)), np.array([-1, 5]))


def test_pose_updates_reuse_the_buffers(scene, fbo, stick_figure):
    positions, parents = stick_figure
    cam = side_camera()
    scene.render(fbo, SIZE, cam, [(positions, parents, RED)])
    first = np.frombuffer(fbo.read(components=3), np.uint8).copy()
    buffer = scene._slots[0].buffer
    scene.render(fbo, SIZE, cam, [(positions + np.array([50.0, 0.0, 0.0]), parents, RED)])
    second = np.frombuffer(fbo.read(components=3), np.uint8)
    assert scene._slots[0].buffer is buffer
    assert np.abs(first.astype(int) - second).sum() > 0


def test_many_skeletons_and_large_ones(scene, fbo, colour_mask):
    def red_columns(skeletons, camera) -> np.ndarray:
        scene.render(fbo, SIZE, camera, skeletons)
        img = np.frombuffer(fbo.read(components=3), np.uint8).reshape(SIZE[1], SIZE[0], 3)
        return np.flatnonzero(colour_mask(img, RED.color).any(axis=0))

    rng = np.random.default_rng(1)
    big = rng.normal(scale=40.0, size=(300, 3)) + np.array([0.0, 90.0, 0.0])
    parents = np.r_[-1, np.arange(299)]
    skeletons = [(big + np.array([dx, 0.0, 0.0]), parents, RED) for dx in (-100.0, 0.0, 100.0)]
    wide = red_columns(skeletons, side_camera(distance=900.0))
    one = red_columns(skeletons[1:2], side_camera(distance=900.0))
    assert one.size > 20 and wide.min() < one.min() - 10 and wide.max() > one.max() + 10
    assert red_columns([], side_camera()).size == 0  # nothing at all is fine too
    lone_joint = [(np.zeros((1, 3)), np.array([-1]), RED)]  # a joint and no bone: a dot
    assert 0 < red_columns(lone_joint, side_camera()).size < 12


def test_shaders_load_by_name_and_unknown_names_list_known_ones(ctx):
    for name in SHADER_NAMES:
        load_program(ctx, name).release()
    with pytest.raises(KeyError, match="known shaders: backdrop, bones"):
        shader_source("nope")


def test_skeleton_shows_through_the_ground_seen_from_below(stick_figure, colour_mask):
    cam = OrbitCamera(target=np.array([0.0, 89.0, 0.0]), distance=400.0, yaw=0.3, pitch=-0.4)
    assert cam.eye[1] < 0.0
    img = render_image([(*stick_figure, RED)], size=SIZE, camera=cam)
    assert colour_mask(img, RED.color, tol=0.3)[60:180, 120:200].sum() >= 20


def test_capsule_mesh_is_closed_and_faces_outward():
    verts, tris = _capsule_mesh()
    stretched = verts[:, :3] + np.outer(verts[:, 3] * 2.0, [0.0, 0.0, 1.0])  # length-2 capsule
    v0, v1, v2 = (stretched[tris[:, k]] for k in range(3))
    volume = np.einsum("ij,ij->i", v0, np.cross(v1, v2)).sum() / 6.0
    exact = np.pi * 2.0 + 4.0 / 3.0 * np.pi
    assert 0.85 * exact < volume <= exact  # positive: counter-clockwise seen from outside


def _read(fbo) -> np.ndarray:
    return np.frombuffer(fbo.read(components=3), dtype=np.uint8).reshape(240, 320, 3).copy()


def test_an_unchanged_view_draws_its_cached_backdrop_to_the_same_pixels(scene, fbo):
    """The second frame of a view caches its ground and sky; every frame looks the same,
    feet through the floor hidden, footprints and ghosts included."""
    pose = np.array([[0, 90, 0], [0, 160, 0], [-12, -8, 0], [12, 0, 0], [0, 178, 0]], float)
    parents = np.array([-1, 0, 0, 0, 1])
    cam = OrbitCamera(target=np.array([0.0, 60.0, 0.0]), distance=260.0, yaw=0.3, pitch=0.35)
    ghost = (pose + np.array([40.0, 0.0, 0.0]), parents, SkeletonStyle.ghost())
    frame = [(pose, parents, RED), ghost]
    contacts = (np.array([[-12.0, 0.0, 0.0], [30.0, 0.0, 20.0]]), [0.1, 0.9, 0.2])
    shots = []
    for _ in range(3):
        scene.render(fbo, (320, 240), cam, frame, contacts=contacts)
        shots.append(_read(fbo))
        assert (scene._backdrop is not None) == (len(shots) > 1)
    np.testing.assert_array_equal(shots[1], shots[0])
    np.testing.assert_array_equal(shots[2], shots[0])
    cam.orbit(0.2, 0.0)  # a new view: drawn directly again, then cached anew
    scene.render(fbo, (320, 240), cam, frame, contacts=contacts)
    moved = _read(fbo)
    assert np.abs(moved.astype(int) - shots[0]).sum() > 1000
    scene.render(fbo, (320, 240), cam, frame, contacts=contacts)
    np.testing.assert_array_equal(_read(fbo), moved)


def test_an_unchanged_pose_is_not_rebuilt_and_a_changed_one_or_style_is(
    scene, fbo, stick_figure, monkeypatch
):
    """A slider drag redraws the same ghost every step: its instances stay in their buffer;
    a pose or a style that differs in any value is rebuilt and drawn as it is now."""
    import eqapp.render.scene as scene_module

    built = []
    real = scene_module.bone_instances
    monkeypatch.setattr(scene_module, "bone_instances", lambda *a: built.append(1) or real(*a))
    positions, parents = stick_figure
    cam = side_camera()

    def draw(pos, style=RED) -> np.ndarray:
        scene.render(fbo, SIZE, cam, [(pos, parents, style)])
        return np.frombuffer(fbo.read(components=3), np.uint8).copy()

    first = draw(positions)
    assert np.array_equal(draw(positions.copy()), first) and len(built) == 1
    moved = positions.copy()
    moved[4, 0] += 30.0  # the head only
    assert not np.array_equal(draw(moved), first) and len(built) == 2
    assert not np.array_equal(draw(moved, BLUE), draw(moved)) and len(built) == 4
    assert np.array_equal(draw(positions), first)


def test_an_animating_picture_caches_no_view_and_draws_the_same_pixels(scene, fbo):
    """During playback a view seen twice is a pause of the camera: nothing is cached (that
    cost a frame several passes), and the frame is the one a cached view draws."""
    pose = np.array([[0, 90, 0], [0, 160, 0], [-12, -8, 0], [12, 0, 0], [0, 178, 0]], float)
    parents = np.array([-1, 0, 0, 0, 1])
    cam = OrbitCamera(target=np.array([0.0, 60.0, 0.0]), distance=260.0, yaw=0.3, pitch=0.35)
    frame = [(pose, parents, RED)]
    shots = []
    for _ in range(3):
        scene.render(fbo, (320, 240), cam, frame, still=False)
        shots.append(_read(fbo))
        assert scene._backdrop is None
    for _ in range(2):  # still again: cached on its second frame, the same picture
        scene.render(fbo, (320, 240), cam, frame)
        np.testing.assert_array_equal(_read(fbo), shots[0])
    assert scene._backdrop is not None
    np.testing.assert_array_equal(shots[2], shots[0])
