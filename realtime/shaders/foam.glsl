// Per-vertex foam factor (1 = clear water, 0 = full foam), interpolated to the pixels (shading contract):
//   FOAM_HEURISTIC dot((0, 1, 0), N_vertex)           the thesis: tilted flanks get foam; with
//                  foamBreaking (waves.steepness_mode = break) also 0 where the surface folds (J <= 0)
//   FOAM_FOLDING   clamp(J / foamThreshold, 0, 1)      J = det of the horizontal displacement map
//   FOAM_OFF       1
// FOAM_MODEL is compiled in (one program per fidelity configuration); the modes, their define values and
// the numpy reference: realtime/shading_terms.py (FOAM).
uniform float foamThreshold;
uniform float foamBreaking;     // 1: breaking waves (waves.steepness_mode = break), 0: no folds

float foam_factor(float heuristic, float jacobian) {
#if FOAM_MODEL == FOAM_HEURISTIC
    return (foamBreaking > 0.5 && jacobian <= 0.0) ? 0.0 : heuristic;
#elif FOAM_MODEL == FOAM_FOLDING
    return clamp(jacobian / foamThreshold, 0.0, 1.0);
#else
    return 1.0;
#endif
}
