// Sparring stream protocol, version 1: decoder for the browser viewer and Node 20.
// The spec is protocol/README.md; protocol/vectors/*.json are the shared test vectors.
// No dependencies. Floats are little-endian; every float32 array in a frame starts on a
// multiple of 4 bytes, so on little-endian hosts the arrays are Float32Array views of the
// received buffer (no copies). Field names match the spec (snake_case, unit suffixes).

export const PROTOCOL_VERSION = 1;
export const MAGIC = 'SPRF';
export const HEADER_BYTES = 64;
export const FIGHTER_HEADER_BYTES = 20;
export const JOINT_BYTES = 16;
export const TRACKING = Object.freeze(['lost', 'ok']);
export const STATES = Object.freeze(['guard', 'moving', 'striking', 'retracting', 'holding', 'defending']);
export const ORDERS = Object.freeze(['kick-left', 'kick-right', 'punch-left', 'punch-right']);

const FLAG_HEAD_VALID = 0x01;
const FLAG_TARGET_VALID = 0x02;
const LITTLE_ENDIAN_HOST = new Uint8Array(new Uint32Array([1]).buffer)[0] === 1;

// Float32Array view when the host is little-endian and the offset aligned, else a decoded copy.
function floats(view, byteOffset, count) {
  const at = view.byteOffset + byteOffset;
  if (LITTLE_ENDIAN_HOST && at % 4 === 0) return new Float32Array(view.buffer, at, count);
  const out = new Float32Array(count);
  for (let i = 0; i < count; i += 1) out[i] = view.getFloat32(byteOffset + 4 * i, true);
  return out;
}

function finite(name, arr) {
  for (let i = 0; i < arr.length; i += 1) {
    if (!Number.isFinite(arr[i])) throw new Error(`${name}: non-finite float`);
  }
  return arr;
}

function asDataView(data) {
  if (data instanceof ArrayBuffer) return new DataView(data);
  if (ArrayBuffer.isView(data)) return new DataView(data.buffer, data.byteOffset, data.byteLength);
  throw new Error('decodeFrame: expected an ArrayBuffer or a typed array');
}

function checkHeaderStart(view) {
  const n = view.byteLength;
  if (n >= 4) {
    const magic = String.fromCharCode(...new Uint8Array(view.buffer, view.byteOffset, 4));
    if (magic !== MAGIC) throw new Error(`bad magic ${JSON.stringify(magic)}: not a Sparring frame`);
  }
  if (n >= 6) {
    const version = view.getUint16(4, true);
    if (version !== PROTOCOL_VERSION) {
      throw new Error(`unsupported protocol version ${version} (this decoder speaks ${PROTOCOL_VERSION})`);
    }
  }
  if (n < HEADER_BYTES) throw new Error(`truncated: frame header needs ${HEADER_BYTES} bytes, got ${n}`);
}

function decodeFighter(view, offset, index) {
  const where = `fighter ${index} at byte ${offset}`;
  const left = view.byteLength - offset;
  if (left < FIGHTER_HEADER_BYTES) {
    throw new Error(`truncated: ${where} needs ${FIGHTER_HEADER_BYTES} header bytes, ${left} left`);
  }
  const stateCode = view.getUint8(offset + 2);
  if (view.getUint8(offset + 3) !== 0) throw new Error(`${where}: reserved byte is not 0`);
  if (stateCode >= STATES.length) throw new Error(`${where}: unknown state code ${stateCode}`);
  const jointCount = view.getUint16(offset + 6, true);
  const need = FIGHTER_HEADER_BYTES + JOINT_BYTES * jointCount;
  if (jointCount < 1 || left < need) {
    throw new Error(`truncated or lying joint count: ${where} announces ${jointCount} joints, `
      + `needs ${need} bytes, ${left} left`);
  }
  return {
    fighter_id: view.getUint16(offset, true),
    state: STATES[stateCode],
    state_code: stateCode,
    generation: view.getUint16(offset + 4, true),
    joint_count: jointCount,
    root_position_m: finite(`${where} root`, floats(view, offset + 8, 3)),
    // J x 4 quaternions x, y, z, w, flat: joint j is [4j, 4j + 4).
    local_rotations: finite(`${where} rotations`, floats(view, offset + 20, 4 * jointCount)),
  };
}

