#version 330 core
// Spectral ocean, texture path (realtime/waves/cascade_maps.py): the vertex shader displaces the flat
// projected grid by the cascades; Frame.positions holds the numpy twin of this code. The shading normal
// and the Jacobian are the fragment shader's, per pixel, at the interpolated rest point vRest.
#include "cascades.glsl"

in vec3 inRestPosition;  // (x0, 0, z0)
in vec2 inGridUV;        // Frame.grid_uvs

#include "water_vs_uniforms.glsl"

out vec3 vPositionW;
out vec2 vRest;          // (x0, z0): where the fragment shader samples the cascades
out vec2 vTexCoord;
out float vFogExponent;
out vec3 vVertexNormal;  // the per-vertex N and J (= Frame.normals, Frame.jacobian); read only under
out float vVertexJacobian;  // transform feedback (tests), compiled out of the drawing program

void main() {
    vec2 x0 = inRestPosition.xz;
    vec3 P = spectrum_position(x0);
    gl_Position = mvp * vec4(P, 1.0);
    vPositionW = P;
    vRest = x0;
    vTexCoord = inGridUV / texCoordMulti + uvOffset;
    vFogExponent = length(P - eyePositionW) * fogDensity;
    spectrum_frame(x0, vVertexNormal, vVertexJacobian);
}
