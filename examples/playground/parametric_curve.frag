// A parametric curve (x(t), y(t)) = (sin 3t, sin 4t + 0.3 cos t), t in [0, 2 pi], drawn as the
// distance to the polyline of its samples; the part up to t = iTime is drawn (it grows).
#define SAMPLES 240

vec2 curve(float t) { return vec2(sin(3.0 * t), 0.8 * sin(4.0 * t) + 0.3 * cos(t)) * 0.85; }

float segment(vec2 p, vec2 a, vec2 b) {
    vec2 pa = p - a, ba = b - a;
    float h = clamp(dot(pa, ba) / dot(ba, ba), 0.0, 1.0);
    return length(pa - ba * h);
}

void mainImage(out vec4 fragColor, in vec2 fragCoord) {
    float px = 2.0 / iResolution.y;
    vec2 p = (fragCoord - 0.5 * iResolution.xy) * px;
    float t_end = mod(iTime, 6.2832);
    float d = 1e9;
    vec2 prev = curve(0.0);
    for (int k = 1; k <= SAMPLES; ++k) {
        float t = 6.2832 * float(k) / float(SAMPLES);
        if (t > t_end + 1e-4) break;
        vec2 next = curve(t);
        d = min(d, segment(p, prev, next));
        prev = next;
    }
    float ink = 1.0 - smoothstep(0.5 * px, 2.0 * px, d);
    vec3 paper = vec3(0.96, 0.95, 0.92) - 0.04 * float(mod(floor(p.x * 5.0) + floor(p.y * 5.0), 2.0));
    fragColor = vec4(mix(paper, vec3(0.1, 0.2, 0.6), ink), 1.0);
}
