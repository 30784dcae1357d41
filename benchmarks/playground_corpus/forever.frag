// far too much work per pixel for a CPU rasterizer: the corpus calls it a hang. (llvmpipe
// stops a shader's loops after 65535 iterations in all, so the body itself is heavy.)
void mainImage(out vec4 o, in vec2 c) {
    vec4 acc = vec4(0.0);
    for (int i = 0; i < 65000; i++) {
        vec4 x = vec4(float(i), c, iTime);
        for (int k = 0; k < 8; k++) x = sin(x * 1.7 + cos(x.yzwx));
        acc += x;
    }
    o = acc;
}
