// valid GLSL ES 3.00 (Shadertoy's dialect), not desktop 3.30: packHalf2x16
void mainImage(out vec4 o, in vec2 c) {
    uint h = packHalf2x16(vec2(c.x / iResolution.x, 0.0));
    o = vec4(float(h >> 8u) / 255.0, 0.0, 0.5, 1.0);
}
