"""Headless OpenGL rendering of floor plans: RGB, metric depth and per-pixel instance ids.

One EGL context per process (Mesa's software rasteriser when no GPU is present). A plan is uploaded
once with :meth:`Renderer.load`; each view then costs one draw of the scene plus one small draw per
target object into a strip of tiles, which gives each target's unoccluded in-view pixel count.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from activeview.utils.errors import UserError
from activeview.world.config import CameraConfig
from activeview.world.mesh import VERTEX_FLOATS, plan_vertices
from activeview.world.scene import FloorPlan

_VERTEX_SHADER = """
#version 330
uniform mat4 u_view_projection;
uniform mat4 u_view;
in vec3 in_position;
in vec3 in_normal;
in vec3 in_color;
in vec3 in_color2;
in vec3 in_material;  // pattern, pattern scale, instance id
out vec3 v_world;
out vec3 v_normal;
out vec3 v_color;
out vec3 v_color2;
out float v_view_depth;
flat out int v_pattern;
flat out float v_scale;
flat out int v_instance;
void main() {
    v_world = in_position;
    v_normal = in_normal;
    v_color = in_color;
    v_color2 = in_color2;
    v_pattern = int(in_material.x + 0.5);
    v_scale = in_material.y;
    v_instance = int(in_material.z + 0.5);
    v_view_depth = -(u_view * vec4(in_position, 1.0)).z;
    gl_Position = u_view_projection * vec4(in_position, 1.0);
}
"""

_FRAGMENT_SHADER = """
#version 330
uniform vec3 u_eye;
uniform vec3 u_light_direction;
uniform float u_ambient;
uniform float u_diffuse;
uniform vec3 u_lamp_position;
uniform float u_lamp_intensity;
uniform vec3 u_tint;
in vec3 v_world;
in vec3 v_normal;
in vec3 v_color;
in vec3 v_color2;
in float v_view_depth;
flat in int v_pattern;
flat in float v_scale;
flat in int v_instance;
layout(location = 0) out vec4 out_color;
layout(location = 1) out int out_instance;
layout(location = 2) out float out_depth;

float hash(vec3 p) {
    p = fract(p * 0.3183099 + 0.1);
    p *= 17.0;
    return fract(p.x * p.y * p.z * (p.x + p.y + p.z));
}

float value_noise(vec3 p) {
    vec3 i = floor(p);
    vec3 f = fract(p);
    f = f * f * (3.0 - 2.0 * f);
    return mix(mix(mix(hash(i), hash(i + vec3(1, 0, 0)), f.x),
                   mix(hash(i + vec3(0, 1, 0)), hash(i + vec3(1, 1, 0)), f.x), f.y),
               mix(mix(hash(i + vec3(0, 0, 1)), hash(i + vec3(1, 0, 1)), f.x),
                   mix(hash(i + vec3(0, 1, 1)), hash(i + vec3(1, 1, 1)), f.x), f.y), f.z);
}

vec3 albedo() {
    vec3 p = v_world * v_scale;
    if (v_pattern == 1) {  // stripes across the dominant horizontal direction
        float s = abs(v_normal.x) > abs(v_normal.y) ? p.y : p.x;
        return fract(s) < 0.5 ? v_color : v_color2;
    }
    if (v_pattern == 2) {
        return mod(floor(p.x) + floor(p.y) + floor(p.z), 2.0) < 1.0 ? v_color : v_color2;
    }
    if (v_pattern == 3) {
        return mix(v_color, v_color2, value_noise(p));
    }
    if (v_pattern == 4) {  // wood grain
        float grain = sin((p.x + p.y) * 6.0 + 4.0 * value_noise(p * 0.5));
        return mix(v_color, v_color2, 0.5 + 0.5 * grain);
    }
    return v_color;
}

void main() {
    vec3 normal = normalize(v_normal);
    vec3 to_eye = u_eye - v_world;
    if (dot(normal, to_eye) < 0.0) normal = -normal;
    vec3 color = albedo();
    if (v_pattern != 5) {
        vec3 to_lamp = u_lamp_position - v_world;
        float lamp = u_lamp_intensity * max(dot(normal, normalize(to_lamp)), 0.0)
                     / (1.0 + 0.08 * dot(to_lamp, to_lamp));
        float light = u_ambient + u_diffuse * max(dot(normal, u_light_direction), 0.0) + lamp;
        color = color * light * u_tint;
    }
    out_color = vec4(clamp(color, 0.0, 1.0), 1.0);
    out_instance = v_instance;
    out_depth = v_view_depth;
}
"""

_SILHOUETTE_SHADER = """
#version 330
layout(location = 0) out float out_mask;
void main() { out_mask = 1.0; }
"""


@dataclass(frozen=True)
class Views:
    """A batch of rendered views; ``unoccluded[i, k]`` counts target slot k's in-view pixels."""

    rgb: np.ndarray  # (N, H, W, 3) uint8
    depth: np.ndarray  # (N, H, W) float32 metres along the optical axis
    instance: np.ndarray  # (N, H, W) int32, 0 for room structure
    unoccluded: np.ndarray  # (N, S) int32


