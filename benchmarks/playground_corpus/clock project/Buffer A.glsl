// remembers whether space was ever pressed (keyboard in iChannel1), fading the old frame
void mainImage(out vec4 o, in vec2 c) {
    float pressed = texelFetch(iChannel1, ivec2(32, 0), 0).x;
    vec4 old = texture(iChannel0, c / iResolution.xy);
    o = vec4(max(old.r * 0.9, pressed), 0.0, 0.0, 1.0);
}
