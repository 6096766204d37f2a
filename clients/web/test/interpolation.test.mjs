// Frame interpolation and the shared server clock (pure; hand-checkable numbers).
import assert from 'node:assert/strict';
import { test } from 'node:test';

import { FrameHistory, ServerClock, interpolateFighter, sampleAt, slerpInto } from '../src/interpolation.js';

const close = (a, b, tol = 1e-6) => Array.from(a).every((v, i) => Math.abs(v - b[i]) <= tol);
const yaw = (rad) => [0, Math.sin(rad / 2), 0, Math.cos(rad / 2)];

function frame(id, t, rootX, yawRad, extra = {}) {
  return {
    frame_id: id, server_time_s: t, tracking: 'ok', head_valid: true,
    head_position_m: new Float32Array([rootX, 1.6, 0]), head_rotation: new Float32Array(yaw(0)),
    target_valid: false, target_position_m: new Float32Array(3),
    fighters: [{
      fighter_id: 0, state: 'guard', generation: extra.generation ?? 0, joint_count: 2,
      root_position_m: new Float32Array([rootX, 0.9, 1]),
      local_rotations: new Float32Array([...yaw(yawRad), 0, 0, 0, 1]),
    }],
  };
}

test('the clock offset is the smallest arrival delay seen, creeping up only slowly', () => {
  const clock = new ServerClock(1e-3);
  assert.equal(clock.ready, false);
  clock.observe(1.0, 101.02); clock.observe(1.1, 101.105);
  assert.ok(Math.abs(clock.offset_s - 100.005) < 1e-9); // dropped at once to the faster arrival
  assert.ok(Math.abs(clock.serverTime(102.005) - 2.0) < 1e-9);
  assert.ok(Math.abs(clock.localTime(2.0) - 102.005) < 1e-9);
  clock.observe(11.105, 111.305); // 10.2 s later, a late frame: up by 10.2 ms, not 195
  assert.ok(Math.abs(clock.offset_s - 100.0152) < 1e-9);
  clock.reset();
  assert.equal(clock.ready, false);
});

test('the history finds the pair around an instant and holds the newest past the end', () => {
  const h = new FrameHistory(10);
  [0, 1, 2].forEach((k) => h.push(frame(k, k / 60, 0, 0)));
  assert.equal(h.push(frame(9, 1 / 60, 0, 0)), false); // not newer: dropped
  assert.equal(h.at(-0.01), null);
  const mid = h.at(1.5 / 60);
  assert.equal(mid.a.frame_id, 1); assert.equal(mid.b.frame_id, 2);
  assert.ok(Math.abs(mid.alpha - 0.5) < 1e-9);
  assert.equal(h.at(1 / 60).a.frame_id, 1); // exactly on a frame: that frame, alpha 0
  assert.equal(h.at(1 / 60).alpha, 0);
  const past = h.at(5);
  assert.equal(past.a.frame_id, 2); assert.equal(past.b, null);
});

test('the history keeps only its capacity', () => {
  const h = new FrameHistory(4);
  for (let k = 0; k < 10; k += 1) h.push(frame(k, k, 0, 0));
  assert.deepEqual(h.frames.map((f) => f.frame_id), [6, 7, 8, 9]);
});

test('slerp halfway between two yaws is the middle yaw, and takes the short way', () => {
  const out = new Float32Array(4);
  slerpInto(out, yaw(0), yaw(Math.PI / 2), 0, 0.5);
  assert.ok(close(out, yaw(Math.PI / 4)));
  slerpInto(out, yaw(0), yaw(Math.PI / 2).map((v) => -v), 0, 0.5); // same rotation, other sign
  assert.ok(close(out, yaw(Math.PI / 4)));
  slerpInto(out, yaw(0.3), yaw(0.3), 0, 0.7); // equal: no 0/0
  assert.ok(close(out, yaw(0.3)));
});

test('a fighter is interpolated within a generation and snapped across a character change', () => {
  const a = frame(0, 0, 0, 0).fighters[0];
  const b = frame(1, 1 / 60, 1, Math.PI / 2).fighters[0];
  const quarter = interpolateFighter(a, b, 0.25);
  assert.ok(close(quarter.root_position_m, [0.25, 0.9, 1]));
  assert.ok(close(quarter.local_rotations.subarray(0, 4), yaw(Math.PI / 8)));
  const other = frame(1, 1 / 60, 1, Math.PI / 2, { generation: 1 }).fighters[0];
  assert.ok(close(interpolateFighter(a, other, 0.25).root_position_m, [0, 0.9, 1]));
  assert.notEqual(quarter.root_position_m, a.root_position_m); // copies, never the frame's views
});

test('a sample reports the frame id at or before the instant, with interpolated markers', () => {
  const h = new FrameHistory();
  h.push(frame(41, 1.0, 0, 0)); h.push(frame(42, 1.1, 1, 0));
  const s = sampleAt(h, 1.075);
  assert.equal(s.frame_id, 41);
  assert.ok(close(s.head_position_m, [0.75, 1.6, 0]));
  assert.ok(close(s.fighters[0].root_position_m, [0.75, 0.9, 1]));
  assert.equal(sampleAt(h, 1.1).frame_id, 42);
  assert.equal(sampleAt(new FrameHistory(), 1), null);
});
