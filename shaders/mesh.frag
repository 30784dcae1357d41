#version 330 core
// Mesh fragment stage: flat and Gouraud pass the interpolated colour on; Phong lights each fragment.
#include "lighting.glsl"

#if defined(SHADING_FLAT)
flat in vec3 v_color;
#elif defined(SHADING_GOURAUD)
in vec3 v_color;
#else
in vec3 v_world_position;
in vec3 v_world_normal;
#endif

out vec4 frag_color;

void main() {
#if defined(SHADING_PHONG)
    vec3 color = clamp(illuminate(v_world_position, normalize(v_world_normal)), 0.0, 1.0);
#else
    vec3 color = v_color;
#endif
    frag_color = vec4(color, 1.0);
}