def look_at(eye: np.ndarray, forward: np.ndarray) -> np.ndarray:
    """World-to-camera matrix (OpenGL convention: camera looks down -z, z is world up)."""
    f = forward / np.linalg.norm(forward)
    s = np.cross(f, np.array([0.0, 0.0, 1.0]))
    s /= np.linalg.norm(s)
    u = np.cross(s, f)
    view = np.eye(4)
    view[0, :3], view[1, :3], view[2, :3] = s, u, -f
    view[:3, 3] = -view[:3, :3] @ eye
    return view


def perspective(fov_deg: float, near: float, far: float) -> np.ndarray:
    focal = 1.0 / np.tan(np.radians(fov_deg) / 2)
    projection = np.zeros((4, 4))
    projection[0, 0] = projection[1, 1] = focal
    projection[2, 2] = (far + near) / (near - far)
    projection[2, 3] = 2 * far * near / (near - far)
    projection[3, 2] = -1.0
    return projection


class RendererError(UserError):
    """The renderer cannot start here (no EGL, or views too large for it); the message says why."""


def _create_context():
    import moderngl

    # One rasteriser thread per process: builds parallelise over processes, and a single thread
    # keeps llvmpipe's output bit-for-bit reproducible.
    os.environ.setdefault("LP_NUM_THREADS", "0")
    try:
        return moderngl.create_context(standalone=True, backend="egl")
    except Exception as error:
        raise RendererError(
            f"cannot create a headless OpenGL (EGL) context: {error}; install the renderer's "
            "system libraries with `make system-deps` (Debian: libegl1 libegl-mesa0 "
            "libgl1-mesa-dri)"
        ) from None


def _check_size(ctx, resolution: int, max_targets: int) -> None:
    """The silhouette strip is ``resolution * max_targets`` pixels wide: it must fit a texture."""
    limit = int(ctx.info["GL_MAX_TEXTURE_SIZE"])
    if resolution * max_targets > limit:
        ctx.release()
        raise RendererError(
            f"camera.resolution {resolution} is too large for this OpenGL renderer (its "
            f"{max_targets} target tiles need {resolution * max_targets} px, the limit is "
            f"{limit}): set camera.resolution to at most {limit // max_targets // 16 * 16}"
        )


