#version 330 core
// GerstnerPerlin vertex shader (docs/design.md §2.5): Gerstner displacement and the analytic frame on the
// GPU. The CPU mesh stays on y = 0 (Frame.rest_positions); Frame.positions holds the numpy twin of this code.
#include "gerstner.glsl"
#include "foam.glsl"

in vec3 inRestPosition;  // (x0, 0, z0)
in vec2 inGridUV;        // Frame.grid_uvs

#include "water_vs_uniforms.glsl"

out vec3 vPositionW;
out vec3 vNormal;      // unit Gerstner normal (= Frame.normals)
out vec3 vTangent;     // T = dP/dz0, not normalised (= Frame.tangents)
out vec3 vBinormal;    // B = dP/dx0, not normalised (= Frame.binormals)
out float vJacobian;   // = Frame.jacobian
out vec2 vTexCoord;
out float vFoamFactor;
out float vFogExponent;

void main() {
    vec3 P, T, B;
    float J;
    gerstner(inRestPosition.xz, P, T, B, J);
    vec3 N = normalize(cross(T, B));
    gl_Position = mvp * vec4(P, 1.0);
    vPositionW = P;
    vNormal = N;
    vTangent = T;
    vBinormal = B;
    vJacobian = J;
    vTexCoord = inGridUV / texCoordMulti + uvOffset;
    vFoamFactor = foam_factor(N.y, J);    // heuristic: dot((0, 1, 0), N_vertex)
    vFogExponent = length(P - eyePositionW) * fogDensity;
}
