// Smooth motion between 60 Hz ticks, and one shared notion of "now" for every render node.
// The server stamps each frame with its server time. A client maps its own clock onto the
// server's (the smallest arrival delay seen is the best estimate of the offset), then draws
// the pose at a fixed lag behind the estimated server "now", interpolated between the two
// frames around that instant. Every wall of a CAVE doing this draws the same server instant,
// hence the same frame id, at the same wall-clock time, without talking to the others.
// Pure: times are passed in (seconds), nothing reads a clock.

/**
 * Maps local seconds to server seconds. The offset (local - server) is the smallest arrival
 * delay seen: it drops at once to a faster arrival and otherwise rises only slowly (clock drift
 * is parts per million), so a busy page whose frames all arrive late keeps its best estimate.
 */
export class ServerClock {
  constructor(drift = 1e-3) {
    this.drift = drift; // how fast (s per s) the estimate may creep up, far above real drift
    this.reset();
  }

  reset() { this.offset = null; this.lastArrival_s = null; }

  observe(serverTime_s, arrival_s) {
    const sample = arrival_s - serverTime_s;
    const aged = this.offset === null ? sample : this.offset + this.drift * Math.max(arrival_s - this.lastArrival_s, 0);
    this.offset = Math.min(aged, sample);
    this.lastArrival_s = arrival_s;
  }

  get ready() { return this.offset !== null; }

  /** Local seconds minus server seconds (null before the first frame). */
  get offset_s() { return this.offset; }

  serverTime(local_s) { return local_s - this.offset; }

  localTime(server_s) { return server_s + this.offset; }
}

/** The newest frames, in server-time order, and the pair around a given server instant. */
export class FrameHistory {
  constructor(capacity = 300) { // 5 s at 60 Hz
    this.capacity = capacity;
    this.frames = [];
  }

  reset() { this.frames = []; }

  get newest() { return this.frames.length ? this.frames[this.frames.length - 1] : null; }

  /** Keep `frame` (a decoded frame); one that is not newer than the newest is dropped. */
  push(frame) {
    const last = this.newest;
    if (last && frame.server_time_s <= last.server_time_s) return false;
    this.frames.push(frame);
    if (this.frames.length > this.capacity) this.frames.shift();
    return true;
  }

  /**
   * {a, b, alpha} with a.server_time_s <= t < b.server_time_s and alpha in [0, 1)
   * (b is null and alpha 0 past the newest frame: hold it; null before the oldest).
   */
  at(t_s) {
    const f = this.frames;
    if (!f.length || t_s < f[0].server_time_s) return null;
    let lo = 0;
    let hi = f.length - 1;
    if (t_s >= f[hi].server_time_s) return { a: f[hi], b: null, alpha: 0 };
    while (hi - lo > 1) { // invariant: f[lo].t <= t < f[hi].t
      const mid = (lo + hi) >> 1;
      if (f[mid].server_time_s <= t_s) lo = mid; else hi = mid;
    }
    const ta = f[lo].server_time_s;
    return { a: f[lo], b: f[hi], alpha: (t_s - ta) / (f[hi].server_time_s - ta) };
  }
}

/** Spherical interpolation of quaternions (x, y, z, w) at a[i..i+4] and b[i..i+4], into out. */
export function slerpInto(out, a, b, i, t) {
  let bx = b[i]; let by = b[i + 1]; let bz = b[i + 2]; let bw = b[i + 3];
  let cos = a[i] * bx + a[i + 1] * by + a[i + 2] * bz + a[i + 3] * bw;
  if (cos < 0) { bx = -bx; by = -by; bz = -bz; bw = -bw; cos = -cos; } // the short way
  let wa = 1 - t;
  let wb = t;
  if (cos < 0.9995) { // otherwise nearly equal: linear is exact enough and avoids 0/0
    const angle = Math.acos(cos);
    const s = Math.sin(angle);
    wa = Math.sin((1 - t) * angle) / s;
    wb = Math.sin(t * angle) / s;
  }
  const x = wa * a[i] + wb * bx; const y = wa * a[i + 1] + wb * by;
  const z = wa * a[i + 2] + wb * bz; const w = wa * a[i + 3] + wb * bw;
  const n = Math.hypot(x, y, z, w);
  out[i] = x / n; out[i + 1] = y / n; out[i + 2] = z / n; out[i + 3] = w / n;
}

/**
 * One fighter's pose at alpha between its blocks fa and fb ({root_position_m, local_rotations}).
 * fb null, or of another generation or joint count (a character change): fa as it is.
 * Returns {root_position_m, local_rotations} as new Float32Arrays.
 */
export function interpolateFighter(fa, fb, alpha) {
  const root = Float32Array.from(fa.root_position_m);
  const rotations = Float32Array.from(fa.local_rotations);
  if (!fb || fb.generation !== fa.generation || fb.joint_count !== fa.joint_count || alpha <= 0) {
    return { root_position_m: root, local_rotations: rotations };
  }
  for (let k = 0; k < 3; k += 1) root[k] += alpha * (fb.root_position_m[k] - root[k]);
  for (let i = 0; i < rotations.length; i += 4) slerpInto(rotations, fa.local_rotations, fb.local_rotations, i, alpha);
  return { root_position_m: root, local_rotations: rotations };
}

/** Linear interpolation of two 3-vectors (head, target markers). */
export function lerp3(a, b, alpha) {
  return [0, 1, 2].map((k) => a[k] + alpha * (b[k] - a[k]));
}

/**
 * Everything to draw at server time t_s: {frame_id, server_time_s, tracking, head_valid,
 * head_position_m, head_rotation, target_valid, target_position_m, fighters: [{fighter_id,
 * state, generation, root_position_m, local_rotations}]}, or null with no frame yet.
 * frame_id is the id of the frame at or just before t_s (the one a debug corner shows).
 */
export function sampleAt(history, t_s) {
  const pair = history.at(t_s);
  if (!pair) return null;
  const { a, b, alpha } = pair;
  const blocks = new Map((b ? b.fighters : []).map((f) => [f.fighter_id, f]));
  const headB = b && b.head_valid && a.head_valid ? b : null;
  const head = new Float32Array(4);
  if (headB) slerpInto(head, a.head_rotation, headB.head_rotation, 0, alpha); else head.set(a.head_rotation);
  return {
    frame_id: a.frame_id,
    server_time_s: t_s,
    tracking: a.tracking,
    head_valid: a.head_valid,
    head_position_m: headB ? lerp3(a.head_position_m, headB.head_position_m, alpha) : Array.from(a.head_position_m),
    head_rotation: Array.from(head),
    target_valid: a.target_valid,
    target_position_m: Array.from(a.target_position_m), // frozen: never interpolated
    fighters: a.fighters.map((fa) => ({
      fighter_id: fa.fighter_id,
      state: fa.state,
      generation: fa.generation,
      ...interpolateFighter(fa, blocks.get(fa.fighter_id) ?? null, alpha),
    })),
  };
}
