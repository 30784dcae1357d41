// shared by both passes
const float PI = 3.14159265;
float hand(vec2 p, float angle, float len) {
    vec2 d = vec2(sin(angle), cos(angle));
    float t = clamp(dot(p, d), 0.0, len);
    return smoothstep(0.03, 0.02, length(p - t * d));
}
