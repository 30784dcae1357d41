#version 330 core
// Mesh fragment stage (numpy twin: glpipe/cpu/programs.py): Phong lights every fragment,
// flat and Gouraud pass their colours on; textures scale the two parts of the result.
// The base colour that scales I_a k_a + sum I_p k_d (N.L) is vertex colour x texture colour (x a
// solid or volume texture); alpha = opacity x vertex alpha x texture alpha, which ALPHA_MODE
// keeps (blended), replaces by 1 (opaque) or tests against u_alpha_cutoff (mask: a cut-out).
#include "lighting.glsl"
#include "solid.glsl"
#define VARYING in
#include "mesh_varyings.glsl"

uniform sampler2D u_texture;       // k_a and k_d are scaled by its colour
uniform sampler2D u_specular_map;  // k_s is scaled by its colour
uniform sampler2D u_bump_map;      // heights in its red channel
uniform vec2 u_bump_texel;         // 1 / the bump map's size: the step of the height differences
uniform float u_bump_scale;
uniform float u_opacity;           // below 1: blended over what is behind; the texture's alpha scales it
uniform float u_alpha_cutoff;      // ALPHA_MODE == ALPHA_MASK: fragments with a smaller alpha are discarded
uniform float u_solid_scale;       // object units to solid-texture units
uniform sampler3D u_volume;        // a discrete 3D texture over the object's bounding box
uniform vec3 u_volume_min;         // the box, in object space
uniform vec3 u_volume_size;
uniform samplerCube u_environment; // what a reflective surface mirrors
uniform float u_reflectivity;
uniform vec3 u_emission;           // added to the lit colour: the surface's own light

#if PEEL
// depth peeling (transparency = "abuffer"): each pass keeps, per pixel, the nearest fragment
// behind the layer peeled before it and in front of the opaque surface
uniform sampler2D u_opaque_depth;   // float window z of the opaque surface (1 where none)
uniform sampler2D u_peeled_depth;   // float window z of the previous layer (-1 before the first)
layout(location = 0) out vec4 frag_color;
layout(location = 1) out float peel_depth;
#else
out vec4 frag_color;
#endif

#if HAS_BUMP
// The normal tilted against the height gradient, in the tangent frame (T along +u, B along +v):
// N' = normalize(N - bump_scale (dh/du T + dh/dv B)), dh by central differences of one texel.
vec3 bumped(vec3 N, vec4 tangent, vec2 uv) {
    vec3 T = normalize(tangent.xyz - N * dot(N, tangent.xyz));
    vec3 B = tangent.w * cross(N, T);
    vec2 du = vec2(u_bump_texel.x, 0.0);
    vec2 dv = vec2(0.0, u_bump_texel.y);
    float dh_du = 0.5 * (textureLod(u_bump_map, uv + du, 0.0).r - textureLod(u_bump_map, uv - du, 0.0).r);
    float dh_dv = 0.5 * (textureLod(u_bump_map, uv + dv, 0.0).r - textureLod(u_bump_map, uv - dv, 0.0).r);
    return normalize(N - u_bump_scale * (dh_du * T + dh_dv * B));
}
#endif

void main() {
#if PEEL
    ivec2 pixel = ivec2(gl_FragCoord.xy);
    if (gl_FragCoord.z >= texelFetch(u_opaque_depth, pixel, 0).r || gl_FragCoord.z <= texelFetch(u_peeled_depth, pixel, 0).r) {
        discard;
    }
    peel_depth = gl_FragCoord.z;
#endif
    vec3 diffuse, specular;
#if defined(SHADING_PHONG)
    vec3 N = normalize(v_world_normal);
#if HAS_BUMP
    N = bumped(N, v_world_tangent, v_uv);
#endif
    illuminate(v_world_position, N, diffuse, specular);
#else
    diffuse = v_diffuse;
    specular = v_specular;
#endif
    vec4 albedo = vec4(1.0);
#if HAS_TEXTURE
    albedo = texture(u_texture, v_uv);
#endif
#if HAS_VERTEX_COLOR
    albedo *= v_color;
#endif
#if SOLID
    albedo.rgb *= solid_color(v_object_position * u_solid_scale);
#endif
#if HAS_VOLUME
    albedo *= texture(u_volume, (v_object_position - u_volume_min) / u_volume_size);
#endif
    float alpha = u_opacity * albedo.a;
#if ALPHA_MODE == ALPHA_MASK
    if (alpha < u_alpha_cutoff) {
        discard;  // the alpha test: the cut-out's holes
    }
#endif
#if ALPHA_MODE != ALPHA_KEEP
    alpha = 1.0;
#endif
#if HAS_SPECULAR_MAP
    specular *= texture(u_specular_map, v_uv).rgb;
#endif
#if HAS_EMISSION
    vec3 color = clamp(diffuse * albedo.rgb + specular + u_emission, 0.0, 1.0);
#else
    vec3 color = clamp(diffuse * albedo.rgb + specular, 0.0, 1.0);
#endif
#if HAS_REFLECTION
    // the environment seen in the mirror direction R = reflect(-V, N), mixed in by reflectivity
    vec3 R = reflect(normalize(v_world_position - u_eye), N);
    color = color + u_reflectivity * (texture(u_environment, R).rgb - color);
#endif
    frag_color = vec4(color, alpha);
}
