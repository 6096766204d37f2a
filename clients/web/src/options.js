// The viewer's URL options, checked (pure: a query string in, an options object out).
//   /?wall=front            a CAVE wall: full-screen head-coupled view of that screen
//   /?view=orbit|head|side|front   camera (default orbit; head: the tracked user's view)
//   &screen=NAME            the screen the head view projects onto (default: the first wall)
//   &stereo=mono|anaglyph|sbs  &ipd_m=0.064  eye separation in metres
//   &eye=x,y,z              a fixed eye in world metres instead of the tracked head
//   &lag_ms=50              how far behind the server's "now" to draw (interpolation slack)
//   &debug=1                show the frame id in a corner
//   &body=skin|capsules     the server's skinned body (default) or the debug mannequin
//   &quality=auto|high|low  the skinned body: high, its fine mesh casting the light's shadow;
//                           low, its coarse mesh (?lod=1) with contact shadows only. auto: low
//                           on a software renderer (it skins every vertex on the CPU), else high
import { DEFAULT_IPD_M, STEREO_MODES } from './stereo.js';

export const VIEWS = Object.freeze(['orbit', 'head', 'side', 'front']);
export const BODY_KINDS = Object.freeze(['skin', 'capsules']);
export const QUALITIES = Object.freeze(['auto', 'high', 'low']);
export const DEFAULT_LAG_MS = 50;

function number(params, key, fallback, lo, hi) {
  if (!params.has(key)) return fallback;
  const v = Number(params.get(key));
  if (!Number.isFinite(v) || v < lo || v > hi) throw new Error(`${key} must be a number in [${lo}, ${hi}], got ${params.get(key)}`);
  return v;
}

function choice(params, key, allowed, fallback) {
  const v = params.get(key) ?? fallback;
  if (!allowed.includes(v)) throw new Error(`${key} must be one of ${allowed.join(', ')}, got ${v}`);
  return v;
}

function vector(params, key) {
  if (!params.has(key)) return null;
  const v = params.get(key).split(',').map(Number);
  if (v.length !== 3 || !v.every(Number.isFinite)) throw new Error(`${key} must be x,y,z in metres, got ${params.get(key)}`);
  return v;
}

/** Options from a query string ("?wall=front&debug=1"); throws an Error naming a bad one. */
export function parseOptions(search) {
  const params = new URLSearchParams(search);
  const wall = params.get('wall');
  const flag = (key) => ['1', 'true', 'yes', 'on'].includes(params.get(key) ?? '');
  return {
    wall,
    view: wall ? 'head' : choice(params, 'view', VIEWS, 'orbit'),
    screen: wall ?? params.get('screen'),
    stereo: choice(params, 'stereo', STEREO_MODES, 'mono'),
    ipd_m: number(params, 'ipd_m', DEFAULT_IPD_M, 0, 0.2),
    eye: vector(params, 'eye'),
    lag_s: number(params, 'lag_ms', DEFAULT_LAG_MS, 0, 2000) / 1000,
    debug: flag('debug'),
    body: choice(params, 'body', BODY_KINDS, 'skin'),
    quality: choice(params, 'quality', QUALITIES, 'auto'),
  };
}
