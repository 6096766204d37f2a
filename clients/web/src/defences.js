// The fighters' last defences, each with what the user's strike then did (pure; node-tested).
// A defence (`defence_started`) is matched to the next `strike_blocked` ("blocked") or
// `fighter_hit` ("hit") of the same fighter and the same limb of the user's within MATCH_S
// of its start; once the server's time is past that with neither, it was "clear" (the
// strike went by). Until then its outcome is null (not known yet).

export const MATCH_S = 0.5;
const OUTCOME = Object.freeze({ strike_blocked: 'blocked', fighter_hit: 'hit' });

export class DefenceLog {
  /** Keeps the last `keep` defences, oldest first in `rows`. */
  constructor(keep = 50) {
    this.keep = keep;
    this.rows = [];
  }

  /** One event message of the server's; true if a row was added or changed. */
  add(e) {
    if (e.kind === 'defence_started') {
      this.rows.push({
        t_s: e.t_s, fighter: e.fighter, limb: e.limb, clip: e.clip, defence: e.defence,
        reaction_ms: e.reaction_s == null ? null : e.reaction_s * 1000, outcome: null,
      });
      if (this.rows.length > this.keep) this.rows.shift();
      return true;
    }
    const outcome = OUTCOME[e.kind];
    if (!outcome) return false;
    const row = this.rows.find((r) => r.outcome === null && r.fighter === e.fighter && r.limb === e.limb
      && e.t_s >= r.t_s && e.t_s - r.t_s <= MATCH_S);
    if (!row) return false;
    row.outcome = outcome;
    row.zone = e.zone;
    return true;
  }

  /** The server's time is `now_s`: defences unmatched for longer than MATCH_S were clear. */
  settle(now_s) {
    let changed = false;
    for (const r of this.rows) {
      if (r.outcome === null && now_s - r.t_s > MATCH_S) { r.outcome = 'clear'; changed = true; }
    }
    return changed;
  }

  /** The newest `n` defences, newest first. */
  last(n) {
    return this.rows.slice(-n).reverse();
  }

  clear() {
    this.rows = [];
  }
}
