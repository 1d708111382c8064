#version 330 core
// GerstnerPerlin draw pass: the displaced surface comes from the transform-feedback pass of
// water_gp_vs.glsl (Renderer.GP_VARYINGS, one evaluation per grid vertex), so the rasteriser's vertex
// stage only transforms and forwards it. Why two passes: an indexed draw shades a shared vertex once
// per primitive batch it appears in (llvmpipe: ~6x per grid vertex), and the Gerstner sum was the
// most expensive part of the vertex stage. Outputs are those of water_gp_vs.glsl, from the same values.
#include "foam.glsl"

in vec3 inPositionW;     // P (vPositionW of the feedback pass)
in vec3 inNormal;        // unit N = normalize(cross(T, B))
in vec3 inTangent;       // T = dP/dz0, not normalised
in vec3 inBinormal;      // B = dP/dx0, not normalised
in float inJacobian;     // J
in vec2 inGridUV;        // Frame.grid_uvs

uniform mat4 mvp;
uniform vec3 eyePositionW;
uniform vec2 texCoordMulti;
uniform vec2 uvOffset;
uniform float fogDensity;

out vec3 vPositionW;
out vec3 vNormal;
out vec3 vTangent;
out vec3 vBinormal;
out float vJacobian;
out vec2 vTexCoord;
out float vFoamFactor;
out float vFogExponent;

void main() {
    gl_Position = mvp * vec4(inPositionW, 1.0);
    vPositionW = inPositionW;
    vNormal = inNormal;
    vTangent = inTangent;
    vBinormal = inBinormal;
    vJacobian = inJacobian;
    vTexCoord = inGridUV / texCoordMulti + uvOffset;
    vFoamFactor = foam_factor(inNormal.y, inJacobian);    // heuristic: dot((0, 1, 0), N_vertex)
    vFogExponent = length(inPositionW - eyePositionW) * fogDensity;
}
