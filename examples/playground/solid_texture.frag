// A procedural solid texture: marble, rho(x, y, z) evaluated at every visible point of a sphere
// in the sphere's own (rotating) space, so the pattern turns with the object.
float hash(vec3 p) { return fract(sin(dot(p, vec3(127.1, 311.7, 74.7))) * 43758.5453); }

float value_noise(vec3 p) {
    vec3 i = floor(p), f = fract(p);
    f = f * f * (3.0 - 2.0 * f);
    float n000 = hash(i), n100 = hash(i + vec3(1, 0, 0)), n010 = hash(i + vec3(0, 1, 0)), n110 = hash(i + vec3(1, 1, 0));
    float n001 = hash(i + vec3(0, 0, 1)), n101 = hash(i + vec3(1, 0, 1)), n011 = hash(i + vec3(0, 1, 1)), n111 = hash(i + 1.0);
    return mix(mix(mix(n000, n100, f.x), mix(n010, n110, f.x), f.y), mix(mix(n001, n101, f.x), mix(n011, n111, f.x), f.y), f.z);
}

float turbulence(vec3 p) {
    float sum = 0.0, amplitude = 0.5;
    for (int octave = 0; octave < 5; ++octave) { sum += amplitude * value_noise(p); p *= 2.03; amplitude *= 0.5; }
    return sum;
}

vec3 marble(vec3 p) {
    float veins = 0.5 + 0.5 * sin(4.0 * p.x + 6.0 * turbulence(p * 2.0));
    return mix(vec3(0.25, 0.22, 0.3), vec3(0.95, 0.93, 0.9), pow(veins, 0.6));
}

void mainImage(out vec4 fragColor, in vec2 fragCoord) {
    vec2 p = (fragCoord - 0.5 * iResolution.xy) / (0.42 * iResolution.y);
    vec3 color = vec3(0.1, 0.1, 0.12);
    float r2 = dot(p, p);
    if (r2 < 1.0) {
        vec3 N = vec3(p, sqrt(1.0 - r2));
        float a = 0.5 * iTime;
        mat3 spin = mat3(cos(a), 0.0, -sin(a), 0.0, 1.0, 0.0, sin(a), 0.0, cos(a));
        vec3 object_point = spin * N;  // the texture lives in object space
        float light = 0.2 + 0.8 * max(dot(N, normalize(vec3(-0.4, 0.6, 0.7))), 0.0);
        color = marble(object_point * 1.5) * light;
    }
    fragColor = vec4(color, 1.0);
}
