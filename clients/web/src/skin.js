// A fighter drawn as the server's skinned body (GET /api/characters/NAME/body.glb, glTF 2.0):
// one closed surface bound to a bone per stream joint, posed by setting each frame's local
// rotations on the bones (three.js SkinnedMesh: linear blend skinning, as glTF specifies,
// so every glTF reader deforms it the same way). Soft contact shadows lie under the feet,
// darker the closer a foot is to the floor. Same face as FighterBody (body.js): group,
// joints, setPose, bounds, dispose.
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { clone } from 'three/addons/utils/SkeletonUtils.js';

const FEET = [['LeftFoot', 'LeftToeBase'], ['RightFoot', 'RightToeBase']];
const SHADOW_FADE_M = 0.3; // a foot this far above its resting height casts no contact shadow
const SHADOW_OPACITY = 0.55;

export function bodyUrl(character, lod = 0) { return `/api/characters/${encodeURIComponent(character)}/body.glb?lod=${lod}`; }

/** Loads each character's body once; `get(name)` is the glTF once loaded, else null. */
export class BodyLibrary {
  constructor(loader = new GLTFLoader(), lod = 0) {
    this.loader = loader;
    this.lod = lod; // the level of detail asked of the server (0 fine, 1 coarse)
    this.loaded = new Map(); // name -> gltf
    this.failed = new Map(); // name -> reason (kept: no retry storm against a server without bodies)
    this.pending = new Set();
  }

  get(name) {
    if (this.loaded.has(name) || this.failed.has(name)) return this.loaded.get(name) ?? null;
    if (!this.pending.has(name)) {
      this.pending.add(name);
      this.loader.loadAsync(bodyUrl(name, this.lod))
        .then((gltf) => this.loaded.set(name, gltf))
        .catch((err) => { this.failed.set(name, err.message); console.warn(`sparring: no skinned body for ${name}:`, err.message); })
        .finally(() => this.pending.delete(name));
    }
    return null;
  }
}

function contactTexture() {
  const size = 64;
  const canvas = document.createElement('canvas');
  canvas.width = size; canvas.height = size;
  const g = canvas.getContext('2d');
  const grad = g.createRadialGradient(size / 2, size / 2, 0, size / 2, size / 2, size / 2);
  grad.addColorStop(0, 'rgba(0,0,0,1)');
  grad.addColorStop(0.55, 'rgba(0,0,0,0.55)');
  grad.addColorStop(1, 'rgba(0,0,0,0)');
  g.fillStyle = grad;
  g.fillRect(0, 0, size, size);
  return new THREE.CanvasTexture(canvas);
}

let sharedShadow = null; // one texture and geometry for every contact shadow
function shadowParts() {
  sharedShadow ??= { map: contactTexture(), geometry: new THREE.PlaneGeometry(1, 1).rotateX(-Math.PI / 2) };
  return sharedShadow;
}

/** The skinned body of one fighter, cloned from its character's glTF. */
export class SkinBody {
  /** castShadow: whether the body casts the light's shadow (besides its contact shadows). */
  constructor(fighter, gltf, castShadow = true) {
    const names = fighter.skeleton.joints;
    this.kind = 'skin';
    this.id = fighter.id;
    this.character = fighter.character;
    this.generation = fighter.generation;
    this.group = clone(gltf.scene);
    this.group.name = `fighter ${fighter.id} (${fighter.character})`;
    this.mesh = this.group.getObjectByProperty('isSkinnedMesh', true);
    if (!this.mesh) throw new Error(`the body of ${fighter.character} has no skinned mesh`);
    this.joints = this.mesh.skeleton.bones;
    if (this.joints.length !== names.length || this.joints.some((b, j) => b.name !== names[j])) {
      throw new Error(`the body of ${fighter.character} is bound to other joints than the stream's skeleton`);
    }
    this.jointCount = names.length;
    Object.assign(this.mesh, { frustumCulled: false, castShadow, receiveShadow: true }); // bounds move with the bones
    this.look = { gi: this.mesh.userData.gi, belt: this.mesh.userData.belt };
    this.strikeVertices = this.mesh.userData.strike_vertices ?? {};
    this.feet = FEET.map((pair) => pair.map((n) => this.joints[names.indexOf(n)]));
    this.restFoot_m = this.feet.map(([ankle]) => ankle.getWorldPosition(new THREE.Vector3()).y);
    this.shadows = this.feet.map(() => this.contactShadow());
  }

  contactShadow() {
    const { map, geometry } = shadowParts();
    const disc = new THREE.Mesh(geometry, new THREE.MeshBasicMaterial({ map, transparent: true, depthWrite: false, opacity: SHADOW_OPACITY }));
    disc.name = 'contact shadow';
    disc.renderOrder = 1; // over the floor and its grid
    this.group.add(disc);
    return disc;
  }

  /** Pose from a frame block: the root joint at `root_position_m` (world), local rotations x,y,z,w. */
  setPose(root, rotations) {
    this.joints[0].position.set(root[0], root[1], root[2]);
    for (let j = 0; j < this.jointCount; j += 1) {
      this.joints[j].quaternion.set(rotations[4 * j], rotations[4 * j + 1], rotations[4 * j + 2], rotations[4 * j + 3]);
    }
    this.group.updateMatrixWorld(true);
    this.placeShadows();
  }

  placeShadows() {
    const a = new THREE.Vector3(); const b = new THREE.Vector3();
    this.feet.forEach(([ankle, ball], i) => {
      ankle.getWorldPosition(a); ball.getWorldPosition(b);
      const lift = Math.max(Math.min(a.y - this.restFoot_m[i], b.y), 0);
      const disc = this.shadows[i];
      disc.position.set((a.x + b.x) / 2, 0.004, (a.z + b.z) / 2);
      const length = Math.hypot(a.x - b.x, a.z - b.z) + 0.22;
      disc.scale.set(0.2 + 0.1 * lift / SHADOW_FADE_M, 1, length);
      disc.rotation.y = Math.atan2(b.x - a.x, b.z - a.z);
      disc.material.opacity = SHADOW_OPACITY * Math.max(0, 1 - lift / SHADOW_FADE_M);
    });
  }

  /** World positions ([x, y, z]) of vertices, skinned by the current pose (the CPU's LBS). */
  vertices(indices) {
    this.group.updateMatrixWorld(true);
    const v = new THREE.Vector3();
    return indices.map((i) => this.mesh.getVertexPosition(i, v).applyMatrix4(this.mesh.matrixWorld).toArray());
  }

  /** The lowest skinned vertex's height (m) in the current pose. */
  lowest_m() {
    this.group.updateMatrixWorld(true);
    const v = new THREE.Vector3();
    let low = Infinity;
    const n = this.mesh.geometry.attributes.position.count;
    for (let i = 0; i < n; i += 1) low = Math.min(low, this.mesh.getVertexPosition(i, v).applyMatrix4(this.mesh.matrixWorld).y);
    return low;
  }

  /** World bounding box of the skinned surface (THREE.Box3). */
  bounds() {
    this.group.updateMatrixWorld(true);
    return new THREE.Box3().setFromObject(this.mesh, true);
  }

  dispose() { // the geometry and material are the library's, shared by every fighter of this character
    this.group.removeFromParent();
    this.shadows.forEach((d) => d.material.dispose());
  }
}
