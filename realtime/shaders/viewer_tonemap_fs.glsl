#version 330 core
// Viewer: linear HDR radiance -> display sRGB, the GPU twin of realtime.exr.tonemap_srgb
// (exposure in stops, clip to [0, 1], sRGB OETF of IEC 61966-2-1). The OETF constants come from
// Python as defines: SRGB_CUT, SRGB_SLOPE, SRGB_SCALE, SRGB_OFFSET, SRGB_GAMMA.

uniform sampler2D hdr;
uniform float exposure_scale;  // 2^exposure
uniform bool flip_y;           // true when the texture's row 0 is the image's top row (numpy upload)

in vec2 uv;
out vec4 colour;

vec3 oetf(vec3 x) {
    vec3 lo = SRGB_SLOPE * x;
    vec3 hi = SRGB_SCALE * pow(x, vec3(1.0 / SRGB_GAMMA)) - SRGB_OFFSET;
    return mix(hi, lo, lessThanEqual(x, vec3(SRGB_CUT)));  // bvec mix selects, no arithmetic
}

void main() {
    // nearest texel, fetched without filtering: a filter weight of 0 times an inf texel would give NaN
    ivec2 size = textureSize(hdr, 0);
    vec2 st = flip_y ? vec2(uv.x, 1.0 - uv.y) : uv;
    ivec2 texel = clamp(ivec2(st * vec2(size)), ivec2(0), size - 1);
    vec3 L = texelFetch(hdr, texel, 0).rgb * exposure_scale;
    // NaN -> 0 and +inf -> 1, as numpy's nan_to_num followed by the clip
    L = mix(L, vec3(0.0), isnan(L));
    colour = vec4(oetf(clamp(L, 0.0, 1.0)), 1.0);
}
