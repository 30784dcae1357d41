#version 330 core
// An implicit curve F(x, y) = 0 (the reference: glpipe/cpu/curves.py), by sign changes: a pixel
// is on the curve when F is zero at its centre, or has the other sign at the centre of its right
// or upper neighbour; or with DISTANCE, when |F| / |grad F| is below half a pixel. The loader
// defines CURVE(x, y), the shape's expression in GLSL.
uniform vec4 u_view;    // xmin, ymin, xmax, ymax: the curve coordinates the image covers
uniform vec2 u_size;
uniform vec4 u_color;
uniform vec4 u_positive_color;  // PARTITION: the colours of F > 0 and F < 0
uniform vec4 u_negative_color;
out vec4 frag_color;

float field(vec2 pixel_centre) {
    vec2 p = u_view.xy + pixel_centre / u_size * (u_view.zw - u_view.xy);
    float x = p.x;
    float y = p.y;
    return CURVE(x, y);
}

void main() {
    vec2 c = gl_FragCoord.xy;
    float f = field(c);
    float s = sign(f);
#if DISTANCE
    // |F| / |grad F| below half a pixel, the gradient as F's central difference over one pixel
    vec2 gradient = 0.5 * vec2(field(c + vec2(1.0, 0.0)) - field(c - vec2(1.0, 0.0)),
                               field(c + vec2(0.0, 1.0)) - field(c - vec2(0.0, 1.0)));
    bool on = abs(f) / length(gradient) < 0.5;
#else
    bool on = s == 0.0
        || (c.x + 1.0 < u_size.x && s * sign(field(c + vec2(1.0, 0.0))) < 0.0)
        || (c.y + 1.0 < u_size.y && s * sign(field(c + vec2(0.0, 1.0))) < 0.0);
#endif
#if PARTITION
    // the seed's partition of the plane: F > 0, F < 0, and the curve F = 0 between them
    frag_color = on ? u_color : (s > 0.0 ? u_positive_color : u_negative_color);
#else
    if (!on) {
        discard;
    }
    frag_color = u_color;
#endif
}
