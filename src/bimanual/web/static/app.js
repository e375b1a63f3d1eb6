// The teleoperation page: the operator's device (pad + depth slider + keys), the controls,
// and the live view. Protocol: see docs/teleop.md.
"use strict";

const $ = (id) => document.getElementById(id);
const token = new URLSearchParams(location.search).get("token");
const view = new View3D($("scene"));
const SEND_PERIOD_MS = 10;     // device messages at 100 Hz, well inside the 100 ms watchdog
const CHART_SECONDS = 10;

let ws = null, canControl = false, state = null, lastDropped = null;
let device = [0, 0, 0];          // device position [m], device frame (x depth, y, z)
let seq = Date.now() * 1000;     // increasing across page reloads
let stateCount = 0, drawCount = 0, stateHz = 0, drawHz = 0;
const history = [];              // [t, distance_error_m, contact_force_n]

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
    document.querySelectorAll("button, select").forEach((el) => { el.disabled = !canControl; });
  } else if (msg.type === "state") {
    state = msg;
    stateCount++;
    history.push([msg.t, msg.distance_error_m, msg.contact_force_n]);
    while (history.length && history[0][0] < msg.t - CHART_SECONDS) history.shift();
    if (history.length > 1 && msg.t < history[history.length - 2][0]) history.length = 0;
  } else if (msg.type === "dropped" || msg.type === "control_failed") {
    lastDropped = msg.detail || msg.error;
  }
}

function send(obj) {
  if (ws && ws.readyState === WebSocket.OPEN) ws.send(JSON.stringify(obj));
}

function control(action, arg) { send({ type: "control", action, arg }); }

function setBadge(id, text, on) {
  const el = $(id);
  el.textContent = text;
  el.className = "badge " + (on ? "on" : "off");
}

// --- the device ---------------------------------------------------------------------------
const pad = $("pad"), depth = $("depth");
const half = () => (state && state.workspace_half_m) || 0.05;

