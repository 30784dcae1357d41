// glslViewer multipass in one file: buffer 0 diffuses, the main pass shows it
#ifdef GL_ES
precision mediump float;
#endif
uniform sampler2D u_buffer0;
uniform vec2 u_resolution;
uniform float u_time;
uniform int u_frame;
void main() {
    vec2 st = gl_FragCoord.xy / u_resolution;
#ifdef BUFFER_0
    vec2 px = 1.0 / u_resolution;
    float v = 0.25 * (texture2D(u_buffer0, st + vec2(px.x, 0.0)).r + texture2D(u_buffer0, st - vec2(px.x, 0.0)).r
                    + texture2D(u_buffer0, st + vec2(0.0, px.y)).r + texture2D(u_buffer0, st - vec2(0.0, px.y)).r);
    if (distance(st, vec2(0.5 + 0.3 * sin(u_time), 0.5)) < 0.05) v = 1.0;
    gl_FragColor = vec4(v, v, v, 1.0);
#else
    gl_FragColor = vec4(texture2D(u_buffer0, st).rrr * vec3(1.0, 0.6, 0.3), 1.0);
#endif
}
