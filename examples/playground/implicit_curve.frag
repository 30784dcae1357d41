// The seed's implicit curves: F(x, y) = 0 is the curve, and F partitions the plane into
// F > 0 (warm), F = 0 (white, one pixel wide: |F| / |grad F| < 1 pixel) and F < 0 (cool).
//   circle: F = x^2 + y^2 - r^2          line: F = (x - x1) dy - (y - y1) dx
uniform float u_radius;   // set from Python: Playground.uniforms["u_radius"]

float circle(vec2 p) { return dot(p, p) - u_radius * u_radius; }
vec2 circle_grad(vec2 p) { return 2.0 * p; }

float line(vec2 p) {
    vec2 a = vec2(-0.9, -0.6), b = vec2(0.8, 0.7);
    vec2 d = b - a;
    return (p.x - a.x) * d.y - (p.y - a.y) * d.x;
}

void mainImage(out vec4 fragColor, in vec2 fragCoord) {
    float scale = 2.0 / iResolution.y;                 // world units per pixel
    vec2 p = (fragCoord - 0.5 * iResolution.xy) * scale;
    float F = circle(p);
    float G = line(p);
    vec3 color = F > 0.0 ? vec3(0.85, 0.45, 0.25) : vec3(0.2, 0.4, 0.8);
    color *= G > 0.0 ? 1.0 : 0.7;                      // the line's half-planes, darker below it
    // distance to each curve, to first order: |F| / |grad F|
    float d_circle = abs(F) / length(circle_grad(p));
    float d_line = abs(G) / length(vec2(1.7, 1.3));
    if (min(d_circle, d_line) < scale) color = vec3(1.0);
    fragColor = vec4(color, 1.0);
}
