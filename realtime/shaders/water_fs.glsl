#version 330 core
// General water fragment shader: N = normalize(interpolated vertex normal), then the shading contract.
#include "shading.glsl"

in vec3 vPositionW;
in vec3 vNormal;
in vec2 vTexCoord;
in float vFoamFactor;
in float vFogExponent;

void main() {
    shade(vPositionW, normalize(vNormal), vTexCoord, vFoamFactor, vFogExponent);
}
