// The supervisor panel's Sparring section: per fighter, the blows both ways and the
// defences, counted by the server (the state's `spar`, so they survive a page reload), the
// last skip's reason and the last defences with their outcome (from the events, as they
// come), and a bar per recent defence of its reaction time, coloured by its outcome.
import { DefenceLog } from './defences.js';
import { drawBars } from './plot.js';

const SHOWN = 10; // defences in the table
export const PLOTTED = 15; // defences on the reaction plot, a bar each
export const COLOURS = Object.freeze({ blocked: '#4fd07a', hit: '#ff6b6b', clear: '#5cc8ff', pending: '#9aa6b8' });
// The count rows: label, then the paths into a fighter's `spar` shown on that row.
const COUNTS = [
  ['strikes seen coming', ['incoming']],
  ['hits taken: head / trunk / leg', ['hits_taken.head', 'hits_taken.trunk', 'hits_taken.leg']],
  ['blocked', ['blocked']],
  ['defences started', ['defences.started']],
  ['defences skipped', ['defences.skipped']],
  ['its strikes: hit / missed the user', ['hits_given', 'misses_given']],
];
const $ = (id) => document.getElementById(id);
const pick = (obj, path) => path.split('.').reduce((o, k) => o?.[k], obj);

function cell(tag, text, attrs = {}) {
  const el = document.createElement(tag);
  el.textContent = text;
  Object.entries(attrs).forEach(([k, v]) => el.setAttribute(k, v));
  return el;
}

export class SparPanel {
  constructor() {
    this.log = new DefenceLog();
    this.lastSkip = new Map(); // fighter id -> the last defence_skipped event
    this.fighters = [];
  }

  /** A server restarted: what was seen of the old one goes. */
  reset() {
    this.log.clear();
    this.lastSkip.clear();
    this.showDefences();
  }

  event(m) {
    if (m.kind === 'defence_skipped') { this.lastSkip.set(m.fighter, m); this.showCounts(); }
    if (this.log.add(m)) this.showDefences();
  }

  state(m) {
    if (this.log.settle(m.server_time_s)) this.showDefences();
    this.fighters = m.fighters;
    this.showCounts();
  }

  showCounts() {
    const head = cell('tr', '');
    head.append(cell('th', ''), ...this.fighters.map((f) => cell('th', `fighter ${f.id} (${f.character})`)));
    const rows = COUNTS.map(([label, paths]) => {
      const tr = cell('tr', '');
      tr.append(cell('th', label), ...this.fighters.map((f) => {
        const td = cell('td', '');
        paths.forEach((p, i) => {
          if (i) td.append(' / ');
          td.append(cell('span', String(pick(f.spar, p) ?? '–'), { 'data-fighter': f.id, 'data-count': p }));
        });
        if (paths[0] === 'defences.skipped') td.append(this.skipReason(f.id));
        return td;
      }));
      return tr;
    });
    $('spar-counts').replaceChildren(head, ...rows);
  }

  skipReason(fid) {
    const last = this.lastSkip.get(fid);
    return last ? cell('span', ` (last: ${last.reason}, ${last.limb ?? '?'})`, { class: 'reason', 'data-fighter': fid }) : '';
  }

  showDefences() {
    $('defences').replaceChildren(...this.log.last(SHOWN).map((d) => {
      const tr = cell('tr', '', { class: `outcome-${d.outcome ?? 'pending'}` });
      const reaction = d.reaction_ms == null ? '–' : `${d.reaction_ms.toFixed(0)} ms`;
      [`${d.t_s.toFixed(1)} s`, d.fighter, d.limb ?? '–', d.clip ?? '–', reaction, d.outcome ?? '…']
        .forEach((v) => tr.appendChild(cell('td', String(v))));
      return tr;
    }));
  }

  plot() {
    const shown = this.log.rows.filter((d) => d.reaction_ms != null).slice(-PLOTTED);
    drawBars($('reaction-plot'), 'defence reaction time', 'ms', shown.map((d) => ({
      value: d.reaction_ms, colour: COLOURS[d.outcome ?? 'pending'], label: d.outcome ?? '…',
    })));
  }
}
