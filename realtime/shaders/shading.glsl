// The shading contract both renderers implement (docs: realtime/gl/renderer.py; spec §3), per pixel:
//   I = normalize(P - E), cos = -dot(I, N) (clipped to [0, 1] but by the unclamped power term), R = reflect(I, N)
//   colourFresnel = mix(deepColour, env(R), F(cos))
//   colourFoam    = mix(foam(uv), colourFresnel, foamFactor)
//   colour        = colourFoam + ks lightColour max(dot(-I, R_l), 0)^shininess,  R_l = 2 dot(N, L) N - L
//   colour        = mix(fogColour, colour, exp2(-|fogExponent|))
// and writes every layer of outputs.glsl. Every constant is a uniform filled from the scene / Frame; the
// fidelity switches (FRESNEL_MODEL, FOAM_MODEL, FOG_MODEL, SPECULAR_MODEL) are compiled in; their modes,
// define values, uniforms and numpy references are declared in realtime/shading_terms.py.
#include "env.glsl"
#include "fresnel.glsl"
#include "outputs.glsl"

uniform vec3 eyePositionW;
uniform vec3 deepColour;        // the thesis' refractedColor
uniform sampler2D foamTex;      // Frame.foam_texture, single channel, LINEAR, repeat
uniform float ks;
uniform vec3 lightColour;       // Frame.light_colour = sun colour * intensity * shading.light_colour
uniform float shininess;
uniform vec3 sunDirection;      // unit vector towards the sun (at infinity)
uniform vec4 sunPosition;       // (x, y, z, 1): the thesis' sun at a point (sun.model = position); w = 0: unused
uniform vec3 fogColour;

void shade(vec3 P, vec3 N, vec2 uv, float foamFactor, float fogExponent) {
    vec3 I = normalize(P - eyePositionW);
    float cos_i = -dot(I, N);   // fresnel_factor clips it (or not: shading.fresnel_clamp)
    // reflection of the sky; transmission is not traced: the deep water is a constant colour
    vec3 R = reflect(I, N);
    vec3 reflected = env_lookup(R);
    float F = fresnel_factor(cos_i);
    vec3 colour = mix(deepColour, reflected, F);
    // foam texture where the foam factor is small
    float foam = texture(foamTex, uv).r;
    colour = mix(vec3(foam), colour, foamFactor);
    // Phong sun glint
#if SPECULAR_MODEL == SPECULAR_PHONG
    vec3 L = sunPosition.w > 0.5 ? normalize(sunPosition.xyz - P) : sunDirection;
    vec3 Rl = 2.0 * dot(N, L) * N - L;
    colour += ks * lightColour * pow(max(dot(-I, Rl), 0.0), shininess);
#endif
    // exp2 distance fog towards a constant colour (water only; the skybox is not fogged)
    float fogFactor = 1.0;
#if FOG_MODEL == FOG_EXP2
    fogFactor = exp2(-abs(fogExponent));
    colour = mix(fogColour, colour, fogFactor);
#endif
    outColour = vec4(colour, 1.0);
    outPosition = vec4(P, length(P - eyePositionW));
    outNormal = vec4(N, 1.0 - foamFactor);
    outFactors = vec4(F, fogFactor, 0.0, 0.0);
}
