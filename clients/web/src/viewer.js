// The viewer page (/ and /?wall=NAME): stream in, interpolated poses, room, camera, stereo out.
// `window.sparring` is the page's debug face (the browser tests read it; so can a person at
// the console): what was drawn last, the cameras, and the frame id for any wall-clock instant.
import * as THREE from 'three';

import { takeToken } from './address-token.js';
import { FighterSet } from './fighters.js';
import { FrameHistory, ServerClock, sampleAt } from './interpolation.js';
import { checkWall } from './offaxis.js';
import { parseOptions } from './options.js';
import { bodyQuality, rendererInfo } from './gpu.js';
import { Headset } from './headset.js';
import { createRoom } from './room.js';
import { StereoOutput, offerWebXR } from './stereo.js';
import { StreamConnection, streamUrl } from './stream.js';
import { ElevationView, HeadView, OrbitView } from './views.js';

const nowEpoch_s = () => (performance.timeOrigin + performance.now()) / 1000;
const $ = (id) => document.getElementById(id);

function showError(text) {
  const box = $('error');
  box.textContent = text;
  box.hidden = false;
}

async function fetchWalls() {
  const response = await fetch('/api/walls');
  if (!response.ok) throw new Error(`GET /api/walls: HTTP ${response.status}`);
  return (await response.json()).map(checkWall);
}

function pickWall(walls, name) {
  if (!walls.length) throw new Error('the server has no walls configured ([[walls]] in its config)');
  if (name == null) return walls[0];
  const wall = walls.find((w) => w.name === name);
  if (!wall) throw new Error(`no wall named "${name}"; the server has: ${walls.map((w) => w.name).join(', ')}`);
  return wall;
}

function makeView(options, walls, dom) {
  if (options.view === 'head') return new HeadView(pickWall(walls, options.screen), options.eye);
  if (options.view === 'side' || options.view === 'front') return new ElevationView(options.view);
  return new OrbitView(dom);
}

function makeRenderer(stage) {
  const renderer = new THREE.WebGLRenderer({ antialias: true });
  renderer.setPixelRatio(Math.min(window.devicePixelRatio, 2));
  renderer.shadowMap.enabled = true;
  renderer.shadowMap.type = THREE.PCFShadowMap;
  renderer.outputColorSpace = THREE.SRGBColorSpace;
  stage.appendChild(renderer.domElement);
  return renderer;
}

// Letterbox the canvas to the screen's aspect (a head-coupled view must not stretch).
function layout(renderer, view) {
  let w = window.innerWidth; let h = window.innerHeight;
  if (view.aspect) { if (w / h > view.aspect) w = Math.round(h * view.aspect); else h = Math.round(w / view.aspect); }
  renderer.setSize(w, h);
  view.resize(w, h);
}

class Viewer {
  constructor(options, walls, trackerToken) {
    this.options = options;
    this.renderer = makeRenderer($('stage'));
    this.room = createRoom();
    this.room.setWalls(options.wall ? [] : walls);
    this.view = makeView(options, walls, this.renderer.domElement);
    this.room.head.userData.hidden = this.view.kind === 'head'; // the eye is inside it
    this.stereo = new StereoOutput(this.renderer, options.stereo);
    this.clock = new ServerClock();
    this.history = new FrameHistory();
    this.rendered = { frame_id: null, server_time_s: null, epoch_s: null, count: 0 };
    this.events = [];
    this.eventCounts = {}; // by kind, over the whole session (the list keeps the last 100)
    this.connection = new StreamConnection(streamUrl(location), {
      onHello: () => this.reset(),
      onFrame: (frame, arrival_s) => { this.clock.observe(frame.server_time_s, arrival_s); this.history.push(frame); },
      onEvent: (event) => this.event(event),
      onStatus: (status) => this.status(status),
    }, nowEpoch_s);
    this.gpu = rendererInfo(this.renderer);
    this.quality = bodyQuality(options.quality, this.gpu);
    this.bodies = new FighterSet(this.room.scene, (id, g) => this.connection.skeletonFor(id, g), options.body,
      this.quality);
    this.headset = trackerToken ? new Headset(this.renderer, trackerToken, { box: $('tracker'), button: $('calibrate'), status: $('tracker-status') }) : null;
    layout(this.renderer, this.view);
    window.addEventListener('resize', () => layout(this.renderer, this.view));
  }

