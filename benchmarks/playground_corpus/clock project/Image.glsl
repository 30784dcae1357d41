// an analogue clock from iDate; the background shows buffer A
void mainImage(out vec4 o, in vec2 c) {
    vec2 p = (2.0 * c - iResolution.xy) / iResolution.y;
    float s = iDate.w;
    float face = smoothstep(0.92, 0.9, length(p));
    float hands = max(hand(p, 2.0 * PI * mod(s, 60.0) / 60.0, 0.8), hand(p, 2.0 * PI * mod(s / 3600.0, 12.0) / 12.0, 0.5));
    o = vec4(vec3(face * (1.0 - hands)) + texture(iChannel0, c / iResolution.xy).rgb * 0.2, 1.0);
}
