// The viewer's side of the headset tracker: a page opened with ?tracker_token=... (the URL
// the server prints; the token then leaves the address bar) sends the headset's poses while
// an immersive WebXR session runs (xr-tracker.js, tracker-link.js), once its floor is
// calibrated: the "Calibrate floor" button, or a controller's thumbstick pressed in the
// headset, with the user standing at the room's start point facing the fighter. The room is
// then drawn on the real floor: three.js renders from an offset of the session's local-floor
// space whose poses are world-frame ones. A reset of that space (the user re-centred the
// headset) makes the calibration wrong: it is dropped until the next one.
import { TrackerLink } from './tracker-link.js';
import { XrTracker, originOffset } from './xr-tracker.js';

const SAY = {
  off: 'headset: sends once in VR',
  connecting: 'headset: connecting…',
  sending: 'headset: connected',
  lost: 'headset: server lost, reconnecting',
  refused: 'headset: the tracker token was refused',
  replaced: 'headset: another headset took over',
};

export class Headset {
  /** `ui`: {box, button, status} elements of the page. */
  constructor(renderer, token, ui) {
    this.renderer = renderer;
    this.ui = ui;
    this.base = null; // the running session's local-floor space
    const link = new TrackerLink(token, { onStatus: () => this.show() });
    this.tracker = new XrTracker({ link, storage: localStorage, onCalibration: () => this.placeRoom() });
    renderer.xr.addEventListener('sessionstart', () => this.started());
    renderer.xr.addEventListener('sessionend', () => this.ended());
    ui.button.onclick = () => { this.tracker.tryCalibrate(); this.show(); };
    ui.box.hidden = false;
    this.show();
  }

  started() {
    this.base = this.renderer.xr.getReferenceSpace();
    this.base.addEventListener?.('reset', () => this.tracker.forget());
    this.tracker.startSending();
    this.placeRoom();
  }

  ended() {
    this.base = null; // three.js forgets the offset space itself
    this.tracker.stopSending();
    this.show();
  }

  /** One animation frame: `frame` is the XRFrame while a session runs, else undefined. */
  frame(time_ms, frame) {
    if (frame && this.base) this.tracker.frame(time_ms, frame, this.base);
  }

  placeRoom() {
    const cal = this.tracker.calibration;
    if (this.base) {
      const offset = cal && originOffset(cal);
      const space = offset ? this.base.getOffsetReferenceSpace(new XRRigidTransform(offset.position, offset.orientation)) : this.base;
      this.renderer.xr.setReferenceSpace(space);
    }
    this.show();
  }

  show() {
    const t = this.tracker;
    const floor = t.calibration ? 'floor calibrated' : 'floor not calibrated: stand where you start, facing where the fighter should be, and calibrate';
    this.ui.status.textContent = [SAY[t.link.state] ?? t.link.state, floor, t.lastError].filter(Boolean).join(' · ');
  }
}
