#version 330
// Contact anchors: flat discs with a darker rim, lying on the ground.

#if defined VERTEX_SHADER

in vec3 i_center;  // per instance, cm (only x and z are used)
in vec4 i_color;   // rgba
uniform mat4 vp;
uniform float radius;  // cm
uniform float height;  // cm, just above the ground
out vec2 v_uv;
out vec4 v_color;

void main() {
    vec2 c = vec2(float(gl_VertexID & 1), float(gl_VertexID >> 1)) * 2.0 - 1.0;
    v_uv = c;
    v_color = i_color;
    gl_Position = vp * vec4(i_center.x + c.x * radius, height, i_center.z + c.y * radius, 1.0);
}

#elif defined FRAGMENT_SHADER

in vec2 v_uv;
in vec4 v_color;
out vec4 f_color;

void main() {
    float r = length(v_uv);
    float aa = max(fwidth(r), 1e-4);
    float inside = 1.0 - smoothstep(1.0 - aa, 1.0, r);
    if (inside <= 0.0) discard;
    float rim = smoothstep(0.72 - aa, 0.72, r);
    vec3 rgb = mix(v_color.rgb, v_color.rgb * 0.45, rim);
    float alpha = mix(0.55, 0.95, rim) * v_color.a * inside;
    f_color = vec4(rgb, alpha);
}

#endif
