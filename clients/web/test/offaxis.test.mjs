// The off-axis projection: hand-checkable cases, the corners landing on the NDC corners for any
// eye, and three.js CameraUtils.frameCorners (what the viewer renders with) agreeing with it.
import assert from 'node:assert/strict';
import { test } from 'node:test';

import { PerspectiveCamera, Vector3 } from 'three';
import { frameCorners } from 'three/addons/utils/CameraUtils.js';

import {
  checkWall, eyeDistance, eyePositions, frustum, multiply, projectionMatrix, projectPoint, viewMatrix,
} from '../src/offaxis.js';

const FRONT = { name: 'front', lower_left_m: [-1.5, 0, -1.5], lower_right_m: [1.5, 0, -1.5], upper_left_m: [-1.5, 2.5, -1.5] };
// A wall turned 30 degrees about Y and tilted: nothing axis-aligned.
const c = Math.cos(Math.PI / 6); const s = Math.sin(Math.PI / 6);
const SLANTED = {
  name: 'slanted',
  lower_left_m: [-1 * c, 0.2, -1.2 + 1 * s],
  lower_right_m: [1 * c, 0.2, -1.2 - 1 * s],
  upper_left_m: [-1 * c + 0.3 * s, 2.2, -1.2 + 1 * s + 0.3 * c],
};
const near = 0.05; const far = 40;
const close = (a, b, tol = 1e-9) => a.every((v, i) => Math.abs(v - b[i]) <= tol * Math.max(1, Math.abs(b[i])));

test('an eye on the axis of a centred screen has a symmetric frustum', () => {
  const f = frustum(FRONT, [0, 1.25, 1.5], 1); // 3 m in front of a 3 m x 2.5 m screen
  assert.ok(close([f.left, f.right, f.bottom, f.top], [-0.5, 0.5, -1.25 / 3, 1.25 / 3]));
});

test('an eye off to the right sees the screen shifted to its left', () => {
  const f = frustum(FRONT, [1, 1.25, 1.5], 1);
  assert.ok(close([f.left, f.right], [-2.5 / 3, 0.5 / 3]));
});

test('an eye behind the screen is refused', () => {
  assert.throws(() => frustum(FRONT, [0, 1, -2], near), /not in front of the screen/);
  assert.ok(eyeDistance(FRONT, [0, 1, -2]) < 0);
});

for (const wall of [FRONT, SLANTED]) {
  test(`${wall.name}: the screen's corners land on the NDC corners from any eye`, () => {
    for (const eye of [[0, 1.6, 0], [0.7, 1.2, 0.4], [-0.9, 1.9, 0.8]]) {
      const pv = multiply(projectionMatrix(wall, eye, near, far), viewMatrix(wall, eye));
      const upperRight = wall.lower_right_m.map((v, i) => v + wall.upper_left_m[i] - wall.lower_left_m[i]);
      assert.ok(close(projectPoint(pv, wall.lower_left_m).slice(0, 2), [-1, -1], 1e-9));
      assert.ok(close(projectPoint(pv, wall.lower_right_m).slice(0, 2), [1, -1], 1e-9));
      assert.ok(close(projectPoint(pv, wall.upper_left_m).slice(0, 2), [-1, 1], 1e-9));
      assert.ok(close(projectPoint(pv, upperRight).slice(0, 2), [1, 1], 1e-9));
    }
  });

  test(`${wall.name}: three.js frameCorners gives the same matrices`, () => {
    const eye = [0.3, 1.55, 0.6];
    const cam = new PerspectiveCamera(60, 1, near, far);
    cam.position.set(...eye);
    frameCorners(cam, new Vector3(...wall.lower_left_m), new Vector3(...wall.lower_right_m), new Vector3(...wall.upper_left_m));
    cam.updateMatrixWorld();
    assert.ok(close(cam.projectionMatrix.elements, projectionMatrix(wall, eye, near, far), 1e-6));
    assert.ok(close(cam.matrixWorldInverse.elements, viewMatrix(wall, eye), 1e-6));
  });
}

test('eyes sit on the head\'s X axis, the left one at +X (the person\'s left)', () => {
  const { left, right } = eyePositions([0, 1.6, 0], [0, 0, 0, 1], 0.064);
  assert.ok(close(left, [0.032, 1.6, 0]) && close(right, [-0.032, 1.6, 0]));
  const yaw90 = [0, Math.SQRT1_2, 0, Math.SQRT1_2]; // facing +X: the left is -Z
  const turned = eyePositions([1, 1.6, 2], yaw90, 0.064);
  assert.ok(close(turned.left, [1, 1.6, 2 - 0.032], 1e-7));
});

test('walls with bad corners are refused', () => {
  assert.equal(checkWall(FRONT), FRONT);
  assert.throws(() => checkWall({ ...FRONT, upper_left_m: [-1.5, 2.5] }), /3 finite numbers/);
  assert.throws(() => checkWall({ ...FRONT, upper_left_m: [-1, 2.5, -1.5] }), /right angles/);
});
