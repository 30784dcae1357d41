#version 330 core
// 2D shapes in pixel coordinates: origin at the bottom-left corner, y up (GL's window space).
uniform vec2 u_size;
in vec2 a_pixel;
void main() {
    gl_Position = vec4(a_pixel / u_size * 2.0 - 1.0, 0.0, 1.0);
}
