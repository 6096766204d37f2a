// URL options of the viewer and the plots' axis helpers (pure).
import assert from 'node:assert/strict';
import { test } from 'node:test';

import { parseOptions } from '../src/options.js';
import { niceCeiling, toPixels } from '../src/plot.js';

test('defaults: orbit view, mono, 64 mm between the eyes, 50 ms lag', () => {
  assert.deepEqual(parseOptions(''), {
    wall: null, view: 'orbit', screen: null, stereo: 'mono', ipd_m: 0.064, eye: null, lag_s: 0.05, debug: false, body: 'skin',
    quality: 'auto',
  });
});

test('a wall is a head-coupled view of that screen', () => {
  const o = parseOptions('?wall=left&debug=1&stereo=anaglyph&ipd_m=0.07&eye=0.1,1.6,-0.2');
  assert.equal(o.view, 'head'); assert.equal(o.screen, 'left'); assert.equal(o.debug, true);
  assert.equal(o.stereo, 'anaglyph'); assert.equal(o.ipd_m, 0.07); assert.deepEqual(o.eye, [0.1, 1.6, -0.2]);
});

test('the capsule mannequin stays as a debug body', () => {
  assert.equal(parseOptions('?body=capsules').body, 'capsules');
});

test('bad options are refused with their name', () => {
  assert.throws(() => parseOptions('?stereo=3d'), /stereo must be one of/);
  assert.throws(() => parseOptions('?ipd_m=-1'), /ipd_m must be a number/);
  assert.throws(() => parseOptions('?eye=1,2'), /eye must be x,y,z/);
  assert.throws(() => parseOptions('?view=top'), /view must be one of/);
  assert.throws(() => parseOptions('?body=robot'), /body must be one of skin, capsules/);
});

test('axis tops are round numbers at or above the data', () => {
  assert.deepEqual([0.3, 1, 1.2, 3, 7, 45, 0].map(niceCeiling), [0.5, 1, 2, 5, 10, 50, 1]);
  assert.deepEqual(toPixels([0, 5, 10, 20], 10, 108), [104, 54, 4, 4]);
});

test('quality: auto, high or low; auto is high on a GPU, low on a software renderer', async () => {
  const { bodyQuality } = await import('../src/gpu.js');
  assert.equal(parseOptions('?quality=low').quality, 'low');
  assert.throws(() => parseOptions('?quality=ultra'), /quality must be one of auto, high, low, got ultra/);
  const gpu = { name: 'ANGLE (NVIDIA)', software: false };
  const cpu = { name: 'ANGLE (Google, Vulkan 1.3.0 (SwiftShader Device))', software: true };
  const pick = (info) => ['auto', 'high', 'low'].map((m) => { const q = bodyQuality(m, info); return [q.lod, q.castShadow]; });
  assert.deepEqual(pick(gpu), [[0, true], [0, true], [1, false]]);
  assert.deepEqual(pick(cpu), [[1, false], [0, true], [1, false]]);
});
