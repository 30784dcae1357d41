#version 320 es
precision highp float;
uniform vec2 u_resolution;
out vec4 color;
void main() {
    color = vec4(gl_FragCoord.yx / u_resolution.yx, 0.75, 1.0);
}
