// Checks the JS decoder against the shared vectors in protocol/vectors/ (run: node --test clients/web/test/).
import assert from 'node:assert/strict';
import { readdirSync, readFileSync } from 'node:fs';
import { test } from 'node:test';
import { fileURLToPath } from 'node:url';

import { decodeFrame, jointRotation, parseMessage } from '../src/protocol.js';

const VECTORS = fileURLToPath(new URL('../../../protocol/vectors/', import.meta.url));
const load = (name) => JSON.parse(readFileSync(VECTORS + name, 'utf8'));
const frameFiles = readdirSync(VECTORS).filter((n) => n.startsWith('frame_')).sort();

function bytesOf(hex) {
  const buf = new ArrayBuffer(hex.length / 2);
  const u8 = new Uint8Array(buf);
  for (let i = 0; i < u8.length; i += 1) u8[i] = parseInt(hex.slice(2 * i, 2 * i + 2), 16);
  return buf;
}

// Plain JSON shape of a decoded frame, as in the vectors' "frame" field.
function plain(frame) {
  const list = (a) => Array.from(a);
  return {
    frame_id: frame.frame_id,
    server_time_s: frame.server_time_s,
    tracking: frame.tracking,
    head_valid: frame.head_valid,
    head_position_m: list(frame.head_position_m),
    head_rotation: list(frame.head_rotation),
    target_valid: frame.target_valid,
    target_position_m: list(frame.target_position_m),
    fighters: frame.fighters.map((f) => ({
      fighter_id: f.fighter_id,
      state: f.state,
      generation: f.generation,
      joint_count: f.joint_count,
      root_position_m: list(f.root_position_m),
      local_rotations: Array.from({ length: f.joint_count }, (_, j) => list(jointRotation(f, j))),
    })),
  };
}

test('there are frame vectors to check', () => {
  assert.ok(frameFiles.length >= 5, `only ${frameFiles.length} frame vectors`);
});

for (const name of frameFiles) {
  const vector = load(name);
  test(`decodes ${name}`, () => {
    const buf = bytesOf(vector.hex);
    assert.equal(buf.byteLength, vector.length);
    assert.deepEqual(plain(decodeFrame(buf)), vector.frame);
  });

  test(`${name}: float arrays are views of the buffer, not copies`, () => {
    const buf = bytesOf(vector.hex);
    const frame = decodeFrame(buf);
    assert.ok(frame.head_position_m instanceof Float32Array);
    assert.equal(frame.head_position_m.buffer, buf);
    for (const f of frame.fighters) {
      assert.equal(f.local_rotations.buffer, buf);
      assert.equal(f.local_rotations.length, 4 * f.joint_count);
    }
  });

  test(`${name}: a misaligned Node Buffer decodes to the same values`, () => {
    const raw = Buffer.from(vector.hex, 'hex');
    const shifted = Buffer.alloc(raw.length + 1);
    raw.copy(shifted, 1);
    assert.deepEqual(plain(decodeFrame(shifted.subarray(1))), vector.frame);
  });
}

for (const bad of load('bad_frames.json').cases) {
  test(`rejects bad frame: ${bad.name}`, () => {
    assert.throws(() => decodeFrame(bytesOf(bad.hex)), (err) => {
      assert.ok(err instanceof Error);
      assert.ok(err.message.includes(bad.error_contains), `"${err.message}" lacks "${bad.error_contains}"`);
      return true;
    });
  });
}

test('rejects a non-buffer argument', () => {
  assert.throws(() => decodeFrame('SPRF'), /ArrayBuffer/);
});

const { good, bad } = load('messages.json');

for (const m of good) {
  test(`parses message: ${m.name}`, () => {
    assert.deepEqual(parseMessage(m.text), m.canonical);
  });
}

test('ignores unknown fields and unknown event kinds', () => {
  const msg = parseMessage('{"type": "event", "kind": "crowd_cheers", "t_s": 3.5, "volume": 11}');
  assert.equal(msg.kind, 'crowd_cheers');
});

for (const m of bad) {
  test(`rejects message: ${m.name}`, () => {
    assert.throws(() => parseMessage(m.text), (err) => {
      assert.ok(err.message.includes(m.error_contains), `"${err.message}" lacks "${m.error_contains}"`);
      return true;
    });
  });
}
