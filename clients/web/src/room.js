// The room every view shares: the 3 m x 3 m tracked floor, lights with soft shadows, the
// user's head (a sphere with a gaze cone) and the frozen target (a ring and a cross), as in
// the paper's figure 12, plus thin outlines of the configured screens.
import * as THREE from 'three';

export const ROOM_SIZE_M = 3;
export const HEAD_COLOUR = 0x2bb6e0;
export const TARGET_COLOUR = 0x3ccf5a;

function floor() {
  const group = new THREE.Group();
  group.name = 'floor';
  const tiles = new THREE.Mesh(
    new THREE.PlaneGeometry(ROOM_SIZE_M, ROOM_SIZE_M),
    new THREE.MeshStandardMaterial({ color: 0x8a929c, roughness: 0.9 }),
  );
  tiles.rotation.x = -Math.PI / 2;
  tiles.receiveShadow = true;
  const grid = new THREE.GridHelper(ROOM_SIZE_M, 6, 0x3d4650, 0x5c6570); // 0.5 m squares
  grid.position.y = 0.002;
  const beyond = new THREE.Mesh(
    new THREE.PlaneGeometry(40, 40),
    new THREE.MeshStandardMaterial({ color: 0x2a2f38, roughness: 1 }),
  );
  beyond.rotation.x = -Math.PI / 2;
  beyond.position.y = -0.003;
  beyond.receiveShadow = true;
  group.add(beyond, tiles, grid);
  return group;
}

function lights() {
  const group = new THREE.Group();
  group.add(new THREE.HemisphereLight(0xe8eeff, 0x40372f, 1.3));
  const sun = new THREE.DirectionalLight(0xfff4e6, 2.4);
  sun.position.set(2.5, 5, 3.5);
  sun.castShadow = true;
  sun.shadow.mapSize.set(1024, 1024);
  Object.assign(sun.shadow.camera, { left: -3, right: 3, top: 3, bottom: -3, near: 0.5, far: 15 });
  sun.shadow.bias = -0.0005;
  sun.shadow.normalBias = 0.02;
  const fill = new THREE.DirectionalLight(0xdfe8ff, 0.6);
  fill.position.set(-3, 2.5, -2);
  group.add(sun, sun.target, fill);
  return group;
}

function headMarker() {
  const group = new THREE.Group();
  group.name = 'user head';
  const mat = new THREE.MeshStandardMaterial({ color: HEAD_COLOUR, roughness: 0.35, transparent: true, opacity: 0.85 });
  const sphere = new THREE.Mesh(new THREE.SphereGeometry(0.11, 24, 16), mat);
  sphere.castShadow = true;
  const gaze = new THREE.Mesh(new THREE.ConeGeometry(0.04, 0.12, 12), mat);
  gaze.rotation.x = Math.PI / 2; // the cone's tip along +Z: where the head looks
  gaze.position.z = 0.15;
  group.add(sphere, gaze);
  group.visible = false;
  return group;
}

function targetMarker() {
  const group = new THREE.Group();
  group.name = 'target';
  const mat = new THREE.MeshStandardMaterial({ color: TARGET_COLOUR, emissive: 0x0b3a14, roughness: 0.4 });
  const ring = new THREE.Mesh(new THREE.TorusGeometry(0.09, 0.012, 8, 32), mat);
  const bar = new THREE.BoxGeometry(0.22, 0.014, 0.014);
  const across = new THREE.Mesh(bar, mat);
  const up = new THREE.Mesh(bar, mat);
  up.rotation.z = Math.PI / 2;
  const depth = new THREE.Mesh(bar, mat);
  depth.rotation.y = Math.PI / 2;
  group.add(ring, across, up, depth);
  group.visible = false;
  return group;
}

function screenOutline(wall) {
  const [a, b, c] = [wall.lower_left_m, wall.lower_right_m, wall.upper_left_m].map((v) => new THREE.Vector3(...v));
  const d = b.clone().add(c).sub(a);
  const line = new THREE.LineLoop(
    new THREE.BufferGeometry().setFromPoints([a, b, d, c]),
    new THREE.LineBasicMaterial({ color: 0x7d8da8, transparent: true, opacity: 0.5 }),
  );
  line.name = `screen ${wall.name}`;
  return line;
}

/** The scene and its markers: {scene, head, target, setWalls(walls), update(sample)}. */
export function createRoom() {
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0x1b2029);
  const head = headMarker();
  const target = targetMarker();
  const screens = new THREE.Group();
  scene.add(lights(), floor(), head, target, screens);
  return {
    scene,
    head,
    target,
    setWalls(walls) {
      screens.clear();
      walls.forEach((w) => screens.add(screenOutline(w)));
    },
    /** Place the markers from an interpolated sample (interpolation.sampleAt). */
    update(sample) {
      head.visible = sample.head_valid;
      if (sample.head_valid) {
        head.position.fromArray(sample.head_position_m);
        head.quaternion.fromArray(sample.head_rotation);
      }
      target.visible = sample.target_valid;
      if (sample.target_valid) target.position.fromArray(sample.target_position_m);
    },
  };
}
