// Shared chunk (ctx.includes["eqapp_common"]): the scene's palette and its lighting.
// Sky and far ground share HORIZON so the ground fades into the sky without a seam.

const vec3 ZENITH = vec3(0.40, 0.56, 0.76);
const vec3 HORIZON = vec3(0.80, 0.83, 0.87);
const vec3 GROUND = vec3(0.58, 0.60, 0.62);
const vec3 GRID_MINOR = vec3(0.47, 0.49, 0.52);
const vec3 GRID_MAJOR = vec3(0.34, 0.36, 0.40);

// Lit colour of a surface: hemisphere ambient (sky above, ground below), a key light that
// follows the camera, a little specular and a rim so silhouettes read against the sky.
vec3 shade(vec3 base, vec3 n, vec3 to_eye, vec3 to_light) {
    float hemi = mix(0.30, 0.55, 0.5 + 0.5 * n.y);
    float diffuse = max(dot(n, to_light), 0.0) * 0.65;
    vec3 h = normalize(to_light + to_eye);
    // Powers by multiplication: pow() is exp2(log2()) per pixel on a software rasteriser.
    float s = max(dot(n, h), 0.0);
    s *= s; s *= s; s *= s; s *= s; s *= s;  // ^32
    float r = 1.0 - max(dot(n, to_eye), 0.0);
    float spec = s * 0.25;
    float rim = r * r * r * 0.15;
    return base * (hemi + diffuse) + vec3(spec + rim);
}