  start() {
    this.connection.start();
    this.renderer.setAnimationLoop((time_ms, xrFrame) => { this.headset?.frame(time_ms, xrFrame); this.draw(); });
    offerWebXR(this.renderer, document.body);
  }

  reset() { // a new hello: nothing survives a reconnect (and server time restarts)
    this.clock.reset();
    this.history.reset();
    this.bodies.clear();
  }

  status({ state, detail }) {
    this.connectionState = state;
    const banner = $('status');
    banner.hidden = state === 'connected';
    banner.textContent = {
      connecting: 'Connecting to the server…',
      disconnected: `Disconnected: ${detail}`,
      failed: `Stopped: ${detail}`,
    }[state] ?? '';
    banner.className = state;
  }

  event(event) {
    this.events.push(event);
    if (this.events.length > 100) this.events.shift();
    this.eventCounts[event.kind] = (this.eventCounts[event.kind] ?? 0) + 1;
    if (event.kind === 'strike_started' || event.kind === 'contact') {
      $('toast').textContent = event.kind === 'contact'
        ? `${event.order}: ${event.hit === false ? 'dodged' : 'contact'} (${(event.error_m * 100).toFixed(1)} cm from the target)`
        : `${event.order}!`;
    }
  }

  /** Server time drawn at wall-clock `epoch_s` (null before the first frame). */
  serverTimeAt(epoch_s) {
    return this.clock.ready ? this.clock.serverTime(epoch_s) - this.options.lag_s : null;
  }

  /** The sample drawn at wall-clock `epoch_s`; before the oldest frame kept, that frame. */
  sampleAtEpoch(epoch_s) {
    const t = this.serverTimeAt(epoch_s);
    if (t === null) return null;
    return sampleAt(this.history, Math.max(t, this.history.frames[0]?.server_time_s ?? t));
  }

  draw() {
    if (this.paused) return; // the last image stays on screen (tests compare it with the state)
    const epoch_s = nowEpoch_s();
    const sample = this.sampleAtEpoch(epoch_s);
    if (sample) {
      this.bodies.pose(sample);
      this.room.update(sample);
      // The eye is inside the head marker in the head view and in a headset.
      if (this.room.head.userData.hidden || this.renderer.xr.isPresenting) this.room.head.visible = false;
    }
    const cameras = this.view.update(sample, this.options.ipd_m);
    this.stereo.render(this.room.scene, cameras);
    this.rendered = {
      frame_id: sample?.frame_id ?? null, server_time_s: sample?.server_time_s ?? null, epoch_s, count: this.rendered.count + 1,
      head_valid: sample?.head_valid ?? false, head_position_m: sample?.head_position_m ?? null, head_rotation: sample?.head_rotation ?? null,
    };
    if (this.pauseAfterDraw) { this.paused = true; this.pauseAfterDraw(); this.pauseAfterDraw = null; }
    if (this.options.debug) $('frame-id').textContent = sample ? `frame ${sample.frame_id}` : 'no frame';
  }
}

// ---- the debug face (tests and console) ----

