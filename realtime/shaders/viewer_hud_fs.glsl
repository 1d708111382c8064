#version 330 core
// Viewer: the HUD box, an RGBA8 texture whose row 0 is the top row (a PIL raster), blended over
// the tone-mapped frame with (src alpha, 1 - src alpha).

uniform sampler2D hud;

in vec2 uv;
out vec4 colour;

void main() {
    colour = texture(hud, vec2(uv.x, 1.0 - uv.y));
}
