import numpy as np
import pytest

from eqapp.render import OrbitCamera, SkeletonStyle, render_image, write_png
from eqapp.render.offscreen import get_context

RED = SkeletonStyle(color=(0.9, 0.12, 0.1))


def test_context_is_cached_per_process():
    assert get_context() is get_context()


def test_image_is_top_row_first(stick_figure):
    img = render_image([(*stick_figure, RED)], size=(160, 120))
    top, bottom = img[0].astype(int), img[-1].astype(int)
    assert (top[:, 2] - top[:, 0]).mean() > 15  # blue sky on top
    assert (bottom[:, 2] - bottom[:, 0]).mean() < 15  # grey ground at the bottom


def test_head_is_above_the_feet_in_the_image(stick_figure, colour_mask):
    img = render_image([(*stick_figure, RED)], size=(320, 240))
    rows = np.flatnonzero(colour_mask(img, RED.color).any(axis=1))
    assert rows.min() < 80 and rows.max() > 160  # tall: head near the top, feet near the bottom
    assert (rows.max() - rows.min()) / 240 == pytest.approx(0.65, abs=0.12)


@pytest.mark.parametrize("samples", [0, 1, 4, 64])
def test_sample_counts_and_odd_sizes(stick_figure, colour_mask, samples):
    img = render_image([(*stick_figure, RED)], size=(333, 201), samples=samples)
    assert img.shape == (201, 333, 3)
    assert colour_mask(img, RED.color).sum() > 50


def test_explicit_camera_and_empty_scene():
    cam = OrbitCamera(target=np.array([0.0, 90.0, 0.0]), distance=300.0)
    img = render_image([], size=(64, 48), camera=cam)
    assert img.shape == (48, 64, 3) and img.min() > 40
    with pytest.raises(ValueError, match="size"):
        render_image([], size=(0, 10))


def test_render_to_png_round_trip(tmp_path, stick_figure, decode_png):
    img = render_image([(*stick_figure, RED)], size=(96, 64))
    write_png(tmp_path / "frame.png", img)
    np.testing.assert_array_equal(decode_png((tmp_path / "frame.png").read_bytes()), img)
