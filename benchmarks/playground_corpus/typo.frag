// a real mistake: the corpus must report it at its line
void mainImage(out vec4 o, in vec2 c) {
    vec3 col = vec3(c / iResolution.xy, 0.0)
    o = vec4(col, 1.0);
}
