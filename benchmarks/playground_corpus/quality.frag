// more samples on desktop GPUs, as Shadertoy shaders choose
#if HW_PERFORMANCE == 0
#define SAMPLES 1
#else
#define SAMPLES 4
#endif
void mainImage(out vec4 o, in vec2 c) {
    vec3 acc = vec3(0.0);
    for (int k = 0; k < SAMPLES; k++) {
        vec2 p = (c + vec2(float(k) * 0.25)) / iResolution.xy;
        acc += vec3(p, step(0.5, fract(8.0 * p.x) * fract(8.0 * p.y)));
    }
    o = vec4(acc / float(SAMPLES), 1.0);
}
