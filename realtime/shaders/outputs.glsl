// The render targets (RGBA32F each), one layer set per pixel (Renderer.LAYOUT holds the same table):
//   0: RGB, mask (1 water, 0 sky)   1: P (world), distance |P - E|   2: N (shading normal), foam weight
//   3: Fresnel factor F, fog factor, 0, 0
layout(location = 0) out vec4 outColour;
layout(location = 1) out vec4 outPosition;
layout(location = 2) out vec4 outNormal;
layout(location = 3) out vec4 outFactors;
