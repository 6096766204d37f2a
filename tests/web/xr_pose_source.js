// A scripted headset for tests/web/test_web_xr_tracker.py (page.evaluate'd with the headset's
// first pose [p, q], XR local-floor space): an object of XRFrame's shape (getViewerPose,
// getPose, session.inputSources) that the page's own tracker (window.sparring.xrTracker)
// reads every 11 ms, with performance.now() as the frame time, as in an XR session's frame
// loop. window.scripted.go(goal, q) walks the head to `goal` at 0.8 m/s, turned to `q`;
// `arrived` says it is there; `walked` lists the head's XR places that were sent. The hands
// are 35 cm either side of the head (along its own X) and 45 cm below it.
([p, q]) => {
  const tracker = window.sparring.xrTracker;
  const s = { p, q, goal: p, walked: [], arrived: true };
  const pose = (at, turn) => ({
    emulatedPosition: false,
    transform: {
      position: { x: at[0], y: at[1], z: at[2], w: 1 },
      orientation: { x: turn[0], y: turn[1], z: turn[2], w: turn[3] },
    },
  });
  const rotated = ([x, y, z, w], v) => { // v turned by the quaternion (x, y, z, w)
    const t = [2 * (y * v[2] - z * v[1]), 2 * (z * v[0] - x * v[2]), 2 * (x * v[1] - y * v[0])];
    return [
      v[0] + w * t[0] + y * t[2] - z * t[1],
      v[1] + w * t[1] + z * t[0] - x * t[2],
      v[2] + w * t[2] + x * t[1] - y * t[0],
    ];
  };
  const hand = (side) => {
    const o = rotated(s.q, [side * 0.35, 0, 0]);
    return [s.p[0] + o[0], s.p[1] - 0.45, s.p[2] + o[2]];
  };
  const frame = {
    getViewerPose: () => pose(s.p, s.q),
    getPose: (space) => pose(hand(space === 'left' ? -1 : 1), s.q),
    session: {
      inputSources: [{ handedness: 'left', gripSpace: 'left' }, { handedness: 'right', gripSpace: 'right' }],
    },
  };
  let last = performance.now();
  s.timer = setInterval(() => {
    const now = performance.now();
    const d = s.goal.map((g, i) => g - s.p[i]);
    const n = Math.hypot(...d);
    const step = (0.8 * (now - last)) / 1000;
    s.p = n <= step ? [...s.goal] : s.p.map((v, i) => v + (d[i] * step) / n);
    s.arrived = n <= step;
    last = now;
    if (tracker.frame(now, frame, 'local-floor')) s.walked.push([...s.p]);
  }, 11);
  s.go = (goal, turn) => { s.goal = goal; s.q = turn; s.arrived = false; };
  window.scripted = s;
  tracker.startSending();
}
