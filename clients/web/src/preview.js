// The supervisor panel's live 3D preview: the same room and the same skinned bodies as the
// viewer, from a fixed three-quarter camera that keeps the fighter and the user in frame.
// It reads the stream like any viewer (its own WebSocket) and draws at most PREVIEW_HZ, so
// the panel stays light. `window.preview` is its debug face (the browser tests read it).
import * as THREE from 'three';

import { FighterSet } from './fighters.js';
import { bodyQuality, rendererInfo } from './gpu.js';
import { FrameHistory, ServerClock, sampleAt } from './interpolation.js';
import { DEFAULT_LAG_MS } from './options.js';
import { createRoom } from './room.js';
import { StreamConnection, streamUrl } from './stream.js';

export const PREVIEW_HZ = 20;
const nowEpoch_s = () => (performance.timeOrigin + performance.now()) / 1000;

class Preview {
  constructor(canvas) {
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: true });
    this.renderer.setPixelRatio(Math.min(window.devicePixelRatio, 2));
    this.renderer.shadowMap.enabled = true;
    this.renderer.outputColorSpace = THREE.SRGBColorSpace;
    this.room = createRoom();
    this.camera = new THREE.PerspectiveCamera(40, 1, 0.05, 60);
    this.camera.position.set(3.4, 2.2, 3.2);
    this.camera.lookAt(0, 0.9, 0);
    this.clock = new ServerClock();
    this.history = new FrameHistory();
    this.connection = new StreamConnection(streamUrl(location), {
      onHello: () => { this.clock.reset(); this.history.reset(); this.bodies.clear(); },
      onFrame: (frame, arrival_s) => { this.clock.observe(frame.server_time_s, arrival_s); this.history.push(frame); },
    }, nowEpoch_s);
    this.bodies = new FighterSet(this.room.scene, (id, g) => this.connection.skeletonFor(id, g), 'skin',
      bodyQuality('auto', rendererInfo(this.renderer)));
    this.rendered = { frame_id: null, count: 0 };
    this.last_ms = -Infinity;
  }

  start() {
    this.connection.start();
    this.renderer.setAnimationLoop((t_ms) => this.draw(t_ms));
  }

  resize() {
    const c = this.renderer.domElement;
    if (c.width !== c.clientWidth * this.renderer.getPixelRatio()) {
      this.renderer.setSize(c.clientWidth, c.clientHeight, false);
      this.camera.aspect = c.clientWidth / Math.max(c.clientHeight, 1);
      this.camera.updateProjectionMatrix();
    }
  }

  sample() { // as the viewer: behind the server by the default lag, never before the oldest frame
    const t = this.clock.serverTime(nowEpoch_s()) - DEFAULT_LAG_MS / 1000;
    return sampleAt(this.history, Math.max(t, this.history.frames[0].server_time_s));
  }

  draw(t_ms) {
    if (t_ms - this.last_ms < 1000 / PREVIEW_HZ) return;
    this.last_ms = t_ms;
    this.resize();
    const sample = this.clock.ready && this.history.frames.length ? this.sample() : null;
    if (sample) { this.bodies.pose(sample); this.room.update(sample); }
    this.renderer.render(this.room.scene, this.camera);
    this.rendered = { frame_id: sample?.frame_id ?? null, count: this.rendered.count + 1 };
  }
}

const canvas = document.getElementById('preview');
if (canvas) {
  const preview = new Preview(canvas);
  window.preview = {
    preview,
    get scene() { return preview.room.scene; },
    get rendered() { return preview.rendered; },
    get fighters() { return [...preview.bodies.values()].map((b) => ({ id: b.id, character: b.character, kind: b.kind })); },
  };
  preview.start();
}
