// Stereo output: one image (mono), red-cyan anaglyph, or side-by-side halves (for passive
// 3D projectors and TVs). Each view supplies a camera per eye, already off-axis for its
// screen; this module only decides how the eyes' images reach the display. WebXR sessions
// bypass it: three.js then renders the headset's own eye cameras.
import * as THREE from 'three';
import { FullScreenQuad } from 'three/addons/postprocessing/Pass.js';

export const STEREO_MODES = Object.freeze(['mono', 'anaglyph', 'sbs']);
export const DEFAULT_IPD_M = 0.064;

// Dubois' least-squares red-cyan matrices (E. Dubois, "A projection method to generate
// anaglyph stereo images", ICASSP 2001), column-major as THREE.Matrix3.fromArray expects.
const DUBOIS_LEFT = [0.4561, -0.0400822, -0.0152161, 0.500484, -0.0378246, -0.0205971, 0.176381, -0.0157589, -0.00546856];
const DUBOIS_RIGHT = [-0.0434706, 0.378476, -0.0721527, -0.0879388, 0.73364, -0.112961, -0.00155529, -0.0184503, 1.2264];

const COMPOSITE_VERTEX = `
varying vec2 vUv;
void main() { vUv = uv; gl_Position = projectionMatrix * modelViewMatrix * vec4(position, 1.0); }`;

const COMPOSITE_FRAGMENT = `
uniform sampler2D left;
uniform sampler2D right;
uniform mat3 toLeft;
uniform mat3 toRight;
varying vec2 vUv;
void main() {
  vec4 l = texture2D(left, vUv);
  vec4 r = texture2D(right, vUv);
  gl_FragColor = vec4(clamp(toLeft * l.rgb + toRight * r.rgb, 0.0, 1.0), max(l.a, r.a));
  #include <colorspace_fragment>
}`;

class Anaglyph {
  constructor() {
    this.targets = [0, 1].map(() => new THREE.WebGLRenderTarget(1, 1, { type: THREE.HalfFloatType }));
    this.quad = new FullScreenQuad(new THREE.ShaderMaterial({
      uniforms: {
        left: { value: this.targets[0].texture },
        right: { value: this.targets[1].texture },
        toLeft: { value: new THREE.Matrix3().fromArray(DUBOIS_LEFT) },
        toRight: { value: new THREE.Matrix3().fromArray(DUBOIS_RIGHT) },
      },
      vertexShader: COMPOSITE_VERTEX,
      fragmentShader: COMPOSITE_FRAGMENT,
    }));
  }

  render(renderer, scene, left, right) {
    const size = renderer.getDrawingBufferSize(new THREE.Vector2());
    this.targets.forEach((t) => { if (t.width !== size.x || t.height !== size.y) t.setSize(size.x, size.y); });
    [left, right].forEach((camera, i) => {
      renderer.setRenderTarget(this.targets[i]);
      renderer.clear();
      renderer.render(scene, camera);
    });
    renderer.setRenderTarget(null);
    this.quad.render(renderer);
  }
}

function sideBySide(renderer, scene, left, right) {
  const size = renderer.getSize(new THREE.Vector2());
  const half = Math.floor(size.x / 2);
  renderer.setScissorTest(true);
  [[left, 0], [right, half]].forEach(([camera, x]) => {
    renderer.setViewport(x, 0, half, size.y);
    renderer.setScissor(x, 0, half, size.y);
    renderer.render(scene, camera);
  });
  renderer.setScissorTest(false);
  renderer.setViewport(0, 0, size.x, size.y);
}

/** Draws a view's cameras ({mono, left, right}) in the chosen stereo mode. */
export class StereoOutput {
  constructor(renderer, mode = 'mono') {
    this.renderer = renderer;
    this.anaglyph = null;
    this.setMode(mode);
  }

  setMode(mode) {
    if (!STEREO_MODES.includes(mode)) throw new Error(`unknown stereo mode ${mode}; expected ${STEREO_MODES.join(', ')}`);
    this.mode = mode;
  }

  render(scene, cameras) {
    const r = this.renderer;
    if (r.xr.isPresenting || this.mode === 'mono' || !cameras.left) { r.render(scene, cameras.mono); return; }
    if (this.mode === 'sbs') { sideBySide(r, scene, cameras.left, cameras.right); return; }
    this.anaglyph ??= new Anaglyph();
    this.anaglyph.render(r, scene, cameras.left, cameras.right);
  }
}

/** Offer "Enter VR" when the browser has an immersive VR session to give. */
export async function offerWebXR(renderer, container) {
  if (!navigator.xr || !(await navigator.xr.isSessionSupported('immersive-vr').catch(() => false))) return false;
  const { VRButton } = await import('three/addons/webxr/VRButton.js');
  renderer.xr.enabled = true;
  container.appendChild(VRButton.createButton(renderer));
  return true;
}
