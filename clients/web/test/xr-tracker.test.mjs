// The headset tracker's floor calibration and frame handling (pure: scripted frames, a fake
// link and storage): hand-checkable cases, rigidity for any yaw, the offset space agreeing
// with the calibration, the send rate, and what is left out.
import assert from 'node:assert/strict';
import { test } from 'node:test';

import { rotate } from '../src/offaxis.js';
import {
  DEFAULT_START, STORAGE_KEY, XrTracker, calibrationFor, gazeYaw, loadCalibration, originOffset, qmul, toWorld, yawQuat,
} from '../src/xr-tracker.js';

const close = (a, b, tol = 1e-9) => a.length === b.length && a.every((v, i) => Math.abs(v - b[i]) <= tol);
const yawed = (yaw_rad) => yawQuat(yaw_rad);
const pitched = (rad) => [Math.sin(rad / 2), 0, 0, Math.cos(rad / 2)];
const gaze = (q) => rotate(q, [0, 0, 1]); // a world body's +Z

/** A scripted XRFrame: a head and the grips, each {p, q} or null. */
function scripted({ head = null, left = null, right = null, emulated = false, buttons = {} } = {}) {
  const xrPose = (pose) => pose && ({
    transform: { position: { x: pose.p[0], y: pose.p[1], z: pose.p[2], w: 1 }, orientation: { x: pose.q[0], y: pose.q[1], z: pose.q[2], w: pose.q[3] } },
    emulatedPosition: emulated,
  });
  const grips = { L: left, R: right };
  const pad = (hand) => ({ buttons: [0, 1, 2, 3].map((i) => ({ pressed: buttons[hand] === i })) });
  return {
    getViewerPose: () => xrPose(head),
    getPose: (space) => xrPose(grips[space]),
    session: { inputSources: [{ handedness: 'left', gripSpace: 'L', gamepad: pad('left') }, { handedness: 'right', gripSpace: 'R', gamepad: pad('right') }] },
  };
}

class FakeLink {
  constructor() { this.messages = []; this.started = false; }
  start() { this.started = true; }
  stop() { this.started = false; }
  send(msg) { this.messages.push(JSON.parse(JSON.stringify(msg))); return true; }
}

class MemoryStorage {
  constructor() { this.items = new Map(); }
  getItem(k) { return this.items.get(k) ?? null; }
  setItem(k, v) { this.items.set(k, String(v)); }
  removeItem(k) { this.items.delete(k); }
}

test('an XR pose looking along -Z has yaw pi; turned a quarter left, pi/2 further', () => {
  assert.ok(Math.abs(Math.abs(gazeYaw([0, 0, 0, 1])) - Math.PI) < 1e-12);
  assert.ok(Math.abs(gazeYaw(yawed(Math.PI / 2)) - -Math.PI / 2) < 1e-12); // -Z turned left is -X
  assert.ok(Math.abs(gazeYaw(qmul(yawed(0.3), pitched(-0.4))) - (0.3 - Math.PI)) < 1e-12); // a nod keeps yaw
  assert.throws(() => gazeYaw(pitched(-Math.PI / 2)), /look ahead/);
});

test('already at the start point facing -Z, the calibration is the identity', () => {
  const cal = calibrationFor({ p: [0, 1.7, 1.0], q: [0, 0, 0, 1] });
  assert.ok(close([cal.yaw_rad, cal.x_m, cal.z_m], [0, 0, 0], 1e-12));
});

test('the headset where calibrated is at the start point, at its own height, facing -Z', () => {
  const head = { p: [0.7, 1.62, -0.4], q: qmul(yawed(0.8), pitched(0.2)) };
  const cal = calibrationFor(head);
  const world = toWorld(cal, head);
  assert.ok(close(world.p, [DEFAULT_START.x_m, 1.62, DEFAULT_START.z_m], 1e-12));
  const [gx, , gz] = gaze(world.q);
  assert.ok(Math.abs(Math.atan2(gx, gz)) > Math.PI - 1e-9); // towards -Z, the fighter
});

