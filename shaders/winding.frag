#version 330 core
// The winding number by triangle fan: each fan triangle (v0, vi, vi+1) adds +1 where it is
// counter-clockwise and -1 where clockwise (additive blending); the sum at a pixel centre is the
// polygon's winding number there, for any polygon, self-intersecting ones included.
out float winding;
void main() {
    winding = gl_FrontFacing ? 1.0 : -1.0;
}