function checkHeaderFields(view) {
  const tracking = view.getUint8(12);
  if (tracking >= TRACKING.length) throw new Error(`unknown tracking status ${tracking}`);
  const flags = view.getUint8(13);
  if ((flags & ~(FLAG_HEAD_VALID | FLAG_TARGET_VALID)) !== 0 || view.getUint16(14, true) !== 0) {
    throw new Error(`reserved header bits set (flags ${flags})`);
  }
  const time = view.getFloat64(16, true);
  if (!Number.isFinite(time) || time < 0) throw new Error(`server time ${time} is not a finite time >= 0`);
}

function decodeFighters(view) {
  const count = view.getUint16(6, true);
  const least = HEADER_BYTES + count * (FIGHTER_HEADER_BYTES + JOINT_BYTES);
  if (least > view.byteLength) {
    throw new Error(`truncated or lying fighter count: ${count} fighters need at least ${least} `
      + `bytes, frame has ${view.byteLength}`);
  }
  const fighters = [];
  let offset = HEADER_BYTES;
  for (let i = 0; i < count; i += 1) {
    const f = decodeFighter(view, offset, i);
    fighters.push(f);
    offset += FIGHTER_HEADER_BYTES + JOINT_BYTES * f.joint_count;
  }
  if (offset !== view.byteLength) {
    throw new Error(`${view.byteLength - offset} trailing bytes after the last fighter`);
  }
  const ids = new Set(fighters.map((f) => f.fighter_id));
  if (ids.size !== count) throw new Error(`duplicate fighter ids ${fighters.map((f) => f.fighter_id)}`);
  return fighters;
}

/**
 * Decode one binary frame (an ArrayBuffer, or a typed array / Node Buffer over one).
 * Returns plain objects whose float fields are Float32Arrays (views of `data` where possible).
 * Throws an Error naming what is wrong (truncated, bad magic, unsupported version, lying counts).
 */
export function decodeFrame(data) {
  const view = asDataView(data);
  checkHeaderStart(view);
  checkHeaderFields(view);
  const fighters = decodeFighters(view);
  const flags = view.getUint8(13);
  const trackingCode = view.getUint8(12);
  return {
    version: PROTOCOL_VERSION,
    frame_id: view.getUint32(8, true),
    server_time_s: view.getFloat64(16, true),
    tracking: TRACKING[trackingCode],
    tracking_code: trackingCode,
    head_valid: (flags & FLAG_HEAD_VALID) !== 0,
    head_position_m: finite('head position', floats(view, 24, 3)),
    head_rotation: finite('head rotation', floats(view, 36, 4)),
    target_valid: (flags & FLAG_TARGET_VALID) !== 0,
    target_position_m: finite('target position', floats(view, 52, 3)),
    fighters,
  };
}

// ---- JSON text messages: hello, skeleton, event. Strict about what version 1 defines,
// tolerant of added fields and unknown event kinds (see protocol/README.md). ----

const EVENT_FIELDS = Object.freeze({
  strike_started: ['fighter', 'order', 'target_m'],
  contact: ['fighter', 'order', 'point_m', 'error_m'],
  order_refused: ['order', 'reason'],
  tracking_lost: [],
  tracking_ok: [],
});

function get(obj, key, path) {
  if (!Object.hasOwn(obj, key)) throw new Error(`${path}: missing field ${JSON.stringify(key)}`);
  return obj[key];
}

function int(value, path, lo, hi) {
  if (!Number.isInteger(value) || value < lo || value > hi) {
    throw new Error(`${path}: expected an integer in [${lo}, ${hi}], got ${JSON.stringify(value)}`);
  }
  return value;
}

function num(value, path) {
  if (typeof value !== 'number' || !Number.isFinite(value)) {
    throw new Error(`${path}: expected a finite number, got ${JSON.stringify(value)}`);
  }
  return value;
}

function str(value, path) {
  if (typeof value !== 'string') throw new Error(`${path}: expected a string, got ${JSON.stringify(value)}`);
  return value;
}

function obj(value, path) {
  if (value === null || typeof value !== 'object' || Array.isArray(value)) {
    throw new Error(`${path}: expected an object`);
  }
  return value;
}

function arr(value, path) {
  if (!Array.isArray(value)) throw new Error(`${path}: expected an array`);
  return value;
}

function vec3(value, path) {
  if (arr(value, path).length !== 3) throw new Error(`${path}: expected 3 numbers`);
  value.forEach((v, i) => num(v, `${path}[${i}]`));
  return value;
}

