#version 330
// Background: a full-screen triangle at the far plane, coloured by the height of the view
// ray. Drawn after the ground with depth test LEQUAL, so it only shades where no ground is.
// The ray is rebuilt from gl_FragCoord: no varyings to interpolate per pixel.
#include "eqapp_common"

#if defined VERTEX_SHADER

void main() {
    vec2 p = vec2(float((gl_VertexID & 1) << 2) - 1.0, float((gl_VertexID & 2) << 1) - 1.0);
    gl_Position = vec4(p, 1.0, 1.0);
}

#elif defined FRAGMENT_SHADER

// The world-y of the camera basis times the tan of the half field of view, and the
// pixel-to-NDC scale: ray.y = dot(ray_y, (ndc.x, ndc.y, 1)).
uniform vec3 ray_y;        // (right.y * tan_x, up.y * tan_y, -back.y)
uniform vec2 tan_half;     // tan of half the horizontal and vertical field of view
uniform vec2 inv_size;     // 2 / viewport size in pixels
out vec4 f_color;

void main() {
    vec2 ndc = gl_FragCoord.xy * inv_size - 1.0;
    vec2 t = ndc * tan_half;
    // The camera basis is orthonormal, so |ray|^2 = t.x^2 + t.y^2 + 1.
    float y = dot(ray_y, vec3(ndc, 1.0));
    float height = clamp(y * inversesqrt(dot(t, t) + 1.0), 0.0, 1.0);
    f_color = vec4(mix(HORIZON, ZENITH, sqrt(height)), 1.0);  // sqrt: cheaper than pow
}

#endif
