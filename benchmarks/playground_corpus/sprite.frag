// glslViewer: a sprite sheet cut by its own resolution
#ifdef GL_ES
precision mediump float;
#endif
uniform sampler2D u_tex0;
uniform vec2 u_tex0Resolution;
uniform vec2 u_resolution;
uniform float u_time;
void main() {
    vec2 st = gl_FragCoord.xy / u_resolution;
    vec2 cell = vec2(4.0, 4.0) / u_tex0Resolution;
    float frame = floor(mod(u_time * 8.0, 4.0));
    gl_FragColor = texture2D(u_tex0, (st + vec2(frame, 0.0)) * cell);
}
