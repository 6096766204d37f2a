// The viewer's cameras. Each view gives {mono, left, right} cameras for the current sample:
// - HeadView: the tracked user's (or a CAVE wall's) head-coupled view. The eye is the tracked
//   head and the projection is off-axis for a physical screen in world metres (Kooima, via
//   three.js CameraUtils.frameCorners), so what the user sees lines up with the room.
// - OrbitView: an outside observer's orbit camera; its stereo uses a virtual screen at the
//   orbit target's distance, so the fighter sits at the screen's depth.
// - ElevationView: orthographic side or front elevations (sizes read true; used by tests).
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { frameCorners } from 'three/addons/utils/CameraUtils.js';

import { eyeDistance, eyePositions, screenBasis } from './offaxis.js';

export const NEAR_M = 0.05;
export const FAR_M = 60;
export const DEFAULT_EYE_M = [0, 1.65, 0];
const IDENTITY = [0, 0, 0, 1];

function perspective() { return new THREE.PerspectiveCamera(50, 1, NEAR_M, FAR_M); }

// Off-axis camera at `eye` for the screen with corners (Vector3) pa, pb, pc.
function frameEye(camera, eye, corners) {
  camera.position.set(eye[0], eye[1], eye[2]);
  frameCorners(camera, ...corners, true);
  camera.updateMatrixWorld(true);
}

export class HeadView {
  /** wall: {name, lower_left_m, lower_right_m, upper_left_m}; fixedEye: [x,y,z] or null (tracked). */
  constructor(wall, fixedEye = null) {
    this.kind = 'head';
    this.wall = wall;
    this.fixedEye = fixedEye;
    this.corners = [wall.lower_left_m, wall.lower_right_m, wall.upper_left_m].map((v) => new THREE.Vector3(...v));
    this.aspect = this.corners[1].distanceTo(this.corners[0]) / this.corners[2].distanceTo(this.corners[0]);
    this.cameras = { mono: perspective(), left: perspective(), right: perspective() };
    this.eye = fixedEye ?? DEFAULT_EYE_M;
    this.rotation = IDENTITY;
  }

  update(sample, ipd_m) {
    if (!this.fixedEye && sample?.head_valid) { // lost tracking: keep the last head
      this.eye = sample.head_position_m;
      this.rotation = sample.head_rotation;
    }
    if (eyeDistance(this.wall, this.eye) < NEAR_M) return this.cameras; // behind the screen: keep the last image
    const eyes = this.fixedEye ? this.facingEyes(ipd_m) : eyePositions(this.eye, this.rotation, ipd_m);
    frameEye(this.cameras.mono, this.eye, this.corners);
    frameEye(this.cameras.left, eyes.left, this.corners);
    frameEye(this.cameras.right, eyes.right, this.corners);
    return this.cameras;
  }

  // An untracked eye looks straight at the screen: its eyes lie along the screen's width.
  facingEyes(ipd_m) {
    const { vr } = screenBasis(this.wall);
    const at = (k) => this.eye.map((v, i) => v + k * vr[i] * ipd_m / 2);
    return { left: at(-1), right: at(1) };
  }

  resize() {} // the projection is the screen's, whatever the canvas (the page letterboxes)
}

export class OrbitView {
  constructor(dom) {
    this.kind = 'orbit';
    this.aspect = null; // fills the window
    this.cameras = { mono: perspective(), left: perspective(), right: perspective() };
    this.cameras.mono.position.set(2.7, 1.9, 3.4);
    this.controls = new OrbitControls(this.cameras.mono, dom);
    this.controls.target.set(0, 0.95, 0);
    this.controls.enableDamping = true;
    this.controls.update();
  }

  resize(width, height) {
    this.cameras.mono.aspect = width / height;
    this.cameras.mono.updateProjectionMatrix();
  }

  update(_sample, ipd_m) {
    this.controls.update();
    const cam = this.cameras.mono;
    cam.updateMatrixWorld(true);
    const right = new THREE.Vector3(); const up = new THREE.Vector3(); const back = new THREE.Vector3();
    cam.matrixWorld.extractBasis(right, up, back);
    const d = cam.position.distanceTo(this.controls.target);
    const h = d * Math.tan(THREE.MathUtils.degToRad(cam.fov / 2));
    const w = h * cam.aspect;
    const centre = cam.position.clone().addScaledVector(back, -d);
    const corner = (x, y) => centre.clone().addScaledVector(right, x).addScaledVector(up, y);
    const corners = [corner(-w, -h), corner(w, -h), corner(-w, h)];
    const eye = (k) => cam.position.clone().addScaledVector(right, k * ipd_m / 2).toArray();
    frameEye(this.cameras.left, eye(-1), corners);
    frameEye(this.cameras.right, eye(1), corners);
    return this.cameras;
  }
}

export class ElevationView {
  /** 'side': from world +X looking along -X; 'front': from +Z looking along -Z. */
  constructor(which) {
    this.kind = which;
    this.aspect = null;
    const cam = new THREE.OrthographicCamera(-1, 1, 1, -1, 0.1, 40);
    cam.position.set(which === 'side' ? 12 : 0, 1.15, which === 'side' ? 0 : 12);
    cam.lookAt(0, 1.15, 0);
    this.cameras = { mono: cam, left: null, right: null };
    this.halfHeight_m = 1.55; // shows y from -0.4 m to 2.7 m
  }

  resize(width, height) {
    const cam = this.cameras.mono;
    const h = this.halfHeight_m; const w = h * width / height;
    Object.assign(cam, { left: -w, right: w, top: h, bottom: -h });
    cam.updateProjectionMatrix();
  }

  update() { return this.cameras; }
}
