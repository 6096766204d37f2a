// The supervisor panel (/supervisor?token=TOKEN): orders by button or key, the character
// picker, the fighter's state, each strike's outcome, the sparring both ways (spar-panel.js),
// and live plots of latency and errors.
// `window.panel` is its debug face (the browser tests read it).
import { takeToken } from './address-token.js';
import { drawBars, drawLines } from './plot.js';
import { SparPanel } from './spar-panel.js';
import { SupervisorLink } from './supervisor-link.js';

// One key per order, as the paper's supervisor used the keyboard: a/d kick left/right, q/e
// punch left/right (home row legs, row above arms; "left" is the fighter's own left limb).
export const KEYS = Object.freeze({ a: 'kick-left', d: 'kick-right', q: 'punch-left', e: 'punch-right' });
const MAX_STRIKES = 12;
const PLOT_SPAN_S = 30;
const $ = (id) => document.getElementById(id);
const fmt = (v, digits = 1, unit = '') => (v == null ? '–' : `${Number(v).toFixed(digits)}${unit}`);

class Panel {
  constructor(token) {
    this.strikes = new Map(); // order_id -> row
    this.messages = [];
    this.events = [];
    this.state = null;
    this.delays = []; // [t_s, ms above the best delay seen]
    this.ticks = []; // [t_s, tick lateness p99 ms]
    this.bestOffset_ms = Infinity;
    this.spar = new SparPanel();
    this.link = new SupervisorLink(token, { onMessage: (m) => this.receive(m), onStatus: (s) => this.status(s) });
  }

  start() {
    this.link.start();
    setInterval(() => this.pollHealth(), 1000);
    setInterval(() => this.plot(), 250);
  }

  status({ state, detail, authed }) {
    this.linkState = state;
    this.authed = authed;
    const banner = $('link');
    banner.className = state;
    banner.textContent = state === 'connected' ? `Connected: ${detail}` : state === 'lost' ? `SERVER LOST: ${detail}` : detail;
    document.body.classList.toggle('lost', state !== 'connected');
  }

  order(order) {
    if (!this.link.send({ type: 'order', order })) this.say(`${order}: not sent, the server is not connected`, 'refused');
    else this.say(`${order}: sent`);
  }

  autonomy(on) {
    if (!this.link.send({ type: 'autonomy', on })) this.say('autonomy: not sent, no server', 'refused');
  }

  character(name) {
    if (!this.link.send({ type: 'character', name })) this.say(`character ${name}: not sent, no server`, 'refused');
  }

  say(text, kind = 'info') {
    this.messages.push({ text, kind });
    const li = document.createElement('li');
    li.textContent = text;
    li.className = kind;
    $('messages').prepend(li);
    while ($('messages').children.length > 8) $('messages').lastChild.remove();
  }

  receive(m) {
    if (m.type === 'state') this.showState(m);
    else if (m.type === 'answer') this.answer(m);
    else if (m.type === 'event') this.event(m);
    else if (m.type === 'auth' && !m.ok) this.say('the supervisor token was refused: orders will be refused', 'refused');
    else if (m.type === 'error') this.say(`server: ${m.reason}`, 'refused');
  }

  answer(m) {
    const what = m.request === 'order' ? m.value : m.request === 'autonomy' ? `autonomous ${m.value}` : `character ${m.value}`;
    if (!m.accepted) { this.say(`${what ?? m.request} refused: ${m.reason}`, 'refused'); return; }
    this.say(`${what} accepted${m.order_id != null ? ` (order ${m.order_id})` : ''}`, 'accepted');
    if (m.request === 'order') this.row(m.order_id, { order: m.value, status: 'preparing' });
  }

  event(m) {
    this.events.push(m);
    if (this.events.length > 200) this.events.shift();
    this.spar.event(m);
    const id = m.order_id;
    if (m.kind === 'strike_started') this.row(id, { order: m.order, status: 'striking', clip: m.clip, search_ms: m.search_ms, latency_ms: m.latency_ms, reachable: m.reachable });
    else if (m.kind === 'contact') this.row(id, { order: m.order, status: 'contact', clip: m.clip, error_m: m.error_m, head_error_m: m.head_error_m, hit: m.hit });
    else if (m.kind === 'strike_ended' && this.strikes.has(id)) this.row(id, { status: this.strikes.get(id).hit ? 'hit' : 'dodged' });
    else if (m.kind === 'order_refused') {
      this.say(`${m.order} refused: ${m.reason}`, 'refused');
      if (id != null) this.row(id, { order: m.order, status: `refused: ${m.reason}` });
    } else if (m.kind === 'tracking_lost' || m.kind === 'tracking_ok') this.say(m.kind.replace('_', ' '));
    else if (m.kind === 'character_changed') this.say(`fighter ${m.fighter} is now ${m.character}`, 'accepted');
  }

  row(id, fields) {
    const key = id ?? `local-${this.strikes.size}`;
    this.strikes.set(key, { order_id: id, ...this.strikes.get(key), ...fields });
    while (this.strikes.size > MAX_STRIKES) this.strikes.delete(this.strikes.keys().next().value);
    this.showStrikes();
  }

