// The panel's defence log: each defence matched to the blow that followed it, or clear.
import assert from 'node:assert/strict';
import { test } from 'node:test';

import { DefenceLog, MATCH_S } from '../src/defences.js';

const started = (t_s, fighter = 0, limb = 'hand_right') => ({
  type: 'event', kind: 'defence_started', t_s, fighter, limb, clip: 'block-high-left', defence: 'block', reaction_s: 0.1,
});
const blow = (kind, t_s, fighter = 0, limb = 'hand_right') => ({ type: 'event', kind, t_s, fighter, limb, zone: 'arm' });

test('a defence is blocked by the next strike_blocked of its fighter and limb', () => {
  const log = new DefenceLog();
  assert.equal(log.add(started(10.0)), true);
  assert.equal(log.rows[0].outcome, null);
  assert.equal(log.rows[0].reaction_ms, 100);
  assert.equal(log.add(blow('strike_blocked', 10.1)), true);
  assert.equal(log.rows[0].outcome, 'blocked');
  assert.equal(log.settle(12.0), false); // known already: stays blocked
  assert.equal(log.rows[0].outcome, 'blocked');
});

test('a fighter_hit within the window makes it hit; another limb or fighter does not count', () => {
  const log = new DefenceLog();
  log.add(started(10.0));
  assert.equal(log.add(blow('fighter_hit', 10.2, 0, 'hand_left')), false);
  assert.equal(log.add(blow('fighter_hit', 10.2, 1, 'hand_right')), false);
  assert.equal(log.add(blow('fighter_hit', 10.3)), true);
  assert.equal(log.rows[0].outcome, 'hit');
});

test('nothing within the window: clear once the server is past it, not before', () => {
  const log = new DefenceLog();
  log.add(started(10.0));
  assert.equal(log.settle(10.0 + MATCH_S), false);
  assert.equal(log.rows[0].outcome, null);
  assert.equal(log.add(blow('fighter_hit', 10.0 + MATCH_S + 0.1)), false); // too late to be its
  assert.equal(log.settle(10.0 + MATCH_S + 0.01), true);
  assert.equal(log.rows[0].outcome, 'clear');
});

test('a blow before the defence started is not its outcome', () => {
  const log = new DefenceLog();
  log.add(started(10.0));
  assert.equal(log.add(blow('strike_blocked', 9.95)), false);
  assert.equal(log.rows[0].outcome, null);
});

test('one blow settles one defence, the oldest still open; other events are ignored', () => {
  const log = new DefenceLog();
  log.add(started(10.0));
  log.add(started(10.2));
  assert.equal(log.add({ type: 'event', kind: 'strike_incoming', t_s: 10.25, fighter: 0, limb: 'hand_right' }), false);
  log.add(blow('strike_blocked', 10.3));
  assert.deepEqual(log.rows.map((r) => r.outcome), ['blocked', null]);
  log.add(blow('fighter_hit', 10.4));
  assert.deepEqual(log.rows.map((r) => r.outcome), ['blocked', 'hit']);
});

test('it keeps the last ones; last(n) gives the newest first', () => {
  const log = new DefenceLog(3);
  for (let k = 0; k < 5; k++) log.add(started(k));
  assert.deepEqual(log.rows.map((r) => r.t_s), [2, 3, 4]);
  assert.deepEqual(log.last(2).map((r) => r.t_s), [4, 3]);
  log.clear();
  assert.deepEqual(log.rows, []);
});
