"""The headless EGL context is current only inside ``headless()``: left current, it stops a Qt
window in the same process from making its own context current. (Outside tests/render, whose
fixtures hold the context current for every test.)"""

from __future__ import annotations

import numpy as np

from eqapp.render import SkeletonStyle, headless, render_image

STICK = (np.array([[0, 90, 0], [0, 160, 0], [0, 0, 0.0]]), np.array([-1, 0, 0]), SkeletonStyle())


def _current_egl_context():
    import ctypes

    egl = ctypes.CDLL("libEGL.so.1")
    egl.eglGetCurrentContext.restype = ctypes.c_void_p
    return egl.eglGetCurrentContext()


def test_the_headless_context_is_current_only_inside_headless():
    render_image([STICK], size=(32, 24))
    assert _current_egl_context() is None
    with headless() as ctx:
        assert _current_egl_context() is not None
        with headless() as inner:  # nested blocks do not release the outer one
            assert inner is ctx
        assert _current_egl_context() is not None
        render_image([STICK], size=(32, 24))
        assert _current_egl_context() is not None
    assert _current_egl_context() is None
