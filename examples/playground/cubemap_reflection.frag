// A mirror sphere reflecting a cube map (iChannel0, a samplerCube): R = reflect(-V, N).
void mainImage(out vec4 fragColor, in vec2 fragCoord) {
    vec2 p = (fragCoord - 0.5 * iResolution.xy) / (0.42 * iResolution.y);
    vec3 view = normalize(vec3((fragCoord - 0.5 * iResolution.xy) / iResolution.y, -1.2));
    vec3 color = texture(iChannel0, view).rgb * 0.6;   // the environment behind the sphere
    float r2 = dot(p, p);
    if (r2 < 1.0) {
        vec3 N = vec3(p, sqrt(1.0 - r2));
        vec3 R = reflect(vec3(0.0, 0.0, -1.0), N);
        color = 0.9 * texture(iChannel0, R).rgb + 0.1;
    }
    fragColor = vec4(color, 1.0);
}