function checkSkeleton(raw, path) {
  const s = obj(raw, path);
  const joints = arr(get(s, 'joints', path), `${path}.joints`);
  joints.forEach((n, i) => { if (str(n, `${path}.joints[${i}]`) === '') throw new Error(`${path}.joints[${i}]: empty`); });
  const J = joints.length;
  if (J < 1 || new Set(joints).size !== J) throw new Error(`${path}: joint names must be 1+ unique strings`);
  const parents = arr(get(s, 'parents', path), `${path}.parents`);
  if (parents.length !== J || parents[0] !== -1) throw new Error(`${path}: parents must be ${J} ints with parents[0] == -1`);
  parents.forEach((p, i) => {
    if (i > 0 && !(Number.isInteger(p) && p >= 0 && p < i)) {
      throw new Error(`${path}.parents[${i}]: every non-root parent must be an earlier joint`);
    }
  });
  const offsets = arr(get(s, 'offsets_m', path), `${path}.offsets_m`);
  if (offsets.length !== J) throw new Error(`${path}.offsets_m: expected ${J} x 3 numbers`);
  offsets.forEach((o, i) => vec3(o, `${path}.offsets_m[${i}]`));
  const strikes = obj(s.strike_joints ?? {}, `${path}.strike_joints`);
  for (const [k, v] of Object.entries(strikes)) {
    if (!joints.includes(str(v, `${path}.strike_joints.${k}`))) {
      throw new Error(`${path}.strike_joints.${k}: strike joint names unknown joint ${JSON.stringify(v)}`);
    }
  }
}

function checkFighter(raw, path) {
  const f = obj(raw, path);
  int(get(f, 'id', path), `${path}.id`, 0, 0xffff);
  str(get(f, 'character', path), `${path}.character`);
  int(get(f, 'generation', path), `${path}.generation`, 0, 0xffff);
  checkSkeleton(get(f, 'skeleton', path), `${path}.skeleton`);
}

function checkHello(m) {
  const version = get(m, 'protocol', 'hello');
  if (version !== PROTOCOL_VERSION) {
    throw new Error(`unsupported protocol version ${JSON.stringify(version)} (this client speaks ${PROTOCOL_VERSION})`);
  }
  if (num(get(m, 'rate_hz', 'hello'), 'hello.rate_hz') <= 0) throw new Error('hello.rate_hz: must be > 0');
  const fighters = arr(get(m, 'fighters', 'hello'), 'hello.fighters');
  fighters.forEach((f, i) => checkFighter(f, `hello.fighters[${i}]`));
  if (new Set(fighters.map((f) => f.id)).size !== fighters.length) throw new Error('hello.fighters: duplicate ids');
}

function checkEvent(m) {
  const kind = str(get(m, 'kind', 'event'), 'event.kind');
  for (const key of EVENT_FIELDS[kind] ?? []) get(m, key, `event ${kind}`);
  num(get(m, 't_s', 'event'), 'event.t_s');
  if ((kind === 'strike_started' || kind === 'contact') && !ORDERS.includes(m.order)) {
    throw new Error(`event.order: expected one of ${ORDERS.join(', ')}, got ${JSON.stringify(m.order)}`);
  }
  if (m.fighter != null) int(m.fighter, 'event.fighter', 0, 0xffff);
  if (m.order != null) str(m.order, 'event.order');
  if (m.reason != null) str(m.reason, 'event.reason');
  if (m.target_m != null) vec3(m.target_m, 'event.target_m');
  if (m.point_m != null) vec3(m.point_m, 'event.point_m');
  if (m.error_m != null && num(m.error_m, 'event.error_m') < 0) throw new Error('event.error_m: a distance must be >= 0');
}

/**
 * Parse and validate one JSON text message (hello, skeleton or event).
 * Returns the message object as sent; throws an Error naming what is wrong
 * (a hello of another protocol version throws "unsupported protocol version").
 */
export function parseMessage(text) {
  let m;
  try {
    m = JSON.parse(text);
  } catch (err) {
    throw new Error(`not JSON: ${err.message}`);
  }
  obj(m, 'message');
  if (m.type === 'hello') checkHello(m);
  else if (m.type === 'skeleton') checkFighter(get(m, 'fighter', 'skeleton'), 'skeleton.fighter');
  else if (m.type === 'event') checkEvent(m);
  else throw new Error(`message: unknown type ${JSON.stringify(m.type)}`);
  return m;
}

/** Quaternion of joint j (x, y, z, w) as a 4-element view of a fighter's local_rotations. */
export function jointRotation(fighter, j) {
  return fighter.local_rotations.subarray(4 * j, 4 * j + 4);
}