test('hand-checked: a quarter turn and a shift', () => {
  // Calibrated at (1, 1.6, 0) looking along XR +X (-Z turned a quarter right, gaze yaw pi/2):
  // a quarter turn left (XR +X becomes world -Z), then the user moved to (0, 1): shift (0, 2).
  const cal = calibrationFor({ p: [1, 1.6, 0], q: yawed(-Math.PI / 2) });
  assert.ok(close([cal.yaw_rad, cal.x_m, cal.z_m], [Math.PI / 2, 0, 2], 1e-12));
  // 1 m ahead of them in XR is 1 m towards -Z in the room; 1 m to their right (XR +Z), +X.
  assert.ok(close(toWorld(cal, { p: [2, 1.6, 0], q: [0, 0, 0, 1] }).p, [0, 1.6, 0], 1e-12));
  assert.ok(close(toWorld(cal, { p: [1, 0, 1], q: [0, 0, 0, 1] }).p, [1, 0, 1], 1e-12));
});

test('the transform is rigid, keeps heights and turns every gaze by the same yaw', () => {
  for (let i = 0; i < 50; i += 1) {
    const yaw = -Math.PI + (2 * Math.PI * i) / 50;
    const cal = calibrationFor({ p: [Math.sin(i), 1.5, Math.cos(3 * i)], q: yawed(yaw) });
    const a = { p: [0.3 * i % 2, 1.1, -0.5], q: qmul(yawed(0.1 * i), pitched(0.3)) };
    const b = { p: [-1, 0.2 * (i % 7), 0.9], q: yawed(-0.2 * i) };
    const [wa, wb] = [toWorld(cal, a), toWorld(cal, b)];
    const dist = (u, v) => Math.hypot(u[0] - v[0], u[1] - v[1], u[2] - v[2]);
    assert.ok(Math.abs(dist(wa.p, wb.p) - dist(a.p, b.p)) < 1e-12);
    assert.equal(wa.p[1], a.p[1]);
    const turned = Math.atan2(gaze(wa.q)[0], gaze(wa.q)[2]) - gazeYaw(a.q);
    assert.ok(Math.abs(Math.sin(turned - cal.yaw_rad)) < 1e-9 && Math.cos(turned - cal.yaw_rad) > 0);
    assert.ok(Math.abs(Math.hypot(...wa.q) - 1) < 1e-12);
  }
});

test('the offset reference space reports world poses: its origin is the world origin in XR', () => {
  const cal = calibrationFor({ p: [0.4, 1.7, -0.9], q: yawed(2.1) });
  const { position, orientation } = originOffset(cal);
  const o = [orientation.x, orientation.y, orientation.z, orientation.w];
  const inv = [-o[0], -o[1], -o[2], o[3]];
  for (const p of [[0, 0, 0], [1, 2, 3], [-0.5, 1.6, 0.25]]) {
    // A pose in the offset space = inverse(originOffset) applied to the XR pose.
    const d = [p[0] - position.x, p[1] - position.y, p[2] - position.z];
    assert.ok(close(rotate(inv, d), toWorld(cal, { p, q: [0, 0, 0, 1] }).p, 1e-12));
  }
  assert.equal(position.y, 0);
});

test('nothing is sent before the calibration; then the bodies in the world frame with the frame time', () => {
  const link = new FakeLink();
  const tracker = new XrTracker({ link, timeOrigin_ms: 1.7e12 });
  const head = { p: [0.5, 1.7, 0.5], q: yawed(0.6) };
  const frame = scripted({ head, left: { p: [0.7, 1.2, 0.3], q: [0, 0, 0, 1] }, right: { p: [0.3, 1.2, 0.3], q: [0, 0, 0, 1] } });
  assert.equal(tracker.frame(100, frame, 'floor'), false);
  assert.deepEqual(link.messages, []);
  tracker.calibrate();
  assert.equal(tracker.frame(112, frame, 'floor'), true);
  const [msg] = link.messages;
  assert.equal(msg.type, 'pose');
  assert.equal(msg.t_ms, 1.7e12 + 112);
  assert.deepEqual(msg.bodies.map((b) => b.name), ['head', 'hand_left', 'hand_right']);
  assert.ok(close(msg.bodies[0].p, [0, 1.7, 1.0], 1e-5));
  const expected = toWorld(tracker.calibration, { p: [0.7, 1.2, 0.3], q: [0, 0, 0, 1] });
  assert.ok(close(msg.bodies[1].p, expected.p, 1e-5) && close(msg.bodies[1].q, expected.q, 1e-6));
});