function padToDevice(ev) {
  const r = pad.getBoundingClientRect();
  const u = Math.max(-1, Math.min(1, ((ev.clientX - r.left) / r.width) * 2 - 1));
  const v = Math.max(-1, Math.min(1, 1 - ((ev.clientY - r.top) / r.height) * 2));
  device[1] = u * half() * 0.98;
  device[2] = v * half() * 0.98;
  sendDevice();
}
let padDown = false;
pad.addEventListener("pointerdown", (e) => { padDown = true; pad.setPointerCapture(e.pointerId); padToDevice(e); });
pad.addEventListener("pointermove", (e) => { if (padDown) padToDevice(e); });
pad.addEventListener("pointerup", () => { padDown = false; });
depth.addEventListener("input", () => { device[0] = Number(depth.value) * half() * 0.98; sendDevice(); });
window.addEventListener("keydown", (e) => {
  const step = half() * 0.04, h = half() * 0.98;
  const moves = { ArrowLeft: [1, -step], ArrowRight: [1, step], ArrowUp: [2, step],
                  ArrowDown: [2, -step], w: [0, step], s: [0, -step] };
  if (e.key === "c") { device = [0, 0, 0]; depth.value = 0; sendDevice(); return; }
  const m = moves[e.key];
  if (!m || e.target.tagName === "SELECT") return;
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

function drawPad() {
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
  ctx.fillStyle = "#4ea1ff";
  ctx.beginPath(); ctx.arc(px, py, 9, 0, 2 * Math.PI); ctx.fill();
  if (state && state.rendered_force_device_n) {
    // The force a haptic device would push the hand with, 10 px per newton.
    const f = state.rendered_force_device_n;
    ctx.strokeStyle = "#ff5d5d"; ctx.lineWidth = 3;
    ctx.beginPath(); ctx.moveTo(px, py); ctx.lineTo(px + f[1] * 10, py - f[2] * 10); ctx.stroke();
  }
  ctx.fillStyle = "#8a96a3"; ctx.font = "11px sans-serif";
  ctx.fillText(`y ±${(h * 100).toFixed(0)} cm →`, 6, H - 6);
  ctx.fillText("z ↑", 6, 14);
}

// --- the chart ----------------------------------------------------------------------------
function drawChart() {
  const c = $("chart"), ctx = c.getContext("2d"), W = c.width, H = c.height;
  ctx.fillStyle = "#0c1014"; ctx.fillRect(0, 0, W, H);
  if (history.length < 2) return;
  const t1 = history[history.length - 1][0], t0 = t1 - CHART_SECONDS;
  const series = [[1, "#ff9a3c", "distance error [mm]", 1e3], [2, "#3ecf7a", "contact force [N]", 1]];
  series.forEach(([k, color, label, scale], idx) => {
    const vals = history.map((r) => r[k] * scale);
    const lim = Math.max(1e-9, ...vals.map(Math.abs));
    ctx.strokeStyle = color; ctx.lineWidth = 1.5; ctx.beginPath();
    history.forEach((r, i) => {
      const x = ((r[0] - t0) / CHART_SECONDS) * W, y = H / 2 - (r[k] * scale / lim) * (H / 2 - 8);
      if (i === 0) ctx.moveTo(x, y); else ctx.lineTo(x, y);
    });
    ctx.stroke();
    ctx.fillStyle = color; ctx.font = "11px sans-serif";
    ctx.fillText(`${label} (±${lim.toPrecision(3)})`, 8 + idx * 220, 14);
  });
}

// --- readouts -----------------------------------------------------------------------------
const fmt = (v, scale, digits, unit) => (v == null ? "—" : `${(v * scale).toFixed(digits)} ${unit}`);
const vec = (v) => (v ? v.map((x) => x.toFixed(2)).join(", ") : "—");

function updateReadout() {
  if (!state) return;
  const s = state, tm = s.timing || {};
  $("r-t").textContent = `${s.t.toFixed(3)} s · ${s.controller}${s.running ? "" : " · paused"}`;
  $("r-ball").textContent = s.ball_state;
  $("r-ball").className = s.ball_state === "held" ? "good" : "warn";
  $("r-outcome").textContent = s.outcome || "running";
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
  $("r-late").textContent = `median ${ms(tm.lateness_median_ms)} · p99 ${ms(tm.lateness_p99_ms)} · max ${ms(tm.lateness_max_ms)} ms`;
  const lat = (tm.receive_to_command_ms || {});
  $("r-lat").textContent = `median ${ms(lat.median)} · p99 ${ms(lat.p99)} ms`;
  $("r-rate").textContent = `${stateHz.toFixed(1)} state/s · ${drawHz.toFixed(1)} frames/s`;
  $("r-rec").textContent = s.recording ? "recording…" : (s.saved.length ? `saved ${s.saved[s.saved.length - 1]}` : "off");
  $("btn-start").classList.toggle("active", s.running);
  $("btn-record").classList.toggle("active", s.recording);
  $("btn-record").textContent = s.recording ? "Stop recording" : "Record";
  const sel = $("controller");
  if (sel.options.length !== s.controllers.length) {
    sel.innerHTML = s.controllers.map((c) => `<option>${c}</option>`).join("");
  }
  if (document.activeElement !== sel) sel.value = s.controller;
}

$("btn-start").onclick = () => control("start");
$("btn-pause").onclick = () => control("pause");
$("btn-reset").onclick = () => control("reset");
$("btn-record").onclick = () => control(state && state.recording ? "record_stop" : "record_start");
$("controller").onchange = (e) => control("controller", e.target.value);

function frame() {
  view.draw(state);
  drawPad();
  drawChart();
  updateReadout();
  drawCount++;
  requestAnimationFrame(frame);
}

setInterval(() => {
  stateHz = stateCount; drawHz = drawCount; stateCount = 0; drawCount = 0;
  send({ type: "page_stats", state_hz: stateHz, draw_hz: drawHz });
}, 1000);

connect();
requestAnimationFrame(frame);
