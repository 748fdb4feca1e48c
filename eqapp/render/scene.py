"""The 3-D scene: sky, ground grid, contact anchors and skeletons drawn as solid capsules.

Glossary
    J          number of joints of a skeleton
    positions  (J, 3) joint positions in cm, world Y-up
    parents    (J,) parent joint index, -1 for a root
    instance   one row of the capsule instance buffer: start (3), end (3), radius, tint
    ghost      a skeleton whose style has alpha < 1: blended, drawn after the opaque ones,
               without writing depth

The scene knows no window: it draws into whatever framebuffer it is given (an offscreen one,
or the one a Qt widget detects). Programs, meshes and buffers are built once in ``__init__``;
a new pose costs one small buffer write per skeleton.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources

import moderngl
import numpy as np

from eqapp.render.camera import OrbitCamera, gl_bytes

__all__ = [
    "SHADER_NAMES",
    "SkeletonScene",
    "SkeletonStyle",
    "bone_instances",
    "load_program",
    "shader_source",
]

SHADER_NAMES = ("backdrop", "bones", "contacts", "ground", "sky")
_INCLUDE_NAMES = ("common",)
_MIN_BONE_LENGTH = 1e-4  # cm: shorter bones are skipped
_INSTANCE_FLOATS = 8
_GROUND_ALPHA_BELOW = 0.35
_JOINT_TINT = 1.2
DEFAULT_CONTACT_COLOR = (0.10, 0.70, 0.45)


# -- shaders --------------------------------------------------------------------------------
def shader_source(name: str) -> str:
    """Text of ``eqapp/render/shaders/<name>.glsl``; unknown names list the known ones."""
    known = SHADER_NAMES + _INCLUDE_NAMES
    if name not in known:
        raise KeyError(f"no shader named {name!r}; known shaders: {', '.join(sorted(known))}")
    return resources.files("eqapp.render").joinpath("shaders", f"{name}.glsl").read_text("utf-8")


def _stage(source: str, define: str) -> str:
    """Insert ``#define <define>`` after the ``#version`` line of a one-file program."""
    version, _, body = source.partition("\n")
    return f"{version}\n#define {define}\n{body}"


def load_program(ctx: moderngl.Context, name: str) -> moderngl.Program:
    """Compile the one-file program ``<name>.glsl`` (stages split by ``#if defined``)."""
    for include in _INCLUDE_NAMES:
        ctx.includes[f"eqapp_{include}"] = shader_source(include)
    source = shader_source(name)
    return ctx.program(
        vertex_shader=_stage(source, "VERTEX_SHADER"),
        fragment_shader=_stage(source, "FRAGMENT_SHADER"),
    )


# Colour blends "over"; alpha accumulates towards 1, so a window that composites the GL
# surface by its alpha (QOpenGLWidget does) never shows holes where a ghost was drawn.
_BLEND_OVER = (
    moderngl.SRC_ALPHA,
    moderngl.ONE_MINUS_SRC_ALPHA,
    moderngl.ONE,
    moderngl.ONE_MINUS_SRC_ALPHA,
)


# -- styles and instance data -----------------------------------------------------------------
LEAST_VIEW_JOINTS = 12  # joint diameters along the smallest framed box's diagonal


@dataclass(frozen=True)
class SkeletonStyle:
    """How one skeleton looks: ``color`` rgb in 0..1, ``alpha`` < 1 makes it a ghost.

    ``bone_radius`` is in cm; joints are spheres ``joint_scale`` times as wide as the bones.
    """

    color: tuple[float, float, float] = (0.95, 0.55, 0.18)
    alpha: float = 1.0
    bone_radius: float = 2.2
    joint_scale: float = 1.6

    @property
    def least_view(self) -> float:
        """The smallest box the camera frames (cm): a skeleton with no extent, one joint
        or all its joints at one place, shows as a sphere a few percent of the view wide."""
        return LEAST_VIEW_JOINTS * 2.0 * self.bone_radius * self.joint_scale

    @classmethod
    def ghost(cls, color=(0.30, 0.62, 1.0), alpha: float = 0.4, **kwargs) -> SkeletonStyle:
        """A translucent style for the original clip drawn beside or over the edit."""
        return cls(color=color, alpha=alpha, **kwargs)

    @property
    def is_ghost(self) -> bool:
        return self.alpha < 1.0


