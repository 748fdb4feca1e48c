import itertools
import math

import numpy as np
import pytest

from eqapp.render import PITCH_LIMIT, OrbitCamera


def ndc(camera: OrbitCamera, points, aspect: float) -> np.ndarray:
    pts = np.c_[np.asarray(points, dtype=np.float64), np.ones(len(points))]
    clip = pts @ (camera.projection_matrix(aspect) @ camera.view_matrix()).T.astype(np.float64)
    assert np.all(clip[:, 3] > 0), "a point is behind the camera"
    return clip[:, :3] / clip[:, 3:]


FIGURE = np.array([[0, 0, 0], [0, 178, 0], [-25, 90, -10], [25, 90, 15], [0, 90, 0]], float)


def test_matrices_are_float32_4x4_and_look_at_the_target():
    cam = OrbitCamera(target=np.array([10.0, 90.0, -5.0]), distance=300.0)
    view = cam.view_matrix()
    assert view.dtype == np.float32 and view.shape == (4, 4)
    assert cam.projection_matrix(1.5).dtype == np.float32
    target_in_view = view.astype(np.float64) @ np.r_[cam.target, 1.0]
    np.testing.assert_allclose(target_in_view[:3], [0.0, 0.0, -300.0], atol=1e-3)


@pytest.mark.parametrize("aspect", [4 / 3, 16 / 9, 0.5, 3.0])
@pytest.mark.parametrize("yaw,pitch", [(0.0, 0.0), (1.0, 0.3), (-2.5, 1.2), (3.0, -0.6)])
def test_frame_puts_every_point_in_view(aspect, yaw, pitch):
    cam = OrbitCamera(yaw=yaw, pitch=pitch)
    cam.frame(FIGURE, aspect=aspect)
    p = ndc(cam, FIGURE, aspect)
    assert np.all(np.abs(p[:, :2]) < 1.0)


def test_frame_fills_about_two_thirds_of_the_height():
    cam = OrbitCamera(yaw=0.0, pitch=0.0)
    cam.frame(FIGURE, aspect=16 / 9)
    y = ndc(cam, FIGURE, 16 / 9)[:, 1]
    assert 0.55 <= (y.max() - y.min()) / 2.0 <= 0.75


def test_a_box_smaller_than_least_is_framed_as_least_wide():
    point = np.array([[3.0, 40.0, -2.0]])
    cam = OrbitCamera(yaw=0.4, pitch=0.2)
    cam.frame(point, aspect=16 / 9, least=140.0)
    np.testing.assert_allclose(cam.target, point[0])
    half = 140.0 / (2.0 * math.sqrt(3.0))
    box = point + half * np.array(list(itertools.product((-1.0, 1.0), repeat=3)))
    y = ndc(cam, box, 16 / 9)[:, 1]
    assert 0.6 <= np.abs(y).max() <= 0.7  # the grown box fills the view as a real one would
    fig = OrbitCamera(yaw=0.4, pitch=0.2)
    fig.frame(FIGURE, aspect=16 / 9)
    grown = OrbitCamera(yaw=0.4, pitch=0.2)
    grown.frame(FIGURE, aspect=16 / 9, least=10.0)  # smaller than the figure: no change
    assert grown.distance == fig.distance


def test_frame_works_far_from_the_origin_and_ignores_nan():
    pts = np.vstack([FIGURE + np.array([5000.0, 0.0, -3000.0]), [[np.nan, 0.0, 0.0]]])
    cam = OrbitCamera()
    cam.frame(pts, aspect=1.0)
    assert np.all(np.abs(ndc(cam, pts[:-1], 1.0)[:, :2]) < 1.0)


def test_orbit_clamps_pitch_and_never_flips():
    cam = OrbitCamera()
    cam.orbit(0.0, 10.0)
    assert cam.pitch == pytest.approx(PITCH_LIMIT)
    cam.orbit(0.0, -20.0)
    assert cam.pitch == pytest.approx(-PITCH_LIMIT)
    head, feet = [0.0, 178.0, 0.0], [0.0, 0.0, 0.0]
    for yaw in np.linspace(-math.pi, math.pi, 9):
        for pitch in np.linspace(-PITCH_LIMIT, PITCH_LIMIT, 11):
            cam = OrbitCamera(target=np.array([0.0, 89.0, 0.0]), distance=400.0)
            cam.orbit(yaw - cam.yaw, pitch - cam.pitch)
            y_head, y_feet = ndc(cam, [head, feet], 1.0)[:, 1]
            assert y_head > y_feet, (yaw, pitch)


def test_square_stays_square_in_a_wide_viewport():
    cam = OrbitCamera(target=np.zeros(3), distance=500.0, yaw=0.0, pitch=0.0)
    square = np.array([[-50, -50, 0], [50, -50, 0], [50, 50, 0], [-50, 50, 0]], float)
    w, h = 1280, 360
    p = ndc(cam, square, w / h)
    width_px = (p[:, 0].max() - p[:, 0].min()) * w / 2
    height_px = (p[:, 1].max() - p[:, 1].min()) * h / 2
    assert width_px / height_px == pytest.approx(1.0, rel=0.02)


def test_pan_moves_in_the_screen_plane_scaled_by_distance():
    cam = OrbitCamera(target=np.zeros(3), distance=100.0, yaw=0.0, pitch=0.0, fov_y=90.0)
    cam.pan(0.5, 0.0)
    np.testing.assert_allclose(cam.target, [100.0, 0.0, 0.0], atol=1e-9)  # half of 2*d*tan(45)
    cam.pan(0.0, -0.25)
    np.testing.assert_allclose(cam.target, [100.0, -50.0, 0.0], atol=1e-9)


def test_zoom_divides_the_distance_and_rejects_nonsense():
    cam = OrbitCamera(distance=400.0)
    cam.zoom(2.0)
    assert cam.distance == pytest.approx(200.0)
    cam.zoom(0.5)
    assert cam.distance == pytest.approx(400.0)
    with pytest.raises(ValueError, match="zoom factor"):
        cam.zoom(0.0)
