#version 330 core
// Mesh vertex stage. One of SHADING_FLAT, SHADING_GOURAUD, SHADING_PHONG is defined by the loader.
#include "lighting.glsl"

uniform mat4 u_mvp;            // projection * view * model
uniform mat4 u_model;
uniform mat3 u_normal_matrix;  // inverse transpose of the model's upper 3x3

in vec3 a_position;
in vec3 a_normal;              // flat shading: the face normal, on every corner

#if defined(SHADING_FLAT)
in vec3 a_centroid;            // object-space centroid of the corner's face
flat out vec3 v_color;
#elif defined(SHADING_GOURAUD)
out vec3 v_color;
#else
out vec3 v_world_position;
out vec3 v_world_normal;
#endif

void main() {
    gl_Position = u_mvp * vec4(a_position, 1.0);
#if defined(SHADING_FLAT)
    // one intensity per polygon: its face normal, evaluated at its centroid
    vec3 face_centre = (u_model * vec4(a_centroid, 1.0)).xyz;
    v_color = clamp(illuminate(face_centre, normalize(u_normal_matrix * a_normal)), 0.0, 1.0);
#elif defined(SHADING_GOURAUD)
    // lighting at the vertex, clamped as GL clamps vertex colours, then interpolated
    vec3 world = (u_model * vec4(a_position, 1.0)).xyz;
    v_color = clamp(illuminate(world, normalize(u_normal_matrix * a_normal)), 0.0, 1.0);
#else
    v_world_position = (u_model * vec4(a_position, 1.0)).xyz;
    v_world_normal = u_normal_matrix * a_normal;
#endif
}
