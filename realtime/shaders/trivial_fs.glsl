#version 330 core
#include "outputs.glsl"
uniform vec3 colour;
void main() {
    outColour = vec4(colour, 1.0);
    outPosition = vec4(0.0);
    outNormal = vec4(0.0);
    outFactors = vec4(0.0);
}