test('a body whose pose is missing or only guessed is left out; none, nothing is sent', () => {
  const link = new FakeLink();
  const tracker = new XrTracker({ link });
  tracker.frame(0, scripted({ head: { p: [0, 1.6, 0], q: [0, 0, 0, 1] } }), 's');
  tracker.calibrate();
  tracker.frame(20, scripted({ head: { p: [0, 1.6, 0], q: [0, 0, 0, 1] }, right: { p: [0, 1, 0], q: [0, 0, 0, 1] } }), 's');
  assert.deepEqual(link.messages[0].bodies.map((b) => b.name), ['head', 'hand_right']);
  assert.equal(tracker.frame(40, scripted({ head: { p: [0, 1.6, 0], q: [0, 0, 0, 1] }, emulated: true }), 's'), false);
  assert.equal(tracker.frame(60, scripted(), 's'), false);
  assert.equal(link.messages.length, 1);
});

test('at most rate_hz messages a second, whatever the display rate', () => {
  for (const [display_hz, want] of [[120, 90], [90, 90], [72, 72], [60, 60]]) {
    const link = new FakeLink();
    const tracker = new XrTracker({ link, rate_hz: 90 });
    const frame = scripted({ head: { p: [0, 1.6, 1], q: [0, 0, 0, 1] } });
    tracker.frame(0, frame, 's');
    tracker.calibrate();
    link.messages.length = 0;
    for (let i = 1; i <= display_hz * 10; i += 1) tracker.frame(1000 + (i * 1000) / display_hz + 0.3 * Math.sin(i), frame, 's');
    assert.ok(Math.abs(link.messages.length / 10 - want) <= 1, `${display_hz} Hz: ${link.messages.length / 10}/s`);
  }
});

test('the calibration is kept in storage, a damaged one is ignored, forget() removes it', () => {
  const storage = new MemoryStorage();
  const seen = [];
  const first = new XrTracker({ link: new FakeLink(), storage, onCalibration: (c) => seen.push(c) });
  first.frame(0, scripted({ head: { p: [1, 1.6, 1], q: yawed(1) } }), 's');
  const cal = first.calibrate();
  assert.deepEqual(new XrTracker({ link: new FakeLink(), storage }).calibration, cal);
  assert.deepEqual(seen, [cal]);
  first.forget();
  assert.equal(storage.getItem(STORAGE_KEY), null);
  assert.deepEqual(seen, [cal, null]);
  for (const bad of ['{', '{"yaw_rad": 1, "x_m": null, "z_m": 0}', '[]', '"x"']) {
    storage.setItem(STORAGE_KEY, bad);
    assert.equal(loadCalibration(storage), null);
  }
});

test('in the headset, pressing a thumbstick calibrates once per press; without a pose it says why', () => {
  const tracker = new XrTracker({ link: new FakeLink() });
  assert.throws(() => tracker.calibrate(), /no headset pose yet/);
  const head = { p: [0.2, 1.6, 0.2], q: yawed(0.5) };
  tracker.frame(0, scripted({ head, buttons: { left: 3 } }), 's');
  const cal = tracker.calibration;
  assert.ok(cal && close(toWorld(cal, head).p, [0, 1.6, 1], 1e-12));
  tracker.frame(20, scripted({ head: { p: [0, 1.6, 0], q: [0, 0, 0, 1] }, buttons: { left: 3 } }), 's'); // still held
  assert.equal(tracker.calibration, cal);
  tracker.frame(40, scripted({ head: { p: [0, 1.6, 0], q: pitched(-1.5) }, buttons: { right: 3 } }), 's');
  assert.equal(tracker.calibration, cal);
  assert.match(tracker.lastError, /look ahead/);
});
