// an #if left open
#if HW_PERFORMANCE
void mainImage(out vec4 o, in vec2 c) {
    o = vec4(1.0);
}
