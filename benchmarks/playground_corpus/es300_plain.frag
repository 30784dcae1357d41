#version 300 es
// a plain WebGL 2 fragment shader with its own main
precision highp float;
uniform vec2 u_resolution;
uniform float u_time;
out vec4 color;
void main() {
    vec2 st = gl_FragCoord.xy / u_resolution;
    color = vec4(st, abs(sin(u_time)), 1.0);
}
