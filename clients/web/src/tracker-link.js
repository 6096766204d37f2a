// The headset tracker's WebSocket (/ws/tracker, protocol/README.md "The headset tracker"):
// authenticates with the tracker token in its first message, then sends pose messages as
// they are handed to it. Poses are only worth their freshness: one that cannot go at once
// (not connected yet, or the socket still holding earlier ones) is dropped, never queued.
// Reconnects with back-off when the server goes away, but not after a refused token (it
// would be refused again) nor after another tracker took over (4000): two headsets would
// only take it from each other in turns.
import { INITIAL_BACKOFF_S, MAX_BACKOFF_S, streamUrl } from './stream.js';

export const REPLACED = 4000;
export const MAX_BUFFERED_BYTES = 4096; // about six messages: older poses are no use

export class TrackerLink {
  /** `onStatus({state, detail})`; state: off | connecting | sending | lost | refused | replaced. */
  constructor(token, { onStatus } = {}, url = streamUrl(location, '/ws/tracker')) {
    this.token = token;
    this.url = url;
    this.onStatus = onStatus;
    this.backoff_s = INITIAL_BACKOFF_S;
    this.ws = null;
    this.timer = null;
    this.stopped = true;
    this.authed = false;
    this.counts = { sent: 0, dropped: 0, errors: 0 };
    this.lastError = null;
    this.state = 'off';
  }

  status(state, detail = '') {
    this.state = state;
    this.onStatus?.({ state, detail });
  }

  start() {
    if (!this.stopped) return;
    this.stopped = false;
    this.open();
  }

  stop() {
    this.stopped = true;
    clearTimeout(this.timer);
    this.ws?.close(1000, 'the XR session ended');
    this.ws = null;
    this.authed = false;
    this.status('off');
  }

  open() {
    this.status('connecting', this.url);
    const ws = new WebSocket(this.url);
    this.ws = ws;
    ws.onopen = () => ws.send(JSON.stringify({ type: 'auth', token: this.token }));
    ws.onmessage = (e) => this.receive(e.data);
    ws.onclose = (e) => this.closed(ws, e);
    ws.onerror = () => {}; // onclose follows and says it
  }

  receive(text) {
    let msg;
    try { msg = JSON.parse(text); } catch { return; }
    if (msg.type === 'auth') this.authenticated(msg.ok === true);
    if (msg.type === 'error') {
      this.counts.errors += 1;
      this.lastError = `${msg.reason}: ${msg.detail}`;
      console.warn('sparring tracker: the server refused a message:', this.lastError);
    }
  }

  authenticated(ok) {
    this.authed = ok;
    if (ok) { this.backoff_s = INITIAL_BACKOFF_S; this.status('sending'); return; }
    this.stopped = true; // the same token would be refused again
    this.status('refused', 'the server refused the tracker token');
  }

  closed(ws, event) {
    if (ws !== this.ws) return;
    this.ws = null;
    this.authed = false;
    if (event.code === REPLACED) { this.stopped = true; this.status('replaced', 'another tracker took over'); }
    if (this.stopped) return;
    const wait = this.backoff_s;
    this.backoff_s = Math.min(this.backoff_s * 2, MAX_BACKOFF_S);
    this.status('lost', `server lost (${event.code}); reconnecting in ${wait.toFixed(2)} s`);
    this.timer = setTimeout(() => { if (!this.stopped) this.open(); }, wait * 1000);
  }

  /** Send one message object now, or drop it (false) if it cannot go at once. */
  send(msg) {
    const ws = this.ws;
    if (!this.authed || !ws || ws.readyState !== WebSocket.OPEN || ws.bufferedAmount > MAX_BUFFERED_BYTES) {
      this.counts.dropped += 1;
      return false;
    }
    ws.send(JSON.stringify(msg));
    this.counts.sent += 1;
    return true;
  }
}