def bone_instances(
    positions: np.ndarray, parents: np.ndarray, style: SkeletonStyle = SkeletonStyle()
) -> np.ndarray:
    """Capsule instances (N, 8) float32 of a pose: first the bones, then the joints.

    Each row is start (3), end (3), radius, tint. Zero-length bones and joints that are not
    finite are skipped. A joint is a capsule whose start equals its end.
    """
    pos = np.asarray(positions, dtype=np.float32)
    par = np.asarray(parents, dtype=np.intp)
    if pos.ndim != 2 or pos.shape[1] != 3 or par.shape != (len(pos),):
        raise ValueError(
            f"positions must be (J, 3) and parents (J,), got {pos.shape} and {par.shape}"
        )
    if np.any(par >= len(pos)) or np.any(par < -1):
        raise ValueError(f"parents must lie in [-1, {len(pos) - 1}]")
    child = np.flatnonzero(par >= 0)
    start, end = pos[par[child]], pos[child]
    keep = np.linalg.norm(end - start, axis=1) > _MIN_BONE_LENGTH
    keep &= np.all(np.isfinite(start), axis=1) & np.all(np.isfinite(end), axis=1)
    joints = pos[np.all(np.isfinite(pos), axis=1)]
    n_bones = int(keep.sum())
    out = np.empty((n_bones + len(joints), _INSTANCE_FLOATS), dtype=np.float32)
    out[:n_bones, 0:3], out[:n_bones, 3:6] = start[keep], end[keep]
    out[:n_bones, 6], out[:n_bones, 7] = style.bone_radius, 1.0
    out[n_bones:, 0:3] = out[n_bones:, 3:6] = joints
    out[n_bones:, 6], out[n_bones:, 7] = style.bone_radius * style.joint_scale, _JOINT_TINT
    return out


