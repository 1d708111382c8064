// Fresnel reflectance factor F(cos) of the three fidelity switches (shading contract):
//   FRESNEL_POWER   clamp(1 - cos, 0, 1)^p              the thesis' pow(1 + dot(I, N), fresnelPower)
//   FRESNEL_SCHLICK F0 + (1 - F0)(1 - cos)^5, F0 = ((eta - 1)/(eta + 1))^2   (Schlick 1994)
//   FRESNEL_EXACT   unpolarised dielectric reflectance, eta = n_water / n_air (Born & Wolf; pbrt 4e §9.3)
// cos = -dot(I, N) is the cosine of the angle of incidence theta_i as it comes, in [-1, 1]: every model
// clips it to [0, 1] except FRESNEL_POWER with fresnelClamp = 0 (shading.fresnel_clamp = false), the
// thesis' term as written, which exceeds 1 on back-facing bumped normals. FRESNEL_MODEL is compiled in
// (Renderer.program: one program per fidelity configuration), so only the chosen model is evaluated.
// The modes, their define values and the numpy reference: realtime/shading_terms.py (FRESNEL).
uniform float fresnelPower;
uniform float fresnelClamp;     // 1: clip cos to [0, 1] (port default); 0: the thesis' unclamped term
uniform float eta;

float fresnel_exact(float cos_i, float n) {
    // Snell: sin^2 theta_t = sin^2 theta_i / n^2; no total internal reflection from the air side (n >= 1).
    float sin2_t = (1.0 - cos_i * cos_i) / (n * n);
    float cos_t = sqrt(max(1.0 - sin2_t, 0.0));
    float rs = (cos_i - n * cos_t) / (cos_i + n * cos_t);   // r_perpendicular
    float rp = (n * cos_i - cos_t) / (n * cos_i + cos_t);   // r_parallel
    return 0.5 * (rs * rs + rp * rp);
}

float fresnel_factor(float cos_raw) {
    float cos_i = clamp(cos_raw, 0.0, 1.0);
    float m = 1.0 - cos_i;
#if FRESNEL_MODEL == FRESNEL_POWER
    m = fresnelClamp > 0.5 ? m : 1.0 - clamp(cos_raw, -1.0, 1.0);
    // pow(0, 0) is undefined in GLSL; the contract's p = 0 means F = 1 everywhere
    return fresnelPower == 0.0 ? 1.0 : pow(m, fresnelPower);
#elif FRESNEL_MODEL == FRESNEL_SCHLICK
    float f0 = (eta - 1.0) / (eta + 1.0);
    f0 *= f0;
    float m2 = m * m;
    return f0 + (1.0 - f0) * m2 * m2 * m;
#else
    return fresnel_exact(cos_i, eta);
#endif
}
