#version 310 es
precision highp float;
uniform vec2 u_resolution;
layout(location = 0) out vec4 color;
void main() {
    color = vec4(gl_FragCoord.xy / u_resolution, 0.25, 1.0);
}