def _capsule_mesh(segments: int = 10, rings: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Unit capsule: vertices (V, 4) = unit-sphere point + end flag, triangles (T, 3) CCW out.

    The default has 140 triangles: llvmpipe sets up every one of them for every bone and
    joint, and 216 (12 × 4) looked no rounder at the bones' size on screen."""
    theta = np.concatenate(
        [np.linspace(-np.pi / 2, 0, rings + 1), np.linspace(0, np.pi / 2, rings + 1)]
    )
    end = np.repeat([0.0, 1.0], rings + 1)
    phi = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    sphere = np.stack([np.cos(t) * np.cos(p), np.cos(t) * np.sin(p), np.sin(t)], axis=-1)
    verts = np.concatenate([sphere, np.broadcast_to(end[:, None, None], (*t.shape, 1))], axis=-1)
    verts = verts.reshape(-1, 4).astype(np.float32)
    idx = np.arange(len(theta) * segments).reshape(len(theta), segments)
    a, b = idx[:-1], np.roll(idx[:-1], -1, axis=1)
    c, d = idx[1:], np.roll(idx[1:], -1, axis=1)
    tris = np.concatenate(
        [np.stack([a, b, d], -1).reshape(-1, 3), np.stack([a, d, c], -1).reshape(-1, 3)]
    )
    # Orient every triangle outward on a stretched capsule (length 2) and drop degenerate ones.
    stretched = verts[:, :3] + np.outer(verts[:, 3] * 2.0, [0.0, 0.0, 1.0])
    v0, v1, v2 = stretched[tris[:, 0]], stretched[tris[:, 1]], stretched[tris[:, 2]]
    normal = np.cross(v1 - v0, v2 - v0)
    centroid = (v0 + v1 + v2) / 3.0
    axis_point = np.zeros_like(centroid)
    axis_point[:, 2] = np.clip(centroid[:, 2], 0.0, 2.0)
    outward = np.einsum("ij,ij->i", normal, centroid - axis_point)
    tris = np.where((outward < 0)[:, None], tris[:, [0, 2, 1]], tris)
    tris = tris[np.linalg.norm(normal, axis=1) > 1e-9]
    return verts, tris.astype(np.int32)


def _contact_rows(contacts, default_color=DEFAULT_CONTACT_COLOR) -> np.ndarray:
    """Contact instances (N, 7) float32: centre (3), rgba (4).

    ``contacts`` is an (N, 3) array of points, or a pair (points, colors) with colors one rgb
    or rgba for all, or (N, 3) / (N, 4) per point.
    """
    colors = None
    if isinstance(contacts, tuple | list) and len(contacts) == 2 and not np.isscalar(contacts[0]):
        first = np.asarray(contacts[0], dtype=np.float32)
        if first.ndim == 2:
            contacts, colors = contacts
    points = np.asarray(contacts, dtype=np.float32).reshape(-1, 3)
    rows = np.empty((len(points), 7), dtype=np.float32)
    rows[:, :3] = points
    rows[:, 6] = 1.0
    col = np.asarray(default_color if colors is None else colors, dtype=np.float32)
    if col.ndim == 1:
        col = np.broadcast_to(col, (len(points), len(col)))
    if col.shape[0] != len(points) or col.shape[1] not in (3, 4):
        raise ValueError(
            f"contact colors must be rgb/rgba or ({len(points)}, 3|4), got {col.shape}"
        )
    rows[:, 3 : 3 + col.shape[1]] = col
    return rows[np.all(np.isfinite(points), axis=1)]


# -- the scene ------------------------------------------------------------------------------
@dataclass
class _Slot:
    """Instance buffer and VAO for one skeleton; grows when a pose needs more instances."""

    buffer: moderngl.Buffer
    vao: moderngl.VertexArray
    capacity: int
    #: what the buffer holds: (pose bytes, parents bytes, style) and its instance count; a
    #: slider drag redraws the same ghost every step, which then costs no rebuild or upload
    drawn: tuple | None = None
    count: int = 0


Skeleton = tuple[np.ndarray, np.ndarray, SkeletonStyle]


@dataclass
class _Backdrop:
    """Ground and sky of one view, drawn once: ``key`` is the view (size, matrices, ground)."""

    key: tuple
    size: tuple[int, int]
    color: moderngl.Texture
    depth: moderngl.Renderbuffer
    framebuffer: moderngl.Framebuffer


class SkeletonScene:
    """Draws skeletons, ground grid, sky and contact anchors with one moderngl context."""

    def __init__(
        self,
        ctx: moderngl.Context,
        *,
        grid_minor: float = 25.0,
        grid_major: float = 100.0,
        contact_radius: float = 7.0,
    ) -> None:
        self.ctx = ctx
        self.grid_minor, self.grid_major = grid_minor, grid_major
        self.contact_radius = contact_radius
        self._progs = {name: load_program(ctx, name) for name in SHADER_NAMES}
        self._sky_vao = ctx.vertex_array(self._progs["sky"], [])
        self._ground_vao = ctx.vertex_array(self._progs["ground"], [])
        verts, tris = _capsule_mesh()
        self._mesh_vbo = ctx.buffer(verts.tobytes())
        self._mesh_ibo = ctx.buffer(tris.tobytes())
        self._slots: list[_Slot] = []
        self._contact_capacity = 64
        self._contact_buf = ctx.buffer(reserve=self._contact_capacity * 28, dynamic=True)
        self._contact_vao = self._make_contact_vao()
        self._backdrop_vao = ctx.vertex_array(self._progs["backdrop"], [])
        self._backdrop: _Backdrop | None = None
        self._last_view: tuple | None = None

    # -- resources ---------------------------------------------------------------------------
    def _make_contact_vao(self) -> moderngl.VertexArray:
        content = [(self._contact_buf, "3f 4f/i", "i_center", "i_color")]
        return self.ctx.vertex_array(self._progs["contacts"], content)

    def _make_slot(self, capacity: int) -> _Slot:
        buf = self.ctx.buffer(reserve=capacity * _INSTANCE_FLOATS * 4, dynamic=True)
        content = [
            (self._mesh_vbo, "3f 1f", "in_pos", "in_end"),
            (buf, "3f 3f 1f 1f/i", "i_start", "i_end", "i_radius", "i_tint"),
        ]
        vao = self.ctx.vertex_array(
            self._progs["bones"], content, index_buffer=self._mesh_ibo, index_element_size=4
        )
        return _Slot(buf, vao, capacity)

    def _slot(self, index: int, n: int) -> _Slot:
        while len(self._slots) <= index:
            self._slots.append(self._make_slot(max(n, 128)))
        slot = self._slots[index]
        if slot.capacity < n:
            slot.vao.release()
            slot.buffer.release()
            slot = self._slots[index] = self._make_slot(max(n, 2 * slot.capacity))
        return slot

    def release(self) -> None:
        """Free every GL object the scene made (the context itself is the caller's)."""
        for slot in self._slots:
            slot.vao.release()
            slot.buffer.release()
        self._slots.clear()
        self._drop_backdrop()
        owned = [self._sky_vao, self._ground_vao, self._contact_vao, self._contact_buf]
        owned.append(self._backdrop_vao)
        for obj in [*owned, self._mesh_vbo, self._mesh_ibo, *self._progs.values()]:
            obj.release()
        self._progs.clear()

    # -- drawing -----------------------------------------------------------------------------
    def render(
        self,
        fbo: moderngl.Framebuffer,
        viewport_size: tuple[int, int],
        camera: OrbitCamera,
        skeletons: Sequence[Skeleton],
        contacts=None,
        ground_height: float = 0.0,
        still: bool = True,
    ) -> None:
        """Draw one frame into ``fbo`` over a (w, h) viewport in pixels.

        ``skeletons`` is a list of (positions (J, 3) cm, parents (J,), SkeletonStyle); opaque
        ones are drawn first, then ghosts (alpha < 1) blended without depth writes.
        ``contacts``: None, (N, 3) points, or (points, colors); drawn as discs on the ground
        below each point. ``still``: False while the picture animates (playback), where a
        view seen twice is a pause of the camera, not a view to cache: building the cache
        then made one frame several passes long (playback's longest stall, 28-42 ms).
        """
        w, h = (max(int(v), 1) for v in viewport_size)
        ctx = self.ctx
        fbo.use()
        ctx.viewport = (0, 0, w, h)
        fbo.depth_mask = True
        # Depth only: the sky and the ground cover every pixel, so clearing the colour too
        # would be one more full-screen pass on a software rasteriser.
        fbo.color_mask = (False, False, False, False)
        ctx.clear(*_SKY_CLEAR, depth=1.0)
        fbo.color_mask = (True, True, True, True)
        fbo.use()  # moderngl applies a framebuffer's colour mask when it is bound
        view, proj = camera.view_matrix(), camera.projection_matrix(w / h)
        vp = proj @ view
        height = float(ground_height)
        from_below = camera.eye[1] < height
        opaque = [s for s in skeletons if not s[2].is_ghost]
        ghosts = [s for s in skeletons if s[2].is_ghost]
        view_key = (w, h, gl_bytes(vp), tuple(camera.target), camera.distance, height)
        if not from_below and still and self._backdrop_ready(view_key, vp, camera, height):
            self._draw_backdrop(fbo, vp, camera, height)
            # After the ground's depth, not before it: ties go to the bones, as when they
            # were drawn first.
            ctx.depth_func = "<="
            self._draw_skeletons(fbo, vp, camera, opaque)
            ctx.depth_func = "<"
            if contacts is not None:
                self._draw_contacts(fbo, vp, camera, contacts, height)
        elif not from_below:
            # Opaque bones first: the ground and sky behind them then fail the depth test
            # before they are shaded.
            self._draw_skeletons(fbo, vp, camera, opaque)
            self._draw_ground(fbo, vp, camera, height, alpha=1.0)
            self._draw_sky(camera, (w, h))
            if contacts is not None:
                self._draw_contacts(fbo, vp, camera, contacts, height)
        else:
            self._draw_sky(camera, (w, h))
            if contacts is not None:
                self._draw_contacts(fbo, vp, camera, contacts, height)
            self._draw_skeletons(fbo, vp, camera, opaque)
        self._draw_skeletons(fbo, vp, camera, ghosts, first_slot=len(opaque))
        if from_below:
            self._draw_ground(fbo, vp, camera, height, alpha=_GROUND_ALPHA_BELOW)

    # -- the backdrop of an unchanged view ---------------------------------------------------
    def _backdrop_ready(self, key: tuple, vp, camera: OrbitCamera, height: float) -> bool:
        """True when the ground and sky of this view are cached (made on the second frame in
        a row with the same view: a slider drag repaints the same view, playback following
        the root a new one each frame, and there a cache would only cost)."""
        last, self._last_view = self._last_view, key
        if self._backdrop is not None and self._backdrop.key == key:
            return True
        if key != last:
            return False
        w, h = key[0], key[1]
        if self._backdrop is None or self._backdrop.size != (w, h):
            self._drop_backdrop()
            color = self.ctx.texture((w, h), 4)
            depth = self.ctx.depth_renderbuffer((w, h))
            target = self.ctx.framebuffer(color_attachments=[color], depth_attachment=depth)
            self._backdrop = _Backdrop(key, (w, h), color, depth, target)
        backdrop = self._backdrop
        backdrop.key = key
        target = backdrop.framebuffer
        target.use()
        self.ctx.viewport = (0, 0, w, h)
        target.depth_mask = True
        target.clear(*_SKY_CLEAR, depth=1.0)
        self._draw_ground(target, vp, camera, height, alpha=1.0)
        self._draw_sky(camera, (w, h))
        return True

    def _draw_backdrop(self, fbo, vp, camera: OrbitCamera, height: float) -> None:
        """The cached ground and sky copied in, then the ground's depth drawn (colour
        masked: no shading) so the skeletons still hide behind it."""
        assert self._backdrop is not None  # _backdrop_ready said so
        fbo.use()
        self.ctx.enable_only(moderngl.NOTHING)
        self._backdrop.color.use(0)
        self._progs["backdrop"]["image"].value = 0
        self._backdrop_vao.render(moderngl.TRIANGLES, vertices=3)
        fbo.color_mask = (False, False, False, False)
        fbo.use()
        self._draw_ground(fbo, vp, camera, height, alpha=1.0)
        fbo.color_mask = (True, True, True, True)
        fbo.use()

    def _drop_backdrop(self) -> None:
        if self._backdrop is not None:
            for obj in (self._backdrop.framebuffer, self._backdrop.color, self._backdrop.depth):
                obj.release()
        self._backdrop = None

    def _draw_sky(self, camera: OrbitCamera, size: tuple[int, int]) -> None:
        prog = self._progs["sky"]
        right, up, back = camera.basis()
        w, h = size
        tan_y = math.tan(math.radians(camera.fov_y) / 2.0)
        tan_x = tan_y * w / h
        prog["ray_y"].value = (float(right[1] * tan_x), float(up[1] * tan_y), float(-back[1]))
        prog["tan_half"].value = (tan_x, tan_y)
        prog["inv_size"].value = (2.0 / w, 2.0 / h)
        self.ctx.enable_only(moderngl.DEPTH_TEST)
        self.ctx.depth_func = "<="
        self._sky_vao.render(moderngl.TRIANGLES, vertices=3)
        self.ctx.depth_func = "<"

    def _draw_ground(self, fbo, vp, camera: OrbitCamera, height: float, alpha: float) -> None:
        prog = self._progs["ground"]
        d = camera.distance
        half = max(5000.0, 15.0 * d)
        fog_end = half - d
        values = {
            "center": (float(camera.target[0]), float(camera.target[2])),
            "half_size": half,
            "height": height,
            "eye": tuple(float(v) for v in camera.eye),
            "minor_spacing": self.grid_minor,
            "major_spacing": self.grid_major,
            "fog_range": (0.25 * fog_end, fog_end),
            "line_fade": (1.2 * d + 300.0, 4.0 * d + 1500.0),
            "alpha": alpha,
        }
        prog["vp"].write(gl_bytes(vp))
        for name, value in values.items():
            prog[name].value = value
        if alpha < 1.0:
            self.ctx.enable_only(moderngl.DEPTH_TEST | moderngl.BLEND)
            self.ctx.blend_func = _BLEND_OVER
            fbo.depth_mask = False
        else:
            self.ctx.enable_only(moderngl.DEPTH_TEST)
        self._ground_vao.render(moderngl.TRIANGLE_STRIP, vertices=4)
        fbo.depth_mask = True

    def _draw_contacts(self, fbo, vp, camera: OrbitCamera, contacts, height: float) -> None:
        rows = _contact_rows(contacts)
        if len(rows) == 0:
            return
        if len(rows) > self._contact_capacity:
            self._contact_vao.release()
            self._contact_buf.release()
            self._contact_capacity = max(len(rows), 2 * self._contact_capacity)
            self._contact_buf = self.ctx.buffer(reserve=self._contact_capacity * 28, dynamic=True)
            self._contact_vao = self._make_contact_vao()
        self._contact_buf.write(rows.tobytes())
        prog = self._progs["contacts"]
        prog["vp"].write(gl_bytes(vp))
        prog["radius"].value = self.contact_radius
        prog["height"].value = height + max(0.2, 0.001 * camera.distance)
        self.ctx.enable_only(moderngl.DEPTH_TEST | moderngl.BLEND)
        self.ctx.blend_func = _BLEND_OVER
        fbo.depth_mask = False
        self._contact_vao.render(moderngl.TRIANGLE_STRIP, vertices=4, instances=len(rows))
        fbo.depth_mask = True

    def _draw_skeletons(
        self, fbo, vp, camera: OrbitCamera, skeletons: Sequence[Skeleton], first_slot: int = 0
    ) -> None:
        if not skeletons:
            return
        prog = self._progs["bones"]
        right, up, back = camera.basis()
        light = 0.45 * right + 0.75 * up + 0.5 * back
        prog["vp"].write(gl_bytes(vp))
        prog["eye"].value = tuple(float(v) for v in camera.eye)
        prog["to_light"].value = tuple(float(v) for v in light / np.linalg.norm(light))
        for slot_index, (positions, parents, style) in enumerate(skeletons, start=first_slot):
            slot = self._filled_slot(slot_index, positions, parents, style)
            if slot is None:
                continue
            prog["color"].value = (*(float(c) for c in style.color), float(style.alpha))
            if style.is_ghost:
                self.ctx.enable_only(moderngl.DEPTH_TEST | moderngl.CULL_FACE | moderngl.BLEND)
                self.ctx.blend_func = _BLEND_OVER
                fbo.depth_mask = False
            else:
                self.ctx.enable_only(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
                fbo.depth_mask = True
            slot.vao.render(moderngl.TRIANGLES, instances=slot.count)
        fbo.depth_mask = True

    def _filled_slot(self, index: int, positions, parents, style) -> _Slot | None:
        """Slot ``index`` holding this pose's instances (None: nothing to draw)."""
        key = (np.ascontiguousarray(positions).tobytes(), np.asarray(parents).tobytes(), style)
        if index < len(self._slots) and self._slots[index].drawn == key:
            return self._slots[index]
        rows = bone_instances(positions, parents, style)
        if len(rows) == 0:
            return None
        slot = self._slot(index, len(rows))
        slot.buffer.write(rows.tobytes())
        slot.drawn, slot.count = key, len(rows)
        return slot


_SKY_CLEAR = (0.80, 0.83, 0.87, 1.0)
