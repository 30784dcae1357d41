// finds its include through -I, not beside the file
#include "palette.glsl"
void mainImage(out vec4 o, in vec2 c) {
    o = vec4(palette(c.x / iResolution.x + iTime), 1.0);
}
