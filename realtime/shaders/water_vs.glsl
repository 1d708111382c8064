#version 330 core
// General water vertex shader (docs/design.md §3, all strategies but GerstnerPerlin): the CPU displaced the
// mesh.
#include "foam.glsl"

in vec3 inPosition;   // Frame.positions (world)
in vec3 inNormal;     // Frame.normals
in vec2 inGridUV;     // Frame.grid_uvs
in float inFoamHeuristic;  // Frame.foam_heuristic = dot(up, N_vertex)
in float inJacobian;       // Frame.jacobian

#include "water_vs_uniforms.glsl"

out vec3 vPositionW;
out vec3 vNormal;
out vec2 vTexCoord;
out float vFoamFactor;
out float vFogExponent;

void main() {
    gl_Position = mvp * vec4(inPosition, 1.0);
    vPositionW = inPosition;
    vNormal = inNormal;
    vTexCoord = inGridUV / texCoordMulti + uvOffset;     // = Frame.uvs
    vFoamFactor = foam_factor(inFoamHeuristic, inJacobian);
    vFogExponent = length(inPosition - eyePositionW) * fogDensity;
}
