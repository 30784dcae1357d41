#version 330 core
// A polygon filled by its winding numbers (winding.frag): EVEN_ODD fills odd windings,
// otherwise every non-zero one (the two rules of the reference's scanline fill).
uniform sampler2D u_winding;
uniform vec4 u_color;
out vec4 frag_color;
void main() {
    float w = texelFetch(u_winding, ivec2(gl_FragCoord.xy), 0).r;
#if EVEN_ODD
    bool inside = int(abs(w) + 0.5) % 2 == 1;
#else
    bool inside = abs(w) > 0.5;
#endif
    if (!inside) {
        discard;
    }
    frag_color = u_color;
}
