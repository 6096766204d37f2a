// A fighter drawn as a shaded body from the stream's skeleton: one Object3D per joint (so
// the local rotations of a frame apply as they come), a capsule per bone, a sphere per
// joint, and a head with a face so one sees where the fighter looks. Sizes follow the
// skeleton's own proportions, so a character change is visible as a different body.
import * as THREE from 'three';

export const BODY_COLOUR = 0xd4531c; // the uniform: a saturated orange no other object uses
const JOINT_COLOUR = 0x3b2b22;
const SKIN_COLOUR = 0xd9ae86;
const REFERENCE_HEIGHT_M = 1.75; // the radii below are for a body of this height

// Bone radius (m, at the reference height) by the name of the bone's child joint. The torso
// bones are widened across the shoulders and flattened front to back.
const BONES = [
  [/^(spine|chest|abdomen)/i, 0.105, [1.45, 1, 0.8]],
  [/neck/i, 0.1, [1.55, 1, 0.75]], // the bone that ends at the neck is the upper chest
  [/^head$/i, 0.045], // the neck itself ends at the head joint
  [/shoulder|clavicle|collar/i, 0.05],
  [/forearm|lowerarm|elbow/i, 0.042], [/hand|wrist/i, 0.038], [/fist|finger/i, 0.036],
  [/arm/i, 0.05],
  [/upleg|thigh|hip/i, 0.078], [/leg|knee|shin|calf/i, 0.058], [/foot|ankle/i, 0.045],
  [/toe/i, 0.038],
];

function boneStyle(childName, parentName) {
  // A bone ends at its child joint; LeftArm etc. end the clavicle, so name bones by parent
  // for the limbs (the upper arm ends at the forearm joint, the thigh at the leg joint).
  const byParent = /arm|leg|foot|hand|toebase/i.test(parentName) ? parentName : childName;
  for (const [pattern, radius, scale] of BONES) {
    if (pattern.test(byParent)) return { radius, scale: scale ?? [1, 1, 1] };
  }
  return { radius: 0.045, scale: [1, 1, 1] };
}

/** Rest-pose height (m): lowest to highest joint, plus the head above the top joint. */
export function restHeight(skeleton) {
  const { parents, offsets_m: offsets } = skeleton;
  const y = [];
  parents.forEach((p, j) => { y.push((p < 0 ? 0 : y[p]) + offsets[j][1]); });
  const top = Math.max(...y); const bottom = Math.min(...y);
  return (top - bottom) * 1.12; // the skull above the head joint is about 12 % of the height
}

function material(colour, roughness = 0.55) {
  return new THREE.MeshStandardMaterial({ color: colour, roughness, metalness: 0.05 });
}

function shaded(mesh) {
  mesh.castShadow = true;
  mesh.receiveShadow = true;
  return mesh;
}

/** The shaded body of one fighter; `group` goes into the scene, `setPose` moves it. */
export class FighterBody {
  constructor(fighter) {
    const skeleton = fighter.skeleton;
    this.kind = 'capsules';
    this.id = fighter.id;
    this.character = fighter.character;
    this.generation = fighter.generation;
    this.jointCount = skeleton.joints.length;
    this.scale = restHeight(skeleton) / REFERENCE_HEIGHT_M;
    this.materials = { body: material(BODY_COLOUR), joint: material(JOINT_COLOUR, 0.7), skin: material(SKIN_COLOUR, 0.8) };
    this.geometries = [];
    this.group = new THREE.Group();
    this.group.name = `fighter ${fighter.id} (${fighter.character})`;
    this.joints = skeleton.joints.map((name, j) => {
      const node = new THREE.Object3D();
      node.name = name;
      node.position.fromArray(skeleton.offsets_m[j]);
      return node;
    });
    skeleton.parents.forEach((p, j) => (p < 0 ? this.group : this.joints[p]).add(this.joints[j]));
    skeleton.parents.forEach((p, j) => { if (p >= 0) this.addBone(skeleton, p, j); });
    this.joints.forEach((node, j) => this.addJoint(node, skeleton, j));
    const head = skeleton.joints.findIndex((n) => /^head$/i.test(n));
    this.addHead(this.joints[head >= 0 ? head : this.jointCount - 1]);
  }

