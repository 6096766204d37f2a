// The headset as the tracker (issue 13). In a WebXR immersive session, each XR frame's
// viewer pose (the head) and the controllers' grip poses (left -> hand_left, right ->
// hand_right) are turned into the room's world frame by a floor calibration and handed to a
// link (tracker-link.js: /ws/tracker) at most `rate_hz` times a second, with the frame's time.
//
// The floor calibration is a rigid transform from the XR reference space ("local-floor":
// Y up, metres, floor at 0) to the world frame: a turn about Y and a shift along the floor,
//   world = R_y(yaw_rad) · xr + (x_m, 0, z_m),
// with no scaling and no change of height. One click (calibrate()) defines it from the
// headset's pose at that moment: the user stands at the room's start point, facing the
// fighter (DEFAULT_START: (0, 1.0) on the floor facing -Z, where the server places the
// fighter 2 m in front of them at (0, 0, -1)). It is kept in localStorage.
//
// Orientation: WebXR poses look along their -Z, the project's bodies along +Z (the fighters'
// convention, the viewer's head marker and head-coupled eyes): a body's world rotation is
// R_y(yaw) · q_xr · (half a turn about Y), so its +Z is where it points.
//
// What it reads is anything shaped like an XRFrame: frame.getViewerPose(space) and
// frame.getPose(source.gripSpace, space) give null or {transform: {position: {x, y, z},
// orientation: {x, y, z, w}}, emulatedPosition}; frame.session.inputSources lists
// {handedness, gripSpace, gamepad}. A scripted pose source drives it exactly as a headset.
import { rotate } from './offaxis.js';

export const DEFAULT_START = Object.freeze({ x_m: 0, z_m: 1.0, yaw_rad: Math.PI });
export const DEFAULT_RATE_HZ = 90;
export const STORAGE_KEY = 'sparring-xr-floor';
export const HANDS = Object.freeze({ left: 'hand_left', right: 'hand_right' });
export const CALIBRATE_BUTTON = 3; // xr-standard gamepad: the thumbstick pressed
const HALF_TURN_Y = [0, 1, 0, 0];
const MIN_LEVEL = 0.3; // the gaze's horizontal part: below it (> 72 deg up or down) no yaw
const SLACK_MS = 1; // a frame this early is on time (frame times jitter)

/** The Hamilton product a · b of quaternions (x, y, z, w): b first, then a. */
export function qmul(a, b) {
  const [ax, ay, az, aw] = a; const [bx, by, bz, bw] = b;
  return [
    aw * bx + ax * bw + ay * bz - az * by,
    aw * by - ax * bz + ay * bw + az * bx,
    aw * bz + ax * by - ay * bx + az * bw,
    aw * bw - ax * bx - ay * by - az * bz,
  ];
}

export const yawQuat = (yaw_rad) => [0, Math.sin(yaw_rad / 2), 0, Math.cos(yaw_rad / 2)];

/** The yaw (about +Y, from +Z) of where an XR pose looks (its -Z); throws if straight up/down. */
export function gazeYaw(q) {
  const [x, , z] = rotate(q, [0, 0, -1]);
  if (Math.hypot(x, z) < MIN_LEVEL) throw new Error('look ahead towards the fighter, not up or down, to calibrate');
  return Math.atan2(x, z);
}

function turn(yaw_rad, [x, y, z]) {
  const c = Math.cos(yaw_rad); const s = Math.sin(yaw_rad);
  return [c * x + s * z, y, -s * x + c * z];
}

/** The calibration putting XR pose `head` ({p, q}) at `start`, looking along start.yaw_rad. */
export function calibrationFor(head, start = DEFAULT_START) {
  const yaw_rad = start.yaw_rad - gazeYaw(head.q);
  const [x, , z] = turn(yaw_rad, head.p);
  return { yaw_rad, x_m: start.x_m - x, z_m: start.z_m - z };
}

/** An XR pose ({p, q}) in the world frame ({p, q}, the body's +Z where it points). */
export function toWorld(cal, pose) {
  const [x, y, z] = turn(cal.yaw_rad, pose.p);
  return { p: [x + cal.x_m, y, z + cal.z_m], q: qmul(qmul(yawQuat(cal.yaw_rad), pose.q), HALF_TURN_Y) };
}

/** The world origin in the XR space: the XRRigidTransform for getOffsetReferenceSpace, whose
 * poses are then world-frame ones (three.js then draws the room on the real floor). */
export function originOffset(cal) {
  const [x, y, z] = turn(-cal.yaw_rad, [-cal.x_m, 0, -cal.z_m]);
  const [qx, qy, qz, qw] = yawQuat(-cal.yaw_rad);
  return { position: { x, y, z, w: 1 }, orientation: { x: qx, y: qy, z: qz, w: qw } };
}

