#version 330 core
// Spectral ocean, texture path: the normal and the Jacobian per pixel from the cascade maps at the
// interpolated rest point (finer than the mesh), the foam factor from them per pixel, then the contract.
#include "cascades.glsl"
#include "foam.glsl"
#include "shading.glsl"

in vec3 vPositionW;
in vec2 vRest;
in vec2 vTexCoord;
in float vFogExponent;

void main() {
    vec3 N;
    float J;
    spectrum_frame(vRest, N, J);
    shade(vPositionW, N, vTexCoord, foam_factor(N.y, J), vFogExponent);
}
