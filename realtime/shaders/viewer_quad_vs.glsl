#version 330 core
// Viewer: a screen rectangle drawn as a 4-vertex triangle strip generated from gl_VertexID
// (no vertex buffer). Used for the full-screen tone-map pass and for the HUD box.

uniform vec4 rect;  // (x0, y0, x1, y1): bottom-left and top-right corner in NDC

out vec2 uv;  // (0, 0) at the bottom-left corner of the rectangle, (1, 1) at the top-right

void main() {
    // strip order (0,0) (1,0) (0,1) (1,1)
    vec2 c = vec2(float(gl_VertexID & 1), float(gl_VertexID >> 1));
    uv = c;
    gl_Position = vec4(mix(rect.xy, rect.zw, c), 0.0, 1.0);
}
