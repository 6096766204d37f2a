// The drawn fighters of a scene, one body per fighter id, kept in step with the stream's
// samples: a new generation (character change) gets a new body, a fighter gone from the
// samples loses its body. `kind` 'skin' draws the server's skinned glTF body, 'capsules'
// the debug mannequin of body.js (also drawn while a skinned body is still loading, or if
// the server has none). The viewer, the CAVE walls and the supervisor's preview share it.
import { FighterBody } from './body.js';
import { BODY_KINDS } from './options.js';
import { BodyLibrary, SkinBody } from './skin.js';

export class FighterSet {
  /**
   * scene: where bodies go; skeletonFor(id, generation): the stream's fighter entry or null;
   * quality: the skinned bodies' level of detail and shadow (gpu.js bodyQuality).
   */
  constructor(scene, skeletonFor, kind = 'skin', { lod = 0, castShadow = true } = {}) {
    if (!BODY_KINDS.includes(kind)) throw new Error(`unknown body ${kind}; expected ${BODY_KINDS.join(', ')}`);
    this.scene = scene;
    this.skeletonFor = skeletonFor;
    this.kind = kind;
    this.library = new BodyLibrary(undefined, lod);
    this.castShadow = castShadow;
    this.bodies = new Map();
  }

  /** Pose every fighter of an interpolated sample (interpolation.sampleAt). */
  pose(sample) {
    for (const f of sample.fighters) {
      const fighter = this.skeletonFor(f.fighter_id, f.generation);
      if (!fighter) continue; // a character change not seen yet: keep the last body this tick
      this.bodyFor(fighter).setPose(f.root_position_m, f.local_rotations);
    }
    for (const [id, body] of this.bodies) {
      if (!sample.fighters.some((f) => f.fighter_id === id)) { body.dispose(); this.bodies.delete(id); }
    }
  }

  bodyFor(fighter) {
    let body = this.bodies.get(fighter.id);
    const stale = !body || body.generation !== fighter.generation;
    const upgrade = this.kind === 'skin' && body?.kind === 'capsules' && this.library.get(fighter.character);
    if (stale || upgrade) {
      body?.dispose();
      body = this.make(fighter);
      this.bodies.set(fighter.id, body);
      this.scene.add(body.group);
    }
    return body;
  }

  make(fighter) {
    const gltf = this.kind === 'skin' ? this.library.get(fighter.character) : null;
    if (gltf) {
      try { return new SkinBody(fighter, gltf, this.castShadow); } catch (err) {
        this.library.failed.set(fighter.character, err.message);
        this.library.loaded.delete(fighter.character);
        console.warn('sparring:', err.message);
      }
    }
    return new FighterBody(fighter);
  }

  clear() {
    this.bodies.forEach((b) => b.dispose());
    this.bodies.clear();
  }

  values() { return this.bodies.values(); }
}