  showStrikes() {
    const body = $('strikes');
    body.replaceChildren(...[...this.strikes.values()].reverse().map((s) => {
      const tr = document.createElement('tr');
      const outcome = s.hit == null ? s.status : s.hit ? 'hit' : 'dodged';
      [s.order_id, s.order, s.clip ?? '–', fmt(s.search_ms, 1, ' ms'), fmt(s.latency_ms, 0, ' ms'),
        fmt(s.error_m == null ? null : s.error_m * 100, 1, ' cm'), fmt(s.head_error_m == null ? null : s.head_error_m * 100, 1, ' cm'), outcome]
        .forEach((v) => { const td = document.createElement('td'); td.textContent = v ?? '–'; tr.appendChild(td); });
      tr.className = s.hit == null ? '' : s.hit ? 'hit' : 'dodged';
      return tr;
    }));
  }

  showState(m) {
    this.state = m;
    const box = $('autonomous');
    if (box && document.activeElement !== box) box.checked = Boolean(m.autonomous);
    const arrival_ms = performance.timeOrigin + performance.now();
    const offset = arrival_ms - m.server_time_s * 1000;
    if (m.server_time_s < (this.delays.at(-1)?.[0] ?? 0)) { // a restarted server restarts its time
      this.delays = []; this.ticks = []; this.bestOffset_ms = Infinity;
      this.spar.reset();
    }
    this.bestOffset_ms = Math.min(this.bestOffset_ms, offset);
    this.delays.push([m.server_time_s, offset - this.bestOffset_ms]);
    if (this.delays.length > 600) this.delays.shift();
    const f = m.fighters[0] ?? {};
    $('tracking').textContent = m.tracking;
    $('tracking').className = m.tracking === 'ok' ? 'ok' : 'bad';
    $('fighter-state').textContent = f.preparing ? `${f.state} (preparing a strike)` : f.state ?? '–';
    $('distance').textContent = fmt(f.distance_m, 2, ' m');
    $('character').textContent = f.character ? `${f.character} (${fmt(f.height_m, 2, ' m')})` : '–';
    $('frame').textContent = `${m.frame_id} at ${fmt(m.server_time_s, 1, ' s')}`;
    $('head').textContent = m.head_m ? m.head_m.map((v) => v.toFixed(2)).join(', ') : '–';
    this.fillCharacters(m.characters, f.character);
    this.spar.state(m);
  }

  fillCharacters(names, current) {
    const pick = $('character-pick');
    if (pick.dataset.names !== names.join(',')) {
      pick.replaceChildren(...names.map((n) => new Option(n, n)));
      pick.dataset.names = names.join(',');
      if (current) pick.value = current;
    }
  }

  async pollHealth() {
    try {
      const h = await (await fetch('/api/health')).json();
      if (h.tick_late_p99_ms != null && this.state) this.ticks.push([this.state.server_time_s, h.tick_late_p99_ms]);
      if (this.ticks.length > 120) this.ticks.shift();
    } catch { /* the link banner already says the server is lost */ }
  }

  plot() {
    const strikes = [...this.strikes.values()];
    const started = this.events.filter((e) => e.kind === 'strike_started');
    drawLines($('latency-plot'), 'latency', 'ms', [
      { label: 'state delay', colour: '#5cc8ff', points: this.delays },
      { label: 'tick lateness p99', colour: '#ffb347', points: this.ticks },
      { label: 'order → strike', colour: '#ff6b8b', dots: true, points: started.map((e) => [e.t_s, e.latency_ms ?? 0]) },
      { label: 'search', colour: '#b48cff', dots: true, points: started.map((e) => [e.t_s, e.search_ms ?? 0]) },
    ], PLOT_SPAN_S);
    this.spar.plot();
    drawBars($('error-plot'), 'error at contact', 'cm', strikes.filter((s) => s.error_m != null).map((s) => ({
      value: s.error_m * 100, colour: s.hit ? '#4fd07a' : '#ff8c42', label: s.hit ? 'hit' : 'dodge',
    })));
  }
}

function wire(panel) {
  document.querySelectorAll('[data-order]').forEach((b) => { b.onclick = () => panel.order(b.dataset.order); });
  window.addEventListener('keydown', (e) => {
    if (e.target.closest?.('input, select, textarea') || e.ctrlKey || e.metaKey || e.altKey || e.repeat) return;
    const order = KEYS[e.key.toLowerCase()];
    if (order) { e.preventDefault(); panel.order(order); }
  });
  $('character-apply').onclick = () => panel.character($('character-pick').value);
  $('autonomous').onchange = () => panel.autonomy($('autonomous').checked);
  $('token-form').onsubmit = (e) => {
    e.preventDefault();
    sessionStorage.setItem('sparring-token', $('token').value);
    panel.link.setToken($('token').value);
  };
}

function main() {
  const token = takeToken('token', 'sparring-token');
  $('token').value = token;
  const panel = new Panel(token);
  wire(panel);
  window.panel = panel;
  panel.start();
}

main();
