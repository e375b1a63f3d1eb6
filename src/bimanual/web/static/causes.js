// Why the ball was lost, in words: from the run's end event (bimanual.sim.results
// outcome_event: its "cause", compression, palm tilt and grip margin) and the scenario's ball limits.

// end: the terminal event; limits: { damage_m, tilt_deg }; leaderSpeed: the leader hand's
// speed [m/s] just before the end, if known.
export function lossCause(end, limits, leaderSpeed) {
  if (!end) return null;
  const at = `t = ${Number(end.t).toFixed(3)} s`;
  const mm = (m) => `${(m * 1e3).toFixed(1)} mm`;
  if (end.event === "ball_dropped" && end.cause === "palm_tilt") {
    const limit = limits.tilt_deg != null ? ` (limit ${limits.tilt_deg}°)` : "";
    return `Ball dropped at ${at}: tilt — the ${end.palm}'s palm turned ` +
      `${Number(end.palm_tilt_deg).toFixed(1)}° off the hands' line${limit}, and the ball slipped off it.`;
  }
  if (end.event === "ball_dropped" && end.cause === "friction_cone") {
    return `Ball dropped at ${at}: slip — the ${end.palm}'s palm (` +
      `${Number(end.palm_tilt_deg).toFixed(1)}° off the hands' line) could no longer hold it by ` +
      `friction against its squeeze, weight and acceleration.`;
  }
  if (end.event === "ball_dropped") {
    const speed = leaderSpeed != null ? ` (leader hand at ${leaderSpeed.toFixed(2)} m/s)` : "";
    return `Ball dropped at ${at}: speed — the hands parted (compression reached 0): ` +
      `the leader moved away faster than the follower followed${speed}.`;
  }
  if (end.event === "ball_damaged") {
    const limit = limits.damage_m != null ? `, beyond its ${mm(limits.damage_m)} damage limit` : "";
    const c = end.compression_m != null ? ` to ${mm(end.compression_m)}` : "";
    return `Ball damaged at ${at}: squeeze — the hands pressed it${c}${limit}.`;
  }
  if (end.event === "diverged") return `Run ended at ${at}: the simulation diverged (a joint ran away).`;
  return null;
}

// The end event of a run: its last event whose name is the outcome.
export function endEvent(events, outcome) {
  if (!events || !outcome) return null;
  for (let i = events.length - 1; i >= 0; i--) if (events[i].event === outcome) return events[i];
  return null;
}
