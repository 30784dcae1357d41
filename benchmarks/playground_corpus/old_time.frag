// written when Shadertoy called it iGlobalTime
void mainImage(out vec4 o, in vec2 c) {
    float t = iGlobalTime + iChannelTime[0] * 0.0;
    o = vec4(fract(c.x / iResolution.x + t), iSampleRate / 48000.0, 0.2, 1.0);
}
