// The seed's three shading modes on one faceted sphere (a latitude/longitude grid of facets):
// flat (one normal per facet, at its centre), Gouraud (the equation at the facet's corners,
// intensities interpolated), Phong (normals interpolated, the equation at every pixel).
#define FACETS 10.0
const vec3 LIGHT = normalize(vec3(-0.5, 0.7, 0.8));
const vec3 EYE_DIR = vec3(0.0, 0.0, 1.0);

vec3 sphere_point(vec2 angles) {  // (longitude, latitude) -> unit vector
    return vec3(cos(angles.y) * sin(angles.x), sin(angles.y), cos(angles.y) * cos(angles.x));
}

float intensity(vec3 N) {
    vec3 R = reflect(-LIGHT, N);
    float d = max(dot(N, LIGHT), 0.0);
    return 0.12 + 0.75 * d + (d > 0.0 ? 0.6 * pow(max(dot(R, EYE_DIR), 0.0), 24.0) : 0.0);
}

void mainImage(out vec4 fragColor, in vec2 fragCoord) {
    float third = iResolution.x / 3.0;
    int mode = int(fragCoord.x / third);
    vec2 p = (vec2(mod(fragCoord.x, third), fragCoord.y) - 0.5 * vec2(third, iResolution.y)) / (0.42 * third);
    float r2 = dot(p, p);
    vec3 color = vec3(0.08, 0.09, 0.12);
    if (r2 < 1.0) {
        vec3 N = vec3(p, sqrt(1.0 - r2));
        vec2 angles = vec2(atan(N.x, N.z), asin(N.y));
        float step = 3.14159 / FACETS;
        vec2 cell = floor(angles / step);
        vec2 f = angles / step - cell;
        float I;
        if (mode == 0) {
            I = intensity(sphere_point((cell + 0.5) * step));
        } else if (mode == 1) {
            float i00 = intensity(sphere_point(cell * step)), i10 = intensity(sphere_point((cell + vec2(1, 0)) * step));
            float i01 = intensity(sphere_point((cell + vec2(0, 1)) * step)), i11 = intensity(sphere_point((cell + 1.0) * step));
            I = mix(mix(i00, i10, f.x), mix(i01, i11, f.x), f.y);
        } else {
            vec3 n00 = sphere_point(cell * step), n10 = sphere_point((cell + vec2(1, 0)) * step);
            vec3 n01 = sphere_point((cell + vec2(0, 1)) * step), n11 = sphere_point((cell + 1.0) * step);
            I = intensity(normalize(mix(mix(n00, n10, f.x), mix(n01, n11, f.x), f.y)));
        }
        color = vec3(0.95, 0.55, 0.35) * I;
    }
    fragColor = vec4(clamp(color, 0.0, 1.0), 1.0);
}
