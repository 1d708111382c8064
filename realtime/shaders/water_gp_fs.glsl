#version 330 core
// GerstnerPerlin fragment shader: bump mapping with the Perlin normal map, then the shading contract.
//   n  = normalize(normalMap(uv * normalMapScale).xyz * 2 - 1),  normalMapScale = foam_tile / normal_map_tile
//   N' = normalize(bumpyness (T n.x + B n.y) + N n.z)   (the thesis' transpose(float3x3(bT, bB, N)) * n)
// with T, B the interpolated (unnormalised) tangent and binormal and N the normalised interpolated normal.
#include "shading.glsl"

in vec3 vPositionW;
in vec3 vNormal;
in vec3 vTangent;
in vec3 vBinormal;
in vec2 vTexCoord;
in float vFoamFactor;
in float vFogExponent;

uniform sampler2D normalMap;   // Frame.normal_map (S, S, 3) in [0, 1], LINEAR, repeat
uniform float normalMapScale;
uniform float bumpyness;

void main() {
    vec3 n = normalize(texture(normalMap, vTexCoord * normalMapScale).xyz * 2.0 - 1.0);
    vec3 N = normalize(vNormal);
    vec3 Nb = normalize(bumpyness * (vTangent * n.x + vBinormal * n.y) + N * n.z);
    shade(vPositionW, Nb, vTexCoord, vFoamFactor, vFogExponent);
}
