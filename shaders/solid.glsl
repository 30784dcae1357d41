// Procedural solid textures rho(x, y, z), in object space (numpy twin: glpipe/cpu/solid.py).
// Only integer hashing, floor / fract / abs / sqrt and + - * in float32 are used, in a fixed
// order, so the GPU and the reference compute the same values: no sin(), no built-in noise.

// The SOLID_* ids come from glpipe/constants.py as #defines.

uint hash3(ivec3 cell) {
    uvec3 p = uvec3(cell);
    uint h = (p.x * 0x8da6b343u) ^ (p.y * 0xd8163841u) ^ (p.z * 0xcb1ab31fu);
    h ^= h >> 16;
    h *= 0x7feb352du;
    h ^= h >> 15;
    h *= 0x846ca68bu;
    h ^= h >> 16;
    return h;
}

// a value in [0, 1) at each lattice point: the hash's top 24 bits, exactly representable
float lattice(ivec3 cell) { return float(hash3(cell) >> 8u) * (1.0 / 16777216.0); }

float lerp(float a, float b, float t) { return a + t * (b - a); }

// value noise: the lattice values blended with smoothstep weights, trilinearly
float value_noise(vec3 p) {
    vec3 base = floor(p);
    vec3 f = p - base;
    vec3 w = f * f * (3.0 - 2.0 * f);
    ivec3 c = ivec3(base);
    float x00 = lerp(lattice(c), lattice(c + ivec3(1, 0, 0)), w.x);
    float x10 = lerp(lattice(c + ivec3(0, 1, 0)), lattice(c + ivec3(1, 1, 0)), w.x);
    float x01 = lerp(lattice(c + ivec3(0, 0, 1)), lattice(c + ivec3(1, 0, 1)), w.x);
    float x11 = lerp(lattice(c + ivec3(0, 1, 1)), lattice(c + ivec3(1, 1, 1)), w.x);
    return lerp(lerp(x00, x10, w.y), lerp(x01, x11, w.y), w.z);
}

// four octaves, each twice the frequency and half the amplitude of the one before
float turbulence(vec3 p) {
    float sum = 0.0;
    float amplitude = 0.5;
    for (int octave = 0; octave < 4; ++octave) {
        sum += amplitude * value_noise(p);
        p = p * 2.0;
        amplitude *= 0.5;
    }
    return sum;
}

// 0 -> 1 -> 0 over each unit: the stripes of marble without a sine
float triangle_wave(float x) { return abs(2.0 * fract(x) - 1.0); }

vec3 lerp3(vec3 a, vec3 b, float t) { return a + t * (b - a); }

vec3 solid_color(vec3 p) {
#if SOLID == SOLID_CHECKER3D
    ivec3 c = ivec3(floor(p));
    return ((c.x + c.y + c.z) & 1) == 0 ? vec3(0.92, 0.9, 0.85) : vec3(0.15, 0.16, 0.2);
#elif SOLID == SOLID_WOOD
    // rings around the z axis (the grain of a plank cut along it), their radius wobbled by turbulence
    float r = sqrt(p.x * p.x + p.y * p.y) + 0.25 * turbulence(p * vec3(1.0, 1.0, 0.25));
    float ring = fract(r * 2.0);
    float dark = ring * ring * (3.0 - 2.0 * ring);
    return lerp3(vec3(0.78, 0.55, 0.3), vec3(0.45, 0.26, 0.12), dark);
#elif SOLID == SOLID_MARBLE
    float v = triangle_wave(0.5 * p.x + 1.8 * turbulence(p));
    v = v * v * (3.0 - 2.0 * v);
    return lerp3(vec3(0.3, 0.28, 0.34), vec3(0.95, 0.94, 0.92), v);
#else
    float n = turbulence(p);
    return vec3(n, n, n);
#endif
}
