#version 330
// Bones and joints as instanced capsules: one instance per bone (start, end, radius);
// a joint is a capsule of zero length, i.e. a sphere.
#include "eqapp_common"

#if defined VERTEX_SHADER

in vec3 in_pos;    // point of the unit sphere, local frame with z along the bone
in float in_end;   // 0: hemisphere at the start, 1: hemisphere at the end
in vec3 i_start;   // per instance, cm
in vec3 i_end;
in float i_radius;
in float i_tint;   // brightness factor (joints a little lighter than bones)
uniform mat4 vp;
out vec3 v_world;
out vec3 v_normal;
out float v_tint;

void main() {
    vec3 axis = i_end - i_start;
    float len = length(axis);
    vec3 z = len > 1e-6 ? axis / len : vec3(0.0, 1.0, 0.0);
    vec3 helper = abs(z.y) < 0.99 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0);
    vec3 x = normalize(cross(helper, z));
    vec3 y = cross(z, x);
    v_normal = mat3(x, y, z) * in_pos;
    v_world = mix(i_start, i_end, in_end) + i_radius * v_normal;
    v_tint = i_tint;
    gl_Position = vp * vec4(v_world, 1.0);
}

#elif defined FRAGMENT_SHADER

uniform vec4 color;     // rgb, alpha
uniform vec3 eye;
uniform vec3 to_light;  // unit vector towards the key light
in vec3 v_world;
in vec3 v_normal;
in float v_tint;
out vec4 f_color;

void main() {
    vec3 n = normalize(v_normal);
    vec3 to_eye = normalize(eye - v_world);
    vec3 base = min(color.rgb * v_tint, vec3(1.0));
    f_color = vec4(shade(base, n, to_eye, to_light), color.a);
}

#endif
