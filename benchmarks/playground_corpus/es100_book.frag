#version 100
// The Book of Shaders style: GLSL ES 1.00, gl_FragColor
#ifdef GL_ES
precision mediump float;
#endif
uniform vec2 u_resolution;
uniform float u_time;
void main() {
    vec2 st = gl_FragCoord.xy / u_resolution;
    float d = distance(st, vec2(0.5));
    gl_FragColor = vec4(vec3(smoothstep(0.3, 0.29, d)), 1.0);
}
