#version 330 core
// Baseline of the benchmark: the same mesh with no shading work.
in vec3 inPosition;
uniform mat4 mvp;
void main() {
    gl_Position = mvp * vec4(inPosition, 1.0);
}
