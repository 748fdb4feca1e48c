#version 330
// Background: a full-screen triangle at the far plane, coloured by the height of the view
// ray. Drawn after the ground with depth test LEQUAL, so it only shades where no ground is.
#include "eqapp_common"

#if defined VERTEX_SHADER

uniform vec3 right;     // camera basis, world space
uniform vec3 up;
uniform vec3 back;
uniform vec2 tan_half;  // tan of half the horizontal and vertical field of view
out vec3 v_dir;         // view ray, not normalised (linear in screen space, so exact)

void main() {
    vec2 p = vec2(float((gl_VertexID & 1) << 2) - 1.0, float((gl_VertexID & 2) << 1) - 1.0);
    v_dir = right * (p.x * tan_half.x) + up * (p.y * tan_half.y) - back;
    gl_Position = vec4(p, 1.0, 1.0);
}

#elif defined FRAGMENT_SHADER

in vec3 v_dir;
out vec4 f_color;

void main() {
    float height = clamp(v_dir.y * inversesqrt(dot(v_dir, v_dir)), 0.0, 1.0);
    f_color = vec4(mix(HORIZON, ZENITH, sqrt(height)), 1.0);  // sqrt: cheaper than pow
}

#endif
