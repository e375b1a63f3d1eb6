// Live teleoperation: the operator's device (pad + depth slider + keys), the controls, the
// robot's view and the plots of the last seconds. Protocol: docs/teleop.md.
import { addViewport, wireToggles } from "./views.js";
import { Plots, plotSpecs } from "./plots.js";
import { lossCause } from "./causes.js";
import { installShortcuts } from "./keys.js";

const $ = (id) => document.getElementById(id);
const SEND_PERIOD_MS = 10;     // device messages at 100 Hz, well inside the 100 ms watchdog
const HISTORY_S = 12;          // the plots show the last seconds
const PLOT_PERIOD_MS = 100;    // the plots redraw at 10 Hz; the robot every frame
const READOUT_PERIOD_MS = 100;
const PAD_PERIOD_MS = 33;      // the pad at 30 Hz at most while the robot is not drawn
const SPEED_WINDOW_S = 0.1;    // the leader's speed before a drop, over this window

export function startLive(info) {
  $("mode-title").textContent = "live teleoperation";
  const token = new URLSearchParams(location.search).get("token");
  const view = addViewport(info, `leader <b class="lead">left arm</b> · follower <b class="foll">right arm</b> · drag to orbit, wheel to zoom`);
  wireToggles(() => [view.robot]);
  const plots = new Plots($("plots"), null);
  let gainUnits;   // the units the gains' plots are titled with: the controller's own
  window.livePlots = plots;
  window.liveView = view.robot;
  window.liveDevice = () => [...device];
  window.liveState = () => state;

  let ws = null, canControl = false, state = null, lastDropped = null;
  let noticeId = null, resets = null;   // the last notice shown, the resets seen
  let device = [0, 0, 0];          // device position [m], device frame (x depth, y, z)
  let seq = Date.now() * 1000;     // increasing across page reloads
  let stateCount = 0, drawCount = 0;
  window.stateHz = 0; window.drawHz = 0;
  // The last seconds: t, d [mm], |f| [N], Kp (7), Kd (7), leader hand (3).
  let hist = { t: [], d: [], f: [], kp: [], kd: [], hand: [] };
  const clearHistory = () => { hist = { t: [], d: [], f: [], kp: [], kd: [], hand: [] }; };

  function connect() {
    const q = token ? `?token=${encodeURIComponent(token)}` : "";
    ws = new WebSocket(`ws://${location.host}/ws${q}`);
    ws.onopen = () => setBadge("conn", "connected", true);
    ws.onclose = () => { setBadge("conn", "disconnected", false); setTimeout(connect, 1000); };
    ws.onmessage = (ev) => onMessage(JSON.parse(ev.data));
  }

  function onMessage(msg) {
    if (msg.type === "hello") {
      canControl = msg.control;
      setBadge("role", canControl ? "control" : "watch only (no token)", canControl);
      document.querySelectorAll(".live-only button, .live-only select").forEach((el) => { el.disabled = !canControl; });
    } else if (msg.type === "state") {
      state = msg;
      stateCount++;
      const units = JSON.stringify(msg.gain_units || null);
      // Another controller's units: the gains so far (in the old units) leave the plots.
      if (units !== gainUnits) {
        if (gainUnits !== undefined) { hist.kp = hist.kp.map(() => []); hist.kd = hist.kd.map(() => []); }
        gainUnits = units;
        plots.retitle(plotSpecs([""], msg.gain_units || null));
      }
      const n = hist.t.length;
      if (n && msg.t < hist.t[n - 1]) clearHistory();   // a reset
      if (!n || msg.t > hist.t[hist.t.length - 1]) {
        hist.t.push(msg.t);
        hist.d.push(msg.distance_error_m * 1e3);
        hist.f.push(msg.contact_force_n);
        hist.kp.push(msg.kp || []);
        hist.kd.push(msg.kd || []);
        hist.hand.push(msg.hand_left || [0, 0, 0]);
      }
      let drop = 0;
      while (drop < hist.t.length && hist.t[drop] < msg.t - HISTORY_S) drop++;
      if (drop) for (const k of Object.keys(hist)) hist[k].splice(0, drop);
      if (resets !== null && msg.resets !== resets) recentre();   // a reset from elsewhere
      resets = msg.resets;
    } else if (msg.type === "control_failed") {
      showNotice(`${msg.action}: ${msg.error}`, true);   // told on the page, not in the drops
    } else if (msg.type === "dropped") {
      lastDropped = msg.detail;
    }
  }

  const send = (obj) => { if (ws && ws.readyState === WebSocket.OPEN) ws.send(JSON.stringify(obj)); };
  const control = (action, arg) => send({ type: "control", action, arg });

  // The device back at the pad's centre (a reset starts the leader at its home again).
  function recentre() {
    device = [0, 0, 0];
    depth.value = 0;
    padDrawn = null;
  }

  function showNotice(text, bad = false) {
    const el = $("notice");
    el.hidden = !text;
    el.textContent = text;
    el.classList.toggle("bad", bad);
  }

  // Reset and Record reset the session: the pad is centred before the action is sent, so
  // that no message of the old position reaches the reset leader.
  const actions = {
    start: () => control("start"),
    pause: () => control("pause"),
    toggle: () => control(state && state.running ? "pause" : "start"),
    reset: () => { recentre(); control("reset"); },
    record: () => {
      if (state && state.recording) { control("record_stop"); return; }
      recentre();
      control("record_start");
    },
  };

  function setBadge(id, text, on) {
    const el = $(id);
    el.textContent = text;
    el.className = "badge " + (on ? "on" : "off");
  }

  // --- the device -------------------------------------------------------------------------
  const pad = $("pad"), depth = $("depth");
  const half = () => (state && state.workspace_half_m) || 0.05;
  const clamp = (v) => Math.max(-half() * 0.98, Math.min(half() * 0.98, v));

  // A drag moves the device by the pointer's displacement from where the drag began, so a
  // click anywhere on the pad does not make the leader jump (the full pad is the workspace).
  let grab = null;
  pad.addEventListener("pointerdown", (e) => {
    grab = { x: e.clientX, y: e.clientY, y0: device[1], z0: device[2] };
    pad.setPointerCapture(e.pointerId);
  });
  pad.addEventListener("pointermove", (e) => {
    if (!grab) return;
    const r = pad.getBoundingClientRect(), h = half();
    device[1] = clamp(grab.y0 + ((e.clientX - grab.x) / r.width) * 2 * h);
    device[2] = clamp(grab.z0 - ((e.clientY - grab.y) / r.height) * 2 * h);
    sendDevice();
  });
  const release = () => { grab = null; };
  pad.addEventListener("pointerup", release);
  pad.addEventListener("pointercancel", release);
  depth.addEventListener("input", () => { device[0] = Number(depth.value) * half() * 0.98; sendDevice(); });
  window.addEventListener("keydown", (e) => {
    const step = half() * 0.04, h = half() * 0.98;
    const moves = { ArrowLeft: [1, -step], ArrowRight: [1, step], ArrowUp: [2, step],
                    ArrowDown: [2, -step], w: [0, step], s: [0, -step] };
    if (e.target.tagName === "SELECT" || e.target.tagName === "INPUT") return;
    if (e.ctrlKey || e.metaKey || e.altKey) return;
    if (e.key === "c") { device = [0, 0, 0]; depth.value = 0; sendDevice(); return; }
    const m = moves[e.key];
    if (!m) return;
    e.preventDefault();
    device[m[0]] = Math.max(-h, Math.min(h, device[m[0]] + m[1]));
    depth.value = device[0] / h;
    sendDevice();
  });

  function sendDevice() {
    if (!canControl || !state || state.device !== "browser") return;
    seq += 1;
    send({ type: "device", seq, pos: device.map((v) => Math.round(v * 1e6) / 1e6) });
  }
  // A haptic device streams its position whether or not it moves; so does the page.
  setInterval(() => { if (state && state.running) sendDevice(); }, SEND_PERIOD_MS);

  let padDrawn = null;   // what the pad shows, to redraw it only when that changes
  // Redraw the pad if what it shows changed; returns whether it did.
  function drawPad() {
    const key = JSON.stringify([device, state && state.device_command, state && state.rendered_force_device_n, half()]);
    if (key === padDrawn) return false;
    padDrawn = key;
    const ctx = pad.getContext("2d"), W = pad.width, H = pad.height, h = half();
    ctx.fillStyle = "#0c1014"; ctx.fillRect(0, 0, W, H);
    ctx.strokeStyle = "#2a323b"; ctx.lineWidth = 1;
    for (let i = 1; i < 4; i++) {
      ctx.beginPath(); ctx.moveTo((i * W) / 4, 0); ctx.lineTo((i * W) / 4, H); ctx.stroke();
      ctx.beginPath(); ctx.moveTo(0, (i * H) / 4); ctx.lineTo(W, (i * H) / 4); ctx.stroke();
    }
    const toPx = (y, z) => [((y / h) + 1) * W / 2, (1 - z / h) * H / 2];
    let cmd = device;
    if (state && state.device !== "browser" && state.device_command) cmd = state.device_command;
    const [px, py] = toPx(cmd[1], cmd[2]);
    if (state && state.device_command) {   // where the rate-limited command is now
      const [qx, qy] = toPx(state.device_command[1], state.device_command[2]);
      ctx.strokeStyle = "#8a96a3"; ctx.beginPath(); ctx.arc(qx, qy, 6, 0, 2 * Math.PI); ctx.stroke();
    }
    ctx.fillStyle = "#4ea1ff";
    ctx.beginPath(); ctx.arc(px, py, 8, 0, 2 * Math.PI); ctx.fill();
    if (state && state.rendered_force_device_n) {
      // The force a haptic device would push the hand with, 10 px per newton.
      const f = state.rendered_force_device_n;
      ctx.strokeStyle = "#ff5d5d"; ctx.lineWidth = 3;
      ctx.beginPath(); ctx.moveTo(px, py); ctx.lineTo(px + f[1] * 10, py - f[2] * 10); ctx.stroke();
    }
    ctx.fillStyle = "#8a96a3"; ctx.font = "11px sans-serif";
    ctx.fillText(`y ±${(h * 100).toFixed(0)} cm →`, 6, H - 6);
    ctx.fillText("z ↑", 6, 14);
    return true;
  }

  function updatePlots() {
    const col = (rows, j) => rows.map((r) => (r[j] == null ? null : r[j]));
    plots.setData({
      err: [hist.t, hist.d],
      force: [hist.t, hist.f],
      kp: [hist.t, ...[0, 1, 2, 3, 4, 5, 6].map((j) => col(hist.kp, j))],
      kd: [hist.t, ...[0, 1, 2, 3, 4, 5, 6].map((j) => col(hist.kd, j))],
    });
  }

  // The leader hand's speed [m/s] over the last SPEED_WINDOW_S before time t.
  function leaderSpeed(t) {
    let k = hist.t.length - 1;
    while (k > 0 && hist.t[k] > t) k--;
    let j = k;
    while (j > 0 && hist.t[k] - hist.t[j] < SPEED_WINDOW_S) j--;
    const dt = hist.t[k] - hist.t[j];
    if (!(dt > 0)) return null;
    const a = hist.hand[j], b = hist.hand[k];
    return Math.hypot(b[0] - a[0], b[1] - a[1], b[2] - a[2]) / dt;
  }

  // --- readouts ---------------------------------------------------------------------------
  // What the session is doing: running, paused (by the user, or by an end), recording.
  function sessionPhase(s) {
    const rec = s.recording ? " · recording" : "";
    if (s.running) return { text: `running${rec}`, badge: `running${rec}`, cls: "good" };
    if (s.outcome && s.outcome !== "completed") {
      return { text: `paused: ${s.outcome.replace("_", " ")} (Reset to try again)${rec}`, badge: "ended", cls: "warn" };
    }
    return { text: `paused${rec} (Start or space to run)`, badge: `paused${rec}`, cls: "warn" };
  }

  // A value in its unit; a value that rounds to zero is "0.00", never "-0.00".
  const fmt = (v, scale, digits, unit) => (v == null ? "—" : `${(v * scale).toFixed(digits).replace(/^-(0\.?0*)$/, "$1")} ${unit}`);
  const vec = (v) => (v ? v.map((x) => x.toFixed(2)).join(", ") : "—");

  function updateReadout() {
    if (!state) return;
    const s = state, tm = s.timing || {};
    const phase = sessionPhase(s);
    $("r-session").textContent = phase.text;
    $("r-session").className = phase.cls;
    setBadge("run-state", phase.badge, s.running);
    $("r-t").textContent = `${s.t.toFixed(3)} s · ${s.controller}`;
    $("r-ball").textContent = s.ball_state;
    $("r-ball").className = s.ball_state === "held" ? "good" : "warn";
    $("r-outcome").textContent = s.outcome || "none yet";
    $("r-comp").textContent = fmt(s.compression_m, 1e3, 2, "mm");
    $("r-force").textContent = fmt(s.contact_force_n, 1, 3, "N");
    $("r-err").textContent = fmt(s.distance_error_m, 1e3, 2, "mm");
    $("r-render").textContent = `[${vec(s.rendered_force_device_n)}] N`;
    $("r-cmd").textContent = `[${device.map((v) => (v * 1e3).toFixed(1)).join(", ")}] mm (${s.device})`;
    $("r-input").textContent = s.input_lost ? "LOST (leader holds)" : s.waiting_for_device ? "waiting for device" : "ok";
    $("r-input").className = s.input_lost ? "warn" : "good";
    const drops = Object.entries(s.drops || {}).map(([k, v]) => `${k} ${v}`).join(", ");
    $("r-drops").textContent = (drops || "none") + (lastDropped ? ` · last: ${lastDropped}` : "");
    const ms = (v) => (v == null ? "—" : v.toFixed(3));
    $("r-late").textContent = `${ms(tm.lateness_median_ms)} / ${ms(tm.lateness_p99_ms)} / ${ms(tm.lateness_max_ms)} ms`;
    const lat = (tm.receive_to_command_ms || {});
    $("r-lat").textContent = `${ms(lat.median)} / ${ms(lat.p99)} ms`;
    const cap = view.robot.software ? ` (CPU ≤${view.robot.maxHz})` : "";
    $("r-rate").textContent = `${window.stateHz.toFixed(0)} state/s · ${window.drawHz.toFixed(0)} fps${cap}`;
    const recorded = `${s.recorded_ticks || 0} ticks (${((s.recorded_ticks || 0) * (s.control_period_s || 0.001)).toFixed(2)} s)`;
    $("r-rec").textContent = s.recording ? `recording… ${recorded}` : (s.last_saved ? `saved ${s.last_saved}` : "off");
    if (s.notice && s.notice.id !== noticeId) {
      noticeId = s.notice.id;
      if (s.notice.text) showNotice(s.notice.text);
    }
    $("btn-start").classList.toggle("active", s.running);
    $("btn-record").classList.toggle("active", s.recording);
    $("btn-record").textContent = s.recording ? "Stop recording" : "Record";
    const sel = $("controller");
    if (sel.options.length !== s.controllers.length) {
      sel.innerHTML = s.controllers.map((c) => `<option>${c}</option>`).join("");
    }
    if (document.activeElement !== sel) sel.value = s.controller;
    const limits = { damage_m: s.ball_damage_compression_m, tilt_deg: s.ball_max_palm_tilt_deg };
    const cause = s.end ? lossCause(s.end, limits, leaderSpeed(s.end.t)) : null;
    $("banner").hidden = !cause;
    if (cause) $("banner").textContent = `${cause} Reset to try again.`;
  }

  // A button gives its focus back, so that the space bar stays the page's shortcut.
  const click = (id, act) => { $(id).onclick = (e) => { e.currentTarget.blur(); act(); }; };
  click("btn-start", actions.start);
  click("btn-pause", actions.pause);
  click("btn-reset", actions.reset);
  click("btn-record", actions.record);
  const allowed = (act) => () => { if (canControl) act(); };
  installShortcuts([
    ["space", "start / pause", [" "], allowed(actions.toggle)],
    ["r", "reset (a recording is saved first), the pad re-centred", ["r"], allowed(actions.reset)],
    ["?", "this help", [], null],
    ["Esc", "close the help", [], null],
    ["← → ↑ ↓", "device y / z", [], null],
    ["W S", "device x", [], null],
    ["C", "centre the device", [], null],
  ]);
  $("controller").onchange = (e) => control("controller", e.target.value);

  // A page update: the robot posed from the newest state and drawn (skipped when nothing
  // changed: a paused session leaves the CPU to the loop). The pad is redrawn in the frames
  // the robot is drawn in, or PAD_PERIOD_MS after its last redraw when the robot is not: a
  // state changes the pad's force and command at 60 Hz, and each page frame that changes
  // only the pad costs the browser's compositor as much again.
  let padAt = -Infinity;
  function frame(now) {
    if (state) view.robot.update(state, state.robot_version);
    const drawn = view.robot.render(now);
    if (drawn) drawCount++;
    if ((drawn || now - padAt >= PAD_PERIOD_MS) && drawPad()) padAt = now;
    requestAnimationFrame(frame);
  }

  setInterval(updatePlots, PLOT_PERIOD_MS);
  setInterval(updateReadout, READOUT_PERIOD_MS);
  setInterval(() => {
    window.stateHz = stateCount; window.drawHz = drawCount; stateCount = 0; drawCount = 0;
    if (window.stateHz > 10) {
      view.robot.adaptResolution(window.drawHz, Math.min(60, view.robot.maxHz, window.stateHz));
    }
    send({ type: "page_stats", state_hz: window.stateHz, draw_hz: window.drawHz });
  }, 1000);

  connect();
  requestAnimationFrame(frame);
}
