#version 330 core
// Mesh vertex stage (numpy twin: glpipe/cpu/programs.py). The loader defines one of
// SHADING_FLAT, SHADING_GOURAUD, SHADING_PHONG; HAS_TEXTURE, HAS_SPECULAR_MAP, HAS_BUMP,
// HAS_VOLUME, HAS_REFLECTION, HAS_VERTEX_COLOR, PERSPECTIVE_CORRECT as 0 or 1; SOLID as 0 or a
// SOLID_* value; ALPHA_MODE as an ALPHA_* value.
#include "lighting.glsl"
#define VARYING out
#include "mesh_varyings.glsl"

uniform mat4 u_mvp;            // projection * view * model
uniform mat4 u_model;
uniform mat3 u_normal_matrix;  // inverse transpose of the model's upper 3x3
uniform vec2 u_uv_scale;       // coordinates beyond 1 repeat (the seed's glTexCoord2d(4, 4))

in vec3 a_position;
in vec3 a_normal;              // flat shading: the face normal, on every corner
in vec2 a_uv;
in vec4 a_tangent;
in vec4 a_color;               // RGBA in [0, 1]

#if defined(SHADING_FLAT)
in vec3 a_centroid;            // object-space centroid of the corner's face
#endif

void main() {
    gl_Position = u_mvp * vec4(a_position, 1.0);
#if USES_UV
    v_uv = a_uv * u_uv_scale;
#endif
#if HAS_VERTEX_COLOR
    v_color = a_color;
#endif
#if SOLID || HAS_VOLUME
    v_object_position = a_position;
#endif
#if defined(SHADING_FLAT) || defined(SHADING_GOURAUD)
    vec3 diffuse, specular;
#if defined(SHADING_FLAT)
    // one intensity per polygon: its face normal, evaluated at its centroid
    vec3 face_centre = (u_model * vec4(a_centroid, 1.0)).xyz;
    illuminate(face_centre, normalize(u_normal_matrix * a_normal), diffuse, specular);
#else
    // lighting at the vertex, then interpolated
    vec3 world = (u_model * vec4(a_position, 1.0)).xyz;
    illuminate(world, normalize(u_normal_matrix * a_normal), diffuse, specular);
#endif
    v_diffuse = clamp(diffuse, 0.0, 1.0);
    v_specular = clamp(specular, 0.0, 1.0);
#else
    v_world_position = (u_model * vec4(a_position, 1.0)).xyz;
    v_world_normal = u_normal_matrix * a_normal;
#if HAS_BUMP
    v_world_tangent = vec4(mat3(u_model) * a_tangent.xyz, a_tangent.w);
#endif
#endif
}