class Renderer:
    """Renders views of one loaded floor plan at a time."""

    def __init__(self, camera: CameraConfig, max_targets: int = 16):
        self.camera = camera
        self.max_targets = max_targets
        res = camera.resolution
        self._ctx = _create_context()
        ctx = self._ctx
        _check_size(ctx, res, max_targets)
        self._program = ctx.program(vertex_shader=_VERTEX_SHADER, fragment_shader=_FRAGMENT_SHADER)
        self._silhouette = ctx.program(
            vertex_shader=_VERTEX_SHADER, fragment_shader=_SILHOUETTE_SHADER
        )
        self._color = ctx.texture((res, res), 4, dtype="f1")
        self._instance = ctx.texture((res, res), 1, dtype="i4")
        self._depth = ctx.texture((res, res), 1, dtype="f4")
        self._fbo = ctx.framebuffer(
            color_attachments=[self._color, self._instance, self._depth],
            depth_attachment=ctx.depth_renderbuffer((res, res)),
        )
        self._tiles = ctx.framebuffer(
            color_attachments=[ctx.texture((res * max_targets, res), 1, dtype="f1")]
        )
        self._projection = perspective(camera.fov_deg, camera.near, camera.max_depth * 4)
        self._vao = self._silhouette_vao = self._vbo = None
        self._target_ranges = np.zeros((0, 2), dtype=np.int64)

    def load(self, plan: FloorPlan) -> None:
        vertices, ranges = plan_vertices(plan)
        n_targets = len(plan.targets)
        if n_targets > self.max_targets:
            raise ValueError(
                f"{plan.name} has {n_targets} targets, renderer holds {self.max_targets}"
            )
        self._release_scene()
        self._vbo = self._ctx.buffer(vertices.tobytes())
        layout = "3f 3f 3f 3f 3f"
        names = ["in_position", "in_normal", "in_color", "in_color2", "in_material"]
        self._vao = self._ctx.vertex_array(self._program, [(self._vbo, layout, *names)])
        self._silhouette_vao = self._ctx.vertex_array(
            self._silhouette, [(self._vbo, f"3f {(VERTEX_FLOATS - 3) * 4}x", "in_position")]
        )
        self._target_ranges = ranges[1 : n_targets + 1]
        light = plan.lighting
        self._program["u_light_direction"].value = light.direction
        self._program["u_ambient"].value = light.ambient
        self._program["u_diffuse"].value = light.diffuse
        self._program["u_lamp_position"].value = light.lamp_position
        self._program["u_lamp_intensity"].value = light.lamp_intensity
        self._program["u_tint"].value = light.tint

    def render(self, xy: np.ndarray, yaw: np.ndarray) -> Views:
        """Views from camera positions ``xy`` (N, 2) facing ``yaw`` (N,) radians."""
        if self._vao is None:
            raise RuntimeError("Renderer.render called before Renderer.load(plan)")
        xy = np.atleast_2d(np.asarray(xy, dtype=np.float64))
        yaw = np.atleast_1d(np.asarray(yaw, dtype=np.float64))
        res, n = self.camera.resolution, len(yaw)
        n_targets = len(self._target_ranges)
        rgb = np.empty((n, res, res, 3), dtype=np.uint8)
        depth = np.empty((n, res, res), dtype=np.float32)
        instance = np.empty((n, res, res), dtype=np.int32)
        unoccluded = np.zeros((n, n_targets), dtype=np.int32)
        pitch = np.radians(self.camera.pitch_deg)
        for i in range(n):
            eye = np.array([xy[i, 0], xy[i, 1], self.camera.height])
            forward = np.array(
                [np.cos(yaw[i]) * np.cos(pitch), np.sin(yaw[i]) * np.cos(pitch), np.sin(pitch)]
            )
            view = look_at(eye, forward)
            matrix = (self._projection @ view).astype("f4")
            for program in (self._program, self._silhouette):
                program["u_view_projection"].write(matrix.T.tobytes())
            self._program["u_view"].write(view.astype("f4").T.tobytes())
            self._program["u_eye"].value = tuple(eye)
            rgb[i], depth[i], instance[i] = self._draw_scene(res)
            if n_targets:
                unoccluded[i] = self._draw_silhouettes(res, n_targets)
        np.minimum(depth, self.camera.max_depth, out=depth)
        return Views(rgb, depth, instance, unoccluded)

    def _draw_scene(self, res: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        self._fbo.use()
        self._ctx.enable(self._ctx.DEPTH_TEST)
        self._fbo.clear(0.0, 0.0, 0.0, 1.0, depth=1.0)
        self._vao.render()
        color = np.frombuffer(self._fbo.read(components=3, attachment=0), np.uint8)
        ids = np.frombuffer(self._fbo.read(components=1, attachment=1, dtype="i4"), np.int32)
        z = np.frombuffer(self._fbo.read(components=1, attachment=2, dtype="f4"), np.float32)
        # OpenGL's first row is the bottom of the image.
        return (
            color.reshape(res, res, 3)[::-1],
            z.reshape(res, res)[::-1],
            ids.reshape(res, res)[::-1],
        )

    def _draw_silhouettes(self, res: int, n_targets: int) -> np.ndarray:
        self._tiles.use()
        self._ctx.disable(self._ctx.DEPTH_TEST)
        self._tiles.clear(0.0, 0.0, 0.0, 0.0)
        for slot, (first, count) in enumerate(self._target_ranges):
            self._tiles.viewport = (slot * res, 0, res, res)
            self._silhouette_vao.render(first=int(first), vertices=int(count))
        self._tiles.viewport = (0, 0, res * self.max_targets, res)
        mask = np.frombuffer(self._tiles.read(components=1, dtype="f1"), np.uint8)
        tiles = mask.reshape(res, self.max_targets, res)[:, :n_targets]
        return np.count_nonzero(tiles, axis=(0, 2)).astype(np.int32)

    def _release_scene(self) -> None:
        for resource in (self._vao, self._silhouette_vao, self._vbo):
            if resource is not None:
                resource.release()

    def close(self) -> None:
        self._release_scene()
        self._ctx.release()

    def __enter__(self) -> Renderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
