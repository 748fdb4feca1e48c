#version 330
// Background: a full-screen triangle coloured by the height of the view ray.
#include "eqapp_common"

#if defined VERTEX_SHADER

out vec2 v_ndc;

void main() {
    vec2 p = vec2(float((gl_VertexID & 1) << 2) - 1.0, float((gl_VertexID & 2) << 1) - 1.0);
    v_ndc = p;
    gl_Position = vec4(p, 0.0, 1.0);
}

#elif defined FRAGMENT_SHADER

uniform mat4 inv_vp;
in vec2 v_ndc;
out vec4 f_color;

void main() {
    vec4 a = inv_vp * vec4(v_ndc, -1.0, 1.0);
    vec4 b = inv_vp * vec4(v_ndc, 1.0, 1.0);
    vec3 dir = normalize(b.xyz / b.w - a.xyz / a.w);
    float up = clamp(dir.y, 0.0, 1.0);
    f_color = vec4(mix(HORIZON, ZENITH, pow(up, 0.55)), 1.0);
}

#endif
