// The stream connection (protocol v1, WS /ws/stream): parses every message, keeps the
// skeletons by fighter and generation, reconnects with back-off when the server goes away
// (as the Python client: 0.25 s doubling to 5 s, reset by a hello) and stops for good on
// another protocol version, since a retry would get the same answer.
import { decodeFrame, parseMessage } from './protocol.js';

export const INITIAL_BACKOFF_S = 0.25;
export const MAX_BACKOFF_S = 5;

/** The stream URL on the page's own server: ws(s)://host/ws/stream. */
export function streamUrl(location, path = '/ws/stream') {
  return `${location.protocol === 'https:' ? 'wss' : 'ws'}://${location.host}${path}`;
}

export class StreamConnection {
  /**
   * handlers: onHello(hello), onSkeleton(fighter), onEvent(event), onFrame(frame, arrival_s),
   * onStatus({state: 'connecting'|'connected'|'disconnected'|'failed', detail}).
   * `now_s` gives the local clock (seconds) used to stamp arrivals.
   */
  constructor(url, handlers, now_s) {
    this.url = url;
    this.handlers = handlers;
    this.now_s = now_s;
    this.backoff_s = INITIAL_BACKOFF_S;
    this.skeletons = new Map(); // `${id}/${generation}` -> hello fighters[] entry
    this.rate_hz = null;
    this.stopped = false;
    this.ws = null;
    this.timer = null;
  }

  skeletonFor(id, generation) { return this.skeletons.get(`${id}/${generation}`) ?? null; }

  start() {
    this.stopped = false;
    this.open();
  }

  stop() {
    this.stopped = true;
    clearTimeout(this.timer);
    if (this.ws) this.ws.close();
  }

  status(state, detail = '') { this.handlers.onStatus?.({ state, detail }); }

  open() {
    this.status('connecting', this.url);
    const ws = new WebSocket(this.url);
    ws.binaryType = 'arraybuffer';
    this.ws = ws;
    ws.onmessage = (e) => this.receive(e.data);
    ws.onclose = () => this.closed(ws);
    ws.onerror = () => {}; // onclose follows and says it
  }

  closed(ws) {
    if (ws !== this.ws || this.stopped) return;
    this.ws = null;
    const wait = this.backoff_s;
    this.backoff_s = Math.min(this.backoff_s * 2, MAX_BACKOFF_S);
    this.status('disconnected', `server lost; reconnecting in ${wait.toFixed(2)} s`);
    this.timer = setTimeout(() => { if (!this.stopped) this.open(); }, wait * 1000);
  }

  fail(err) {
    this.stopped = true;
    if (this.ws) this.ws.close();
    this.status('failed', err.message);
  }

  receive(data) {
    try {
      if (typeof data === 'string') this.text(parseMessage(data));
      else this.handlers.onFrame?.(decodeFrame(data), this.now_s());
    } catch (err) {
      if (err.message.startsWith('unsupported protocol version')) { this.fail(err); return; }
      console.warn('sparring: dropped a bad message:', err.message); // a server bug; go on
    }
  }

  text(m) {
    if (m.type === 'hello') {
      this.backoff_s = INITIAL_BACKOFF_S;
      this.skeletons.clear();
      this.rate_hz = m.rate_hz;
      m.fighters.forEach((f) => this.skeletons.set(`${f.id}/${f.generation}`, f));
      this.status('connected', `${m.fighters.length} fighter(s) at ${m.rate_hz} Hz`);
      this.handlers.onHello?.(m);
    } else if (m.type === 'skeleton') {
      this.skeletons.set(`${m.fighter.id}/${m.fighter.generation}`, m.fighter);
      this.handlers.onSkeleton?.(m.fighter);
    } else {
      this.handlers.onEvent?.(m);
    }
  }
}
