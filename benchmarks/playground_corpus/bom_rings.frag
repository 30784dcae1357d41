// saved by an editor that writes a byte-order mark
void mainImage(out vec4 fragColor, in vec2 fragCoord) {
    vec2 p = (2.0 * fragCoord - iResolution.xy) / iResolution.y;
    fragColor = vec4(vec3(0.5 + 0.5 * cos(20.0 * length(p) - 4.0 * iTime)), 1.0);
}
