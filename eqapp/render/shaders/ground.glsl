#version 330
// Ground plane with an anti-aliased grid (minor and major lines) fading into the horizon.
// Seen from below it is drawn last, translucent, so the skeleton shows through.
#include "eqapp_common"

#if defined VERTEX_SHADER

uniform mat4 vp;
uniform vec2 center;      // xz of the plane's centre
uniform float half_size;  // cm
uniform float height;     // cm
out vec3 v_world;

void main() {
    vec2 c = vec2(float(gl_VertexID & 1), float(gl_VertexID >> 1)) * 2.0 - 1.0;
    v_world = vec3(center.x + c.x * half_size, height, center.y + c.y * half_size);
    gl_Position = vp * vec4(v_world, 1.0);
}

#elif defined FRAGMENT_SHADER

uniform vec3 eye;
uniform float minor_spacing;  // cm
uniform float major_spacing;  // cm
uniform vec2 fog_range;       // distance from the eye where the fog starts and is complete
uniform vec2 line_fade;       // distance from the eye where grid lines start and finish fading
uniform float alpha;          // 1 seen from above; translucent seen from below
in vec3 v_world;
out vec4 f_color;

// Coverage (0..1) of grid lines `spacing` apart and about `width` pixels wide; `dp` is
// fwidth(p), taken once for both grids.
float grid(vec2 p, vec2 dp, float spacing, float width) {
    vec2 q = p / spacing;
    vec2 d = dp / spacing;
    vec2 px = abs(fract(q - 0.5) - 0.5) / max(d, vec2(1e-6));
    float cover = clamp(0.5 * width + 0.5 - min(px.x, px.y), 0.0, 1.0);
    return cover * (1.0 - smoothstep(0.08, 0.3, max(d.x, d.y)));  // no moire when cells shrink
}

void main() {
    float dist = distance(v_world, eye);
    float lines = 1.0 - smoothstep(line_fade.x, line_fade.y, dist);
    vec3 color = GROUND;
    vec2 dp = fwidth(v_world.xz);
    color = mix(color, GRID_MINOR, grid(v_world.xz, dp, minor_spacing, 1.0) * lines);
    color = mix(color, GRID_MAJOR, grid(v_world.xz, dp, major_spacing, 1.5) * lines);
    color = mix(color, HORIZON, smoothstep(fog_range.x, fog_range.y, dist));
    f_color = vec4(color, alpha);
}

#endif
