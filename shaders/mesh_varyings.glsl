// The varyings between mesh.vert and mesh.frag, declared once: each stage defines VARYING as
// `out` or `in` before including this file, so both always agree on names and qualifiers.

#if PERSPECTIVE_CORRECT
#define INTERP smooth
#else
#define INTERP noperspective  // the seed's "without" picture: screen-space affine interpolation
#endif

#define USES_UV (HAS_TEXTURE || HAS_SPECULAR_MAP || HAS_BUMP)

#if USES_UV
INTERP VARYING vec2 v_uv;
#endif
#if HAS_VERTEX_COLOR
INTERP VARYING vec4 v_color;            // the mesh file's vertex colour, RGBA: scales the base colour
#endif
#if SOLID || HAS_VOLUME
INTERP VARYING vec3 v_object_position;  // solid and volume textures live in object space
#endif

#if defined(SHADING_FLAT)
flat VARYING vec3 v_diffuse;        // ambient + diffuse terms, clamped, one per polygon
flat VARYING vec3 v_specular;       // specular terms, clamped
#elif defined(SHADING_GOURAUD)
INTERP VARYING vec3 v_diffuse;      // at the vertices, clamped as GL clamps vertex colours
INTERP VARYING vec3 v_specular;
#else
INTERP VARYING vec3 v_world_position;
INTERP VARYING vec3 v_world_normal;
#if HAS_BUMP
INTERP VARYING vec4 v_world_tangent;  // xyz along +u, w the handedness of the bitangent
#endif
#endif
