// The uniforms every water vertex shader reads (realtime/gl/uniforms.py, water_uniforms, writes them).
uniform mat4 mvp;
uniform vec3 eyePositionW;
uniform vec2 texCoordMulti;  // ratio initial / current mesh step (x, z), docs/design.md §4
uniform vec2 uvOffset;
uniform float fogDensity;
