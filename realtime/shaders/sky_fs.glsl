#version 330 core
// Skybox fragment shader: the sky along the view ray (the same env_lookup as the reflections).
// Sky pixels carry no water layers: everything but RGB is 0.
#include "env.glsl"
#include "outputs.glsl"

in vec3 vDirection;

void main() {
    outColour = vec4(env_lookup(vDirection), 0.0);
    outPosition = vec4(0.0);
    outNormal = vec4(0.0);
    outFactors = vec4(0.0);
}
