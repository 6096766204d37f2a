// Head-coupled off-axis projection (Kooima, "Generalized Perspective Projection", 2008),
// as pure math on plain arrays: no three.js, so node tests can check it and the viewer's
// three.js camera (CameraUtils.frameCorners) can be checked against it.
// A screen is three corners in world metres: lower left pa, lower right pb, upper left pc.
// Matrices are 16 numbers in column-major order, like three.js Matrix4.elements and WebGL.

const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
const unit = (a) => { const n = Math.hypot(...a); return [a[0] / n, a[1] / n, a[2] / n]; };

/** Orthonormal screen axes: right vr, up vu, normal vn (towards the viewer). */
export function screenBasis(screen) {
  const vr = unit(sub(screen.lower_right_m, screen.lower_left_m));
  const vu = unit(sub(screen.upper_left_m, screen.lower_left_m));
  return { vr, vu, vn: unit(cross(vr, vu)) };
}

/** Distance from the eye to the screen's plane, > 0 when the eye is in front of it. */
export function eyeDistance(screen, eye) {
  return -dot(sub(screen.lower_left_m, eye), screenBasis(screen).vn);
}

/** Frustum extents {left, right, bottom, top} on the near plane for this eye and screen. */
export function frustum(screen, eye, near) {
  const { vr, vu } = screenBasis(screen);
  const d = eyeDistance(screen, eye);
  if (!(d > 1e-6)) throw new Error(`the eye is not in front of the screen (distance ${d} m)`);
  const va = sub(screen.lower_left_m, eye);
  const vb = sub(screen.lower_right_m, eye);
  const vc = sub(screen.upper_left_m, eye);
  const k = near / d;
  return { left: dot(vr, va) * k, right: dot(vr, vb) * k, bottom: dot(vu, va) * k, top: dot(vu, vc) * k };
}

/** The OpenGL frustum matrix (glFrustum) for the screen seen from `eye`. */
export function projectionMatrix(screen, eye, near, far) {
  const { left: l, right: r, bottom: b, top: t } = frustum(screen, eye, near);
  return [
    (2 * near) / (r - l), 0, 0, 0,
    0, (2 * near) / (t - b), 0, 0,
    (r + l) / (r - l), (t + b) / (t - b), (far + near) / (near - far), -1,
    0, 0, (2 * far * near) / (near - far), 0,
  ];
}

/** World -> eye matrix: rotate the world into the screen's axes, the eye at the origin. */
export function viewMatrix(screen, eye) {
  const { vr, vu, vn } = screenBasis(screen);
  return [
    vr[0], vu[0], vn[0], 0,
    vr[1], vu[1], vn[1], 0,
    vr[2], vu[2], vn[2], 0,
    -dot(vr, eye), -dot(vu, eye), -dot(vn, eye), 1,
  ];
}

/** Column-major 4x4 times [x, y, z, 1], divided by w: normalised device coordinates. */
export function projectPoint(m, p) {
  const x = m[0] * p[0] + m[4] * p[1] + m[8] * p[2] + m[12];
  const y = m[1] * p[0] + m[5] * p[1] + m[9] * p[2] + m[13];
  const z = m[2] * p[0] + m[6] * p[1] + m[10] * p[2] + m[14];
  const w = m[3] * p[0] + m[7] * p[1] + m[11] * p[2] + m[15];
  return [x / w, y / w, z / w];
}

/** Column-major product a * b of two 4x4 matrices. */
export function multiply(a, b) {
  const out = new Array(16).fill(0);
  for (let c = 0; c < 4; c += 1) {
    for (let r = 0; r < 4; r += 1) {
      for (let k = 0; k < 4; k += 1) out[4 * c + r] += a[4 * k + r] * b[4 * c + k];
    }
  }
  return out;
}

/** Rotate v by the unit quaternion q = (x, y, z, w). */
export function rotate(q, v) {
  const [x, y, z, w] = q;
  const t = cross([x, y, z], v).map((c) => 2 * c);
  const u = cross([x, y, z], t);
  return [v[0] + w * t[0] + u[0], v[1] + w * t[1] + u[1], v[2] + w * t[2] + u[2]];
}

/**
 * The two eyes of a tracked head (position m, rotation x,y,z,w) with `ipd_m` between them.
 * The head frame follows the fighter convention (+Z forward, +X the person's left), so the
 * left eye is at +ipd/2 on the head's X axis.
 */
export function eyePositions(headPosition, headRotation, ipd_m) {
  const half = rotate(headRotation, [ipd_m / 2, 0, 0]);
  return {
    left: [headPosition[0] + half[0], headPosition[1] + half[1], headPosition[2] + half[2]],
    right: [headPosition[0] - half[0], headPosition[1] - half[1], headPosition[2] - half[2]],
  };
}

/** Check a wall from GET /api/walls ({name, lower_left_m, lower_right_m, upper_left_m}). */
export function checkWall(wall) {
  for (const key of ['lower_left_m', 'lower_right_m', 'upper_left_m']) {
    const v = wall[key];
    if (!Array.isArray(v) || v.length !== 3 || !v.every(Number.isFinite)) {
      throw new Error(`wall ${wall.name}: ${key} must be 3 finite numbers`);
    }
  }
  const { vr, vu } = screenBasis(wall);
  if (!vr.every(Number.isFinite) || !vu.every(Number.isFinite) || Math.abs(dot(vr, vu)) > 1e-3) {
    throw new Error(`wall ${wall.name}: its edges must be non-zero and at right angles`);
  }
  return wall;
}