/** A stored calibration, or null if there is none or it is not three finite numbers. */
export function loadCalibration(storage) {
  let cal;
  try { cal = JSON.parse(storage?.getItem(STORAGE_KEY) ?? 'null'); } catch { return null; }
  const ok = cal && ['yaw_rad', 'x_m', 'z_m'].every((k) => Number.isFinite(cal[k]));
  return ok ? { yaw_rad: cal.yaw_rad, x_m: cal.x_m, z_m: cal.z_m } : null;
}

/** {p: [x, y, z], q: [x, y, z, w]} of an XRPose, or null if there is none or it is a guess. */
export function poseOf(xrPose) {
  if (!xrPose || xrPose.emulatedPosition) return null; // tracking lost: a held or modelled place
  const { position: p, orientation: o } = xrPose.transform;
  return { p: [p.x, p.y, p.z], q: [o.x, o.y, o.z, o.w] };
}

/** The XR poses of one frame by body name (head, hand_left, hand_right), those it has. */
export function framePoses(frame, space) {
  const poses = {};
  const head = poseOf(frame.getViewerPose(space));
  if (head) poses.head = head;
  for (const source of frame.session?.inputSources ?? []) {
    const name = HANDS[source.handedness];
    const grip = name && source.gripSpace ? poseOf(frame.getPose(source.gripSpace, space)) : null;
    if (grip) poses[name] = grip;
  }
  return poses;
}

const round = (v, scale) => Math.round(v * scale) / scale;

/** The wire's body entry: 10 µm and 1e-6 are far below what a headset resolves. */
export function bodyEntry(name, world) {
  return { name, p: world.p.map((v) => round(v, 1e5)), q: world.q.map((v) => round(v, 1e6)) };
}

export class XrTracker {
  /**
   * link: {start(), stop(), send(msg) -> bool} (a TrackerLink). storage: localStorage or
   * alike (null: not kept). onCalibration(cal or null): the calibration changed.
   */
  constructor({ link, storage = null, start = DEFAULT_START, rate_hz = DEFAULT_RATE_HZ,
    timeOrigin_ms = performance.timeOrigin, onCalibration = null }) {
    Object.assign(this, { link, storage, start, timeOrigin_ms, onCalibration });
    this.period_ms = 1000 / rate_hz;
    this.calibration = loadCalibration(storage);
    this.head = null; // the newest XR head pose, for calibrate()
    this.due_ms = -Infinity;
    this.pressed = {};
    this.sent = 0;
    this.lastMessage = null;
    this.lastError = null;
  }

  startSending() { this.link.start(); }

  stopSending() { this.link.stop(); this.head = null; }

  /** Take one XR frame (`time_ms`: its timestamp); true if a message was sent for it. */
  frame(time_ms, frame, space) {
    const poses = framePoses(frame, space);
    if (poses.head) this.head = poses.head;
    this.watchButtons(frame);
    if (!this.calibration || time_ms < this.due_ms - SLACK_MS) return false;
    const bodies = Object.entries(poses).map(([name, pose]) => bodyEntry(name, toWorld(this.calibration, pose)));
    if (!bodies.length) return false;
    this.due_ms = Math.max(this.due_ms + this.period_ms, time_ms);
    this.lastMessage = { type: 'pose', t_ms: this.timeOrigin_ms + time_ms, bodies };
    const sent = this.link.send(this.lastMessage);
    this.sent += sent ? 1 : 0;
    return sent;
  }

  /** In the headset (no page to click): a thumbstick pressed down calibrates, once a press. */
  watchButtons(frame) {
    for (const source of frame.session?.inputSources ?? []) {
      const down = Boolean(source.gamepad?.buttons?.[CALIBRATE_BUTTON]?.pressed);
      if (down && !this.pressed[source.handedness]) this.tryCalibrate();
      this.pressed[source.handedness] = down;
    }
  }

  tryCalibrate() {
    try { this.calibrate(); } catch (err) { this.lastError = err.message; }
  }

  /** The headset's newest pose becomes the start point, facing the fighter (kept, applied). */
  calibrate() {
    if (!this.head) throw new Error('no headset pose yet: enter VR first');
    this.setCalibration(calibrationFor(this.head, this.start));
    this.lastError = null;
    return this.calibration;
  }

  /** Drop the calibration (its XR space was reset): nothing is sent until the next one. */
  forget() { this.setCalibration(null); }

  setCalibration(cal) {
    this.calibration = cal;
    if (cal) this.storage?.setItem(STORAGE_KEY, JSON.stringify(cal));
    else this.storage?.removeItem(STORAGE_KEY);
    this.onCalibration?.(cal);
  }
}
