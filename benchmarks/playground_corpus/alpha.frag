// alpha left below 1: Shadertoy shows it opaque
void mainImage(out vec4 o, in vec2 c) {
    o = vec4(c / iResolution.xy, 1.0, 0.0);
}
