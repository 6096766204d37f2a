// The supervisor's WebSocket (/ws/supervisor): authenticates with the token, sends orders and
// character changes, hands on answers, events and the 10 Hz state, and reconnects with
// back-off. The server sends nothing unasked before the token is accepted. Once it is, a
// server that stops sending state for a second counts as lost, even if the socket looks
// open (a hung server or a dead network does not always close it).
import { INITIAL_BACKOFF_S, MAX_BACKOFF_S, streamUrl } from './stream.js';

export const STALE_AFTER_S = 1.0;
const NO_TOKEN = 'no valid token: enter the supervisor token below (orders are refused)';

export class SupervisorLink {
  /** handlers: onMessage(msg), onStatus({state: 'connecting'|'connected'|'lost', detail, authed}). */
  constructor(token, handlers) {
    this.token = token;
    this.handlers = handlers;
    this.backoff_s = INITIAL_BACKOFF_S;
    this.ws = null;
    this.authed = false;
    this.lastHeard_ms = 0;
    this.state = 'connecting';
    this.watchdog = setInterval(() => this.checkStale(), 250);
  }

  start() { this.open(); }

  status(state, detail = '') {
    this.state = state;
    this.handlers.onStatus?.({ state, detail, authed: this.authed });
  }

  open() {
    this.status('connecting', 'connecting to the server…');
    const ws = new WebSocket(streamUrl(location, '/ws/supervisor'));
    this.ws = ws;
    ws.onopen = () => {
      this.lastHeard_ms = performance.now();
      if (this.token) ws.send(JSON.stringify({ type: 'auth', token: this.token }));
      else this.status('connected', NO_TOKEN);
    };
    ws.onmessage = (e) => this.receive(e.data);
    ws.onclose = () => this.closed(ws);
  }

  closed(ws) {
    if (ws !== this.ws) return;
    this.ws = null;
    this.authed = false;
    const wait = this.backoff_s;
    this.backoff_s = Math.min(this.backoff_s * 2, MAX_BACKOFF_S);
    this.status('lost', `server lost; retrying in ${wait.toFixed(2)} s`);
    setTimeout(() => this.open(), wait * 1000);
  }

  checkStale() {
    // Without the token the server is silent by design: only a supervised link can go stale.
    const silent_ms = performance.now() - this.lastHeard_ms;
    if (this.state === 'connected' && this.authed && silent_ms > STALE_AFTER_S * 1000) {
      this.status('lost', 'the server stopped answering');
      this.ws?.close(); // onclose reconnects
    }
  }

  receive(text) {
    let msg;
    try { msg = JSON.parse(text); } catch { return; }
    this.lastHeard_ms = performance.now();
    if (msg.type === 'auth') this.authed = msg.ok;
    if (msg.type === 'auth' || (msg.type === 'state' && this.state !== 'connected')) {
      this.backoff_s = INITIAL_BACKOFF_S;
      this.status('connected', this.authed ? 'supervising' : NO_TOKEN);
    }
    this.handlers.onMessage?.(msg);
  }

  /** Send {type: 'order', order} or {type: 'character', name}; false if not connected. */
  send(msg) {
    if (!this.ws || this.ws.readyState !== WebSocket.OPEN) return false;
    this.ws.send(JSON.stringify(msg));
    return true;
  }

  setToken(token) {
    this.token = token;
    this.send({ type: 'auth', token });
  }
}
