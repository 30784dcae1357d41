// The seed's illumination equation, shared by every mesh program (numpy twin: glpipe/cpu/shading.py):
//   I = I_a k_a + sum_p att(d_p) I_p (k_d max(N.L_p, 0) + k_s max(R_p.V, 0)^n)
// returned in two parts, so textures can scale them: the ambient + diffuse terms (times a
// colour texture) and the specular terms (times a specular map).

// MAX_LIGHTS and the ATTENUATION_* ids come from glpipe/constants.py as #defines.

// Specialised per draw by the loader's defines, so the loop unrolls and the branches fold:
//   LIGHT_COUNT (int), POINT_LIGHT_MASK (bit p set: light p is a point light),
//   ATTENUATION (one of the ATTENUATION_* values), BLINN (true: N.H, false: R.V)
uniform vec4 u_light_vector[MAX_LIGHTS];  // w = 1: point light position; w = 0: unit vector towards the light
// products of light and material, formed once per draw (glpipe/lighting.py) rather than per fragment
uniform vec3 u_ambient_term;                // I_a k_a
uniform vec3 u_light_diffuse[MAX_LIGHTS];   // I_p k_d
uniform vec3 u_light_specular[MAX_LIGHTS];  // I_p k_s
uniform vec3 u_attenuation_coefficients;    // kc, kl, kq
uniform vec3 u_eye;                         // world-space eye position
uniform float u_shininess;                  // n

float attenuation(float d_light, float d_eye) {
    if (ATTENUATION == ATTENUATION_INVERSE_SQUARE) {
        return 1.0 / (d_light * d_light);
    } else if (ATTENUATION == ATTENUATION_SEED) {
        // the seed's heuristic: d is the light-to-surface plus the surface-to-viewer distance
        float d = d_light + d_eye;
        return 1.0 / (d * d);
    } else if (ATTENUATION == ATTENUATION_GL) {
        vec3 k = u_attenuation_coefficients;
        return 1.0 / (k.x + k.y * d_light + k.z * d_light * d_light);
    }
    return 1.0;
}

// P: world-space surface point, N: unit world-space normal. Unclamped intensities.
void illuminate(vec3 P, vec3 N, out vec3 diffuse, out vec3 specular) {
    vec3 to_eye = u_eye - P;
    vec3 V = normalize(to_eye);
    diffuse = u_ambient_term;
    specular = vec3(0.0);
    for (int p = 0; p < LIGHT_COUNT; ++p) {
        vec3 L;
        float att = 1.0;
        if (((POINT_LIGHT_MASK >> p) & 1) == 0) {
            L = u_light_vector[p].xyz;
        } else {
            vec3 to_light = u_light_vector[p].xyz - P;
            float d = length(to_light);
            L = to_light / d;
            att = attenuation(d, length(to_eye));
        }
        float n_dot_l = dot(N, L);
        float s = BLINN ? dot(N, normalize(L + V)) : dot(reflect(-L, N), V);
        // a light behind the surface (N.L <= 0) gives neither diffuse nor highlight; selects, not
        // branches, because SIMD rasterizers run both sides of a branch anyway
        float highlight = (n_dot_l > 0.0 && s > 0.0) ? pow(s, u_shininess) : 0.0;
        diffuse += att * (u_light_diffuse[p] * max(n_dot_l, 0.0));
        specular += att * (u_light_specular[p] * highlight);
    }
}