  geometry(g) { this.geometries.push(g); return g; }

  addBone(skeleton, p, j) {
    const offset = new THREE.Vector3().fromArray(skeleton.offsets_m[j]);
    const length = offset.length();
    if (length < 0.02 * this.scale) return; // a joint that only re-orients: no bone to draw
    const { radius, scale } = boneStyle(skeleton.joints[j], skeleton.joints[p]);
    const r = radius * this.scale;
    const torso = scale[0] !== 1; // torso pieces overlap their neighbours into one smooth trunk
    const body = torso ? length : Math.max(length - 2 * r * 0.6, 0.001); // limbs: ends just past the joints
    const mesh = shaded(new THREE.Mesh(this.geometry(new THREE.CapsuleGeometry(r, body, 4, 12)), this.materials.body));
    mesh.name = `bone ${skeleton.joints[p]}-${skeleton.joints[j]}`;
    mesh.position.copy(offset).multiplyScalar(0.5);
    mesh.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), offset.clone().normalize());
    mesh.scale.set(...scale);
    this.joints[p].add(mesh);
  }

  addJoint(node, skeleton, j) {
    const children = skeleton.parents.filter((p) => p === j).length;
    if (children === 0 && !/fist|hand/i.test(skeleton.joints[j])) return; // tips: the capsule's end
    const { radius } = boneStyle(skeleton.joints[j], skeleton.joints[Math.max(skeleton.parents[j], 0)]);
    const r = Math.min(radius, 0.06) * 1.12 * this.scale;
    const ball = shaded(new THREE.Mesh(this.geometry(new THREE.SphereGeometry(r, 14, 10)), this.materials.joint));
    ball.name = `joint ${skeleton.joints[j]}`;
    node.add(ball);
  }

  addHead(node) {
    const s = this.scale;
    const head = new THREE.Group();
    head.name = 'head';
    head.position.set(0, 0.095 * s, 0.01 * s);
    const skull = shaded(new THREE.Mesh(this.geometry(new THREE.SphereGeometry(0.1 * s, 24, 16)), this.materials.skin));
    skull.scale.set(0.9, 1.08, 1);
    const band = shaded(new THREE.Mesh(this.geometry(new THREE.TorusGeometry(0.092 * s, 0.014 * s, 8, 24)), this.materials.body));
    band.rotation.x = Math.PI / 2;
    band.position.y = 0.035 * s;
    const nose = shaded(new THREE.Mesh(this.geometry(new THREE.BoxGeometry(0.03 * s, 0.04 * s, 0.05 * s)), this.materials.skin));
    nose.position.set(0, -0.01 * s, 0.095 * s); // +Z: where the fighter faces
    const eyes = [1, -1].map((side) => {
      const eye = new THREE.Mesh(this.geometry(new THREE.SphereGeometry(0.014 * s, 8, 6)), this.materials.joint);
      eye.position.set(side * 0.035 * s, 0.02 * s, 0.085 * s);
      return eye;
    });
    head.add(skull, band, nose, ...eyes);
    node.add(head);
  }

  /** Pose from a frame block: the root joint at `root_position_m` (world), local rotations x,y,z,w. */
  setPose(root, rotations) {
    this.joints[0].position.set(root[0], root[1], root[2]);
    for (let j = 0; j < this.jointCount; j += 1) {
      this.joints[j].quaternion.set(rotations[4 * j], rotations[4 * j + 1], rotations[4 * j + 2], rotations[4 * j + 3]);
    }
  }

  /** World bounding box of what is drawn (THREE.Box3). */
  bounds() {
    this.group.updateMatrixWorld(true);
    return new THREE.Box3().setFromObject(this.group, true);
  }

  dispose() {
    this.group.removeFromParent();
    this.geometries.forEach((g) => g.dispose());
    Object.values(this.materials).forEach((m) => m.dispose());
  }
}
