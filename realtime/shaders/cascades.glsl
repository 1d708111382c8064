// The spectral ocean's cascades as one RGBA32F atlas (Tessendorf 2001; realtime/waves/cascade_maps.py is
// the numpy twin of this file, op for op). Texel (row c N + j, column 2 i + h) holds the fields
// 4h..4h+3 of grid node (i, j) of cascade c, node (i, j) at (x, z) = (i, j) L_c / N:
//   h = 0: (eta, Dx, Dz, deta/dx)     h = 1: (deta/dz, dDx/dx, dDz/dz, dDx/dz)
// Bilinear filtering with wrap (GL_REPEAT), written out with texelFetch: the hardware LINEAR filter blends
// with 8-bit fixed-point weights on GPUs, too coarse for the twin's 1e-4 (cascade_maps.py). It equals
// texture() of the cascade's field at uv = x0 / L + 0.5 / N (GL's texel centres).
// CASCADES and FFT_SIZE are compiled in (one program per configuration; the loop unrolls).
uniform sampler2D cascadeMaps;
uniform vec4 cascade[CASCADES];  // (L, 1 / L, N / L, 0) per cascade, CascadeMaps.uniforms()

// the cell of rest point x0 in cascade c: corners (i0, j0, i1, j1) and the fractions f
void cascade_cell(vec2 x0, int c, out ivec4 cell, out vec2 f) {
    vec2 r = x0 - floor(x0 * cascade[c].y) * cascade[c].x;  // wrapped first: sub-texel precision far out
    vec2 u = r * cascade[c].z;
    vec2 fl = floor(u);
    f = u - fl;
    ivec2 i0 = ivec2(fl) & (FFT_SIZE - 1);
    cell = ivec4(i0, (i0 + 1) & (FFT_SIZE - 1));
}

vec4 cascade_texel(int c, int h, int i, int j) {
    return texelFetch(cascadeMaps, ivec2(2 * i + h, c * FFT_SIZE + j), 0);
}

// the fields of half h (0 or 1) at x0, summed over the cascades
vec4 cascade_sum(vec2 x0, int h) {
    vec4 s = vec4(0.0);
    for (int c = 0; c < CASCADES; ++c) {
        ivec4 q;
        vec2 f;
        cascade_cell(x0, c, q, f);
        vec2 g = 1.0 - f;
        s += (g.x * g.y) * cascade_texel(c, h, q.x, q.y) + (f.x * g.y) * cascade_texel(c, h, q.z, q.y)
           + (g.x * f.y) * cascade_texel(c, h, q.x, q.w) + (f.x * f.y) * cascade_texel(c, h, q.z, q.w);
    }
    return s;
}

// P = (x0 + Dx, eta, z0 + Dz): the displacement is summed on its own and added to x0 once
vec3 spectrum_position(vec2 x0) {
    vec4 d = cascade_sum(x0, 0);
    return vec3(x0.x + d.y, d.x, x0.y + d.z);
}

// N = normalize(T x B), J = B.x T.z - T.x B.z from the sampled derivative fields (not the interpolant's):
//   B = dP/dx0 = (1 + dDx/dx, deta/dx, dDx/dz),  T = dP/dz0 = (dDx/dz, deta/dz, 1 + dDz/dz)
// (the compiler shares the cells of the two sums; measured: no faster written as one loop)
void spectrum_frame(vec2 x0, out vec3 N, out float J) {
    float ex = cascade_sum(x0, 0).w;
    vec4 d = cascade_sum(x0, 1);
    vec3 B = vec3(d.y + 1.0, ex, d.w);
    vec3 T = vec3(d.w, d.x, d.z + 1.0);
    N = normalize(cross(T, B));
    J = B.x * T.z - T.x * B.z;
}
