#version 330
// The cached backdrop (ground and sky of an unchanged view) copied pixel for pixel by a
// full-screen triangle: a fraction of shading the ground's grid and the sky again.

#if defined VERTEX_SHADER

void main() {
    vec2 p = vec2(float((gl_VertexID & 1) << 2) - 1.0, float((gl_VertexID & 2) << 1) - 1.0);
    gl_Position = vec4(p, 1.0, 1.0);
}

#elif defined FRAGMENT_SHADER

uniform sampler2D image;
out vec4 f_color;

void main() {
    f_color = texelFetch(image, ivec2(gl_FragCoord.xy), 0);
}

#endif
