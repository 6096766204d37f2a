// What the page draws with: a GPU, or a software rasteriser (SwiftShader in headless
// Chromium, llvmpipe on a render node without drivers), where every vertex is skinned on
// the CPU and the shadow pass skins the body a second time.

/** The WebGL renderer's name, and whether it draws on the CPU. */
export function rendererInfo(renderer) {
  const gl = renderer.getContext();
  const ext = gl.getExtension('WEBGL_debug_renderer_info');
  const name = String(gl.getParameter(ext ? ext.UNMASKED_RENDERER_WEBGL : gl.RENDERER));
  return { name, software: /swiftshader|llvmpipe|softpipe|software/i.test(name) };
}

/**
 * The skinned body's quality for a quality option (auto|high|low) on this renderer: the
 * level of detail to load (0 fine, 1 coarse) and whether it casts the light's shadow.
 */
export function bodyQuality(option, info) {
  const quality = option === 'auto' ? (info.software ? 'low' : 'high') : option;
  return quality === 'high' ? { quality, lod: 0, castShadow: true } : { quality, lod: 1, castShadow: false };
}
