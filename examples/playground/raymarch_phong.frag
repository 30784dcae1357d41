// Phong lighting (the seed's illumination equation) on a ray-marched sphere, the light circling.
float scene(vec3 p) { return length(p) - 1.0; }

vec3 normal_at(vec3 p) {
    vec2 e = vec2(1e-3, 0.0);
    return normalize(vec3(scene(p + e.xyy) - scene(p - e.xyy), scene(p + e.yxy) - scene(p - e.yxy),
                          scene(p + e.yyx) - scene(p - e.yyx)));
}

void mainImage(out vec4 fragColor, in vec2 fragCoord) {
    vec2 uv = (fragCoord - 0.5 * iResolution.xy) / iResolution.y;
    vec3 eye = vec3(0.0, 0.0, 3.0);
    vec3 dir = normalize(vec3(uv, -1.0));
    float t = 0.0;
    bool hit = false;
    for (int i = 0; i < 64; ++i) {
        float d = scene(eye + t * dir);
        if (d < 1e-4) { hit = true; break; }
        t += d;
        if (t > 10.0) break;
    }
    vec3 color = vec3(0.05, 0.06, 0.09) + 0.05 * uv.y;
    if (hit) {
        vec3 P = eye + t * dir, N = normal_at(P), V = -dir;
        vec3 light = vec3(3.0 * cos(iTime), 1.5, 3.0 * sin(iTime));
        vec3 L = normalize(light - P);
        vec3 R = reflect(-L, N);
        vec3 ka = vec3(0.9, 0.3, 0.2), kd = ka, ks = vec3(1.0);
        float diffuse = max(dot(N, L), 0.0);
        float specular = diffuse > 0.0 ? pow(max(dot(R, V), 0.0), 32.0) : 0.0;
        color = 0.15 * ka + kd * diffuse + ks * specular;
    }
    fragColor = vec4(clamp(color, 0.0, 1.0), 1.0);
}
