#version 330 core
// One peeled layer of transparent fragments, blended over the image (back to front).
uniform sampler2D u_layer;
out vec4 frag_color;
void main() {
    frag_color = texelFetch(u_layer, ivec2(gl_FragCoord.xy), 0);
}
