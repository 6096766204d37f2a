// A token given in the page's address (the URLs the server prints carry one), kept for this
// tab only and taken out of the address bar at once: the address is shown, saved in history
// and sent on by copy and paste; sessionStorage keeps it for a reload of this tab and
// nothing else. history.replaceState, not pushState: no history entry keeps it.

/** The token from ?`param`= (then stored under `key`), else the one stored, else ''. */
export function takeToken(param, key) {
  const url = new URL(location.href);
  const given = url.searchParams.get(param);
  if (given === null) return sessionStorage.getItem(key) ?? '';
  sessionStorage.setItem(key, given);
  url.searchParams.delete(param);
  history.replaceState(history.state, '', url);
  return given;
}
