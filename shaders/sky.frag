#version 330 core
// The environment behind the scene (numpy twin: glpipe/cpu/programs.py, sky_fragment_shader):
// the view ray through each pixel centre looks the cube map up.
uniform mat4 u_inverse_view_projection;  // of the view without its translation
uniform vec2 u_viewport;
uniform samplerCube u_environment;
out vec4 frag_color;

void main() {
    vec2 ndc = gl_FragCoord.xy / u_viewport * 2.0 - 1.0;
    vec4 far_point = u_inverse_view_projection * vec4(ndc, 1.0, 1.0);
    frag_color = vec4(texture(u_environment, far_point.xyz / far_point.w).rgb, 1.0);
}