function debugApi(viewer) {
  return {
    viewer,
    get rendered() { return viewer.rendered; },
    get connection() { return viewer.connectionState; },
    get events() { return viewer.events; },
    /** Events received per kind since the page opened (events keeps only the last 100). */
    count(kind) { return viewer.eventCounts[kind] ?? 0; },
    get fighters() {
      return [...viewer.bodies.values()].map((b) => {
        const box = b.bounds();
        const joints_m = Object.fromEntries(b.joints.map((j) => [j.name, j.getWorldPosition(new THREE.Vector3()).toArray()]));
        return {
          id: b.id, character: b.character, generation: b.generation, kind: b.kind, look: b.look ?? null,
          root_m: b.joints[0].position.toArray(), min_m: box.min.toArray(), max_m: box.max.toArray(), joints_m,
        };
      });
    },
    get scene() { return viewer.room.scene; },
    /** The headset tracker (xr-tracker.js), on a page opened with a tracker token; else null. */
    get xrTracker() { return viewer.headset?.tracker ?? null; },
    /** The renderer's name, whether it is software, and the body's quality in use. */
    get renderer() { return { ...viewer.gpu, ...viewer.quality }; },
    /** While paused: pose the bodies as frame `frame_id` of the history (false if not kept). */
    poseFrame(frame_id) {
      const frame = viewer.history.frames.find((f) => f.frame_id === frame_id);
      if (frame) viewer.bodies.pose(frame);
      return Boolean(frame);
    },
    /** Skinned world positions of vertices of fighter `id`'s body (a skinned body only). */
    skinnedVertices(id, indices) { return viewer.bodies.bodies.get(id)?.vertices?.(indices) ?? null; },
    lowestVertex_m(id) { return viewer.bodies.bodies.get(id)?.lowest_m?.() ?? null; },
    strikeVertices(id) { return viewer.bodies.bodies.get(id)?.strikeVertices ?? null; },
    /** An unlit white material (for silhouettes: scene.overrideMaterial). */
    flatWhite() { return new THREE.MeshBasicMaterial({ color: 0xffffff }); },
    /** Draw one more frame, then hold it (resolves once drawn); resume() goes on. */
    pause() { return new Promise((resolve) => { viewer.pauseAfterDraw = resolve; }); },
    resume() { viewer.paused = false; },
    clockOffset_s() { return viewer.clock.offset_s; },
    frameTimes() { return viewer.history.frames.map((f) => [f.frame_id, f.server_time_s]); },
    localTimeOf(server_s) { return viewer.clock.ready ? viewer.clock.localTime(server_s + viewer.options.lag_s) : null; },
    frameIdAt(epoch_s) { return viewer.sampleAtEpoch(epoch_s)?.frame_id ?? null; },
    serverTimeAt(epoch_s) { return viewer.serverTimeAt(epoch_s); },
    nowEpoch_s,
    cameras() {
      const out = {};
      for (const [k, c] of Object.entries(viewer.view.cameras)) {
        if (c) out[k] = { position: c.position.toArray(), near: c.near, far: c.far, projection: [...c.projectionMatrix.elements], view: [...c.matrixWorldInverse.elements] };
      }
      return out;
    },
    /** Page pixel (CSS px) where a world point appears in the mono camera. */
    project(point) {
      const cam = viewer.view.cameras.mono;
      const ndc = new THREE.Vector3(...point).project(cam);
      const rect = viewer.renderer.domElement.getBoundingClientRect();
      return [rect.left + (ndc.x + 1) / 2 * rect.width, rect.top + (1 - ndc.y) / 2 * rect.height];
    },
    setStereo(mode) { viewer.stereo.setMode(mode); },
  };
}

function controls(viewer) {
  const stereo = $('stereo-mode');
  stereo.value = viewer.options.stereo;
  stereo.onchange = () => viewer.stereo.setMode(stereo.value);
  const ipd = $('ipd');
  ipd.value = viewer.options.ipd_m * 1000;
  ipd.onchange = () => { const v = Number(ipd.value); if (Number.isFinite(v) && v >= 0 && v <= 200) viewer.options.ipd_m = v / 1000; };
  const view = $('view');
  view.value = viewer.options.view;
  view.onchange = () => { const q = new URLSearchParams(location.search); q.set('view', view.value); location.search = q.toString(); };
}

async function main() {
  const trackerToken = takeToken('tracker_token', 'sparring-tracker-token');
  let options;
  try {
    options = parseOptions(location.search);
  } catch (err) { showError(err.message); return; }
  document.body.classList.toggle('wall', Boolean(options.wall));
  document.body.classList.toggle('debug', options.debug);
  let walls = [];
  try {
    walls = await fetchWalls();
  } catch (err) {
    if (options.view === 'head') { showError(`${err.message}; reload once the server is up`); return; }
  }
  let viewer;
  try {
    viewer = new Viewer(options, walls, trackerToken);
  } catch (err) { showError(err.message); return; }
  if (options.wall) $('wall-name').textContent = `wall ${options.wall}`;
  controls(viewer);
  window.sparring = debugApi(viewer);
  viewer.start();
}

main();
