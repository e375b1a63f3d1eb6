// Replay of recorded run directories (bimanual view): one clock drives one or two runs side
// by side, with one camera; the plots show the whole runs with a cursor at the current time;
// the table shows the joint values of the tick on screen.
import { addViewport, wireToggles } from "./views.js";
import { Plots, plotSpecs, RUN_COLORS } from "./plots.js";
import { installShortcuts } from "./keys.js";
import { lossCause, endEvent } from "./causes.js";

const $ = (id) => document.getElementById(id);
const BALL_STATES = ["held", "dropped", "damaged"];   // bimanual.ball.BALL_STATES
const JOINTS = ["shoulder pitch", "shoulder roll", "shoulder yaw", "elbow", "wrist prosup", "wrist pitch", "wrist yaw"];
const DEG = 180 / Math.PI;
// The viewer's token (bound beyond loopback), forwarded from the page's own address.
const TOKEN = new URLSearchParams(location.search).get("token");
const AUTH = TOKEN ? `?token=${encodeURIComponent(TOKEN)}` : "";

// One run: its metadata and its columns (Float64Array views of the series).
async function loadRun(meta, index) {
  const buffer = await (await fetch(`/api/runs/${index}/series${AUTH}`)).arrayBuffer();
  const all = new Float64Array(buffer);
  const cols = {};
  meta.columns.forEach((name, k) => { cols[name] = all.subarray(k * meta.rows, (k + 1) * meta.rows); });
  return { meta, cols, end: endEvent(meta.events, meta.outcome) };
}

// The index of the last kept row at or before time t (the rows are in time order).
function rowAt(run, t) {
  const ts = run.cols.t;
  let lo = 0, hi = ts.length - 1;
  if (t <= ts[0]) return 0;
  if (t >= ts[hi]) return hi;
  while (hi - lo > 1) {
    const mid = (lo + hi) >> 1;
    if (ts[mid] <= t + 1e-9) lo = mid; else hi = mid;
  }
  return lo;
}

const pick = (run, names, k) => names.map((n) => run.cols[n][k]);
const seq = (prefix, n) => Array.from({ length: n }, (_, i) => `${prefix}_${i}`);
const xyz = (prefix) => ["x", "y", "z"].map((a) => `${prefix}_${a}`);

// ref, gain: with a reference run (its row kRef), the follower (joints and hand) is drawn at
// the reference's plus gain times this run's deviation from it: q = q_ref + gain (q - q_ref).
function poseOf(run, k, ref = null, kRef = 0, gain = 1) {
  const magnified = (names) => {
    const own = pick(run, names, k);
    if (!ref || gain === 1) return own;
    const base = pick(ref, names, kRef);
    return own.map((v, i) => base[i] + gain * (v - base[i]));
  };
  return {
    q_left: pick(run, seq("q_l", 7), k),
    q_right: magnified(seq("q_f", 7)),
    hand_left: pick(run, xyz("hand_l"), k),
    hand_right: magnified(xyz("hand_f")),
    force_n: pick(run, xyz("force"), k),
    compression_m: run.cols.compression[k],
    ball_radius_m: run.meta.ball_radius_m,
    ball_state: BALL_STATES[run.cols.ball_state[k]] || "held",
  };
}

export async function startReplay(info) {
  $("mode-title").textContent = "replay";
  $("conn").hidden = true;
  $("role").hidden = true;
  const metas = await (await fetch(`/api/runs${AUTH}`)).json();
  const runs = await Promise.all(metas.map(loadRun));
  window.replayRuns = runs;

  const options = metas.map((m, i) => `<option value="${i}">${m.label} · ${m.controller} · ${m.outcome}</option>`).join("");
  $("run-a").innerHTML = options;
  $("run-b").innerHTML = `<option value="-1">—</option>` + options;
  $("run-a").value = "0";
  $("run-b").value = runs.length > 1 ? "1" : "-1";

  const views = [addViewport(info, ""), addViewport(info, "")];
  let shown = [];                  // [{ run, view }] for the selected runs
  let plots = null;
  let t = 0, playing = false, speed = 1, lastFrame = null, gain = 1;
  const duration = () => Math.max(...shown.map((s) => s.run.meta.duration_s), 0);

  // The two views share one camera: moving either moves the other.
  let syncing = false;
  views.forEach((v, i) => v.robot.controls.addEventListener("change", () => {
    if (syncing) return;
    syncing = true;
    views[1 - i].robot.followCamera(v.robot);
    syncing = false;
  }));
  wireToggles(() => shown.map((s) => s.view.robot));

  function select() {
    const a = Number($("run-a").value), b = Number($("run-b").value);
    shown = [{ run: runs[a], view: views[0] }];
    if (b >= 0) shown.push({ run: runs[b], view: views[1] });
    views[1].box.hidden = b < 0;
    shown.forEach(({ run, view }, i) => {
      const m = run.meta;
      const swatch = `<span class="swatch run-${i}"></span>`;
      const magnified = i > 0 && gain !== 1
        ? `<br><span class="warn">follower's deviation from ${shown[0].run.meta.label} ×${gain}</span>` : "";
      view.label.innerHTML = `${swatch}<b style="color:${RUN_COLORS[i]}">${m.label}</b> · ${m.controller} · ${m.kind} · ${m.outcome} · ${m.duration_s.toFixed(2)} s${magnified}`;
      view.robot.resize();
    });
    $("j-head-a").textContent = shown[0].run.meta.label;
    $("j-head-b").textContent = shown[1] ? shown[1].run.meta.label : "";
    $("show-frames").onchange();   // the overlays' toggles hold for a newly shown view too
    buildPlots();
    buildTable();
    $("timeline").max = String(duration());
    seek(Math.min(t, duration()));
  }

  function buildPlots() {
    if (plots) plots.destroy();
    plots = new Plots($("plots"), (s) => seek(s), plotSpecs(shown.map((s) => s.run.meta.label), shown[0].run.meta.gain_units));
    window.replayPlots = plots;
    const first = shown[0].run.cols;
    // Runs of different lengths or strides share the first run's time axis in a plot: each
    // other run is sampled at the first's times.
    const onFirst = (run, name) => Array.from(first.t, (ti) => run.cols[name][rowAt(run, ti)]);
    plots.setData({
      err: [first.t, ...shown.map(({ run }) => onFirst(run, "distance_error").map((v) => v * 1e3))],
      force: [first.t, ...shown.map(({ run }) => onFirst(run, "contact_force"))],
      kp: [first.t, ...seq("kp", 7).map((n) => first[n])],
      kd: [first.t, ...seq("kd", 7).map((n) => first[n])],
    });
  }

  function buildTable() {
    const two = shown.length > 1;
    const row = (label, id) => `<tr><th>${label}</th><td id="ja-${id}"></td><td id="jb-${id}"></td></tr>`;
    let html = row("time [s]", "t") + row("tick", "tick") + row("ball", "ball") +
      row("compression [mm]", "comp") + row("contact force [N]", "force") + row("distance error [mm]", "err");
    for (const [arm, key] of [["leader (left)", "l"], ["follower (right)", "f"]]) {
      html += `<tr class="group"><th colspan="3">${arm}</th></tr>`;
      JOINTS.forEach((j, i) => { html += row(j, `${key}-${i}`); });
    }
    $("joint-rows").innerHTML = html;
    document.querySelectorAll("#joints td[id^=jb-]").forEach((td) => { td.hidden = !two; });
  }

  function showTable(side, run, k) {
    const put = (id, text) => { $(`j${side}-${id}`).textContent = text; };
    const c = run.cols;
    put("t", c.t[k].toFixed(3));
    put("tick", String(c.row[k]));
    put("ball", BALL_STATES[c.ball_state[k]] || "?");
    put("comp", (c.compression[k] * 1e3).toFixed(3));
    put("force", c.contact_force[k].toFixed(3));
    put("err", (c.distance_error[k] * 1e3).toFixed(4));
    for (let i = 0; i < 7; i++) {
      put(`l-${i}`, (c[`q_l_${i}`][k] * DEG).toFixed(4));
      put(`f-${i}`, (c[`q_f_${i}`][k] * DEG).toFixed(4));
    }
  }

  function show() {
    const causes = [];
    const ref = shown[0].run;
    shown.forEach(({ run, view }, i) => {
      const k = rowAt(run, t);
      const pose = i > 0 ? poseOf(run, k, ref, rowAt(ref, t), gain) : poseOf(run, k);
      view.robot.update(pose, run.meta.robot_version);
      showTable(i === 0 ? "a" : "b", run, k);
      if (run.end && t >= run.end.t) {
        const limits = { damage_m: run.meta.ball_damage_compression_m, tilt_deg: run.meta.ball_max_palm_tilt_deg };
        const cause = lossCause(run.end, limits, leaderSpeed(run, k));
        if (cause) causes.push(`${run.meta.label}: ${cause}`);
      }
    });
    $("banner").hidden = !causes.length;
    $("banner").textContent = causes.join(" ");
    plots.setCursor(t);
    if (document.activeElement !== $("timeline")) $("timeline").value = String(t);
    if (document.activeElement !== $("seek-t")) $("seek-t").value = t.toFixed(3);
  }

  // The leader hand's speed [m/s] over the last 0.1 s before row k.
  function leaderSpeed(run, k) {
    const c = run.cols;
    let j = k;
    while (j > 0 && c.t[k] - c.t[j] < 0.1) j--;
    const dt = c.t[k] - c.t[j];
    if (!(dt > 0)) return null;
    const d = ["x", "y", "z"].map((a) => c[`hand_l_${a}`][k] - c[`hand_l_${a}`][j]);
    return Math.hypot(...d) / dt;
  }

  function seek(s) {
    t = Math.max(0, Math.min(duration(), Number(s) || 0));
    show();
  }
  window.replaySeek = seek;
  window.replayTime = () => t;   // the clock [s of the run], read by a frame (tests)
  // For the tests: each shown run's meshes' hands, and each view's camera (eye, target).
  window.replayHands = () => shown.map(({ view }) => ({
    left: view.robot.handPosition("left"), right: view.robot.handPosition("right"),
  }));
  window.replayCameras = () => views.map(({ robot }) => [
    ...robot.camera.position.toArray(), ...robot.controls.target.toArray(),
  ]);

  function setPlaying(on) {
    playing = on;
    if (on && t >= duration()) t = 0;
    lastFrame = null;
    $("btn-play").textContent = playing ? "Pause" : "Play";
    $("btn-play").classList.toggle("active", playing);
  }

  $("btn-play").onclick = () => setPlaying(!playing);
  $("speed").onchange = (e) => { speed = Number(e.target.value); };
  $("timeline").oninput = (e) => seek(e.target.value);
  $("seek-t").onchange = (e) => seek(e.target.value);
  $("run-a").onchange = select;
  $("run-b").onchange = select;
  $("magnify").onchange = (e) => { gain = Number(e.target.value); select(); };
  $("btn-play").addEventListener("click", (e) => e.currentTarget.blur());
  const step = (ds) => () => { setPlaying(false); seek(t + ds); };
  installShortcuts([
    ["space", "play / pause", [" "], () => setPlaying(!playing)],
    ["Home", "back to t = 0", ["Home"], () => seek(0)],
    ["← →", "0.1 s back / on", [], null],
    ["?", "this help", [], null],
    ["Esc", "close the help", [], null],
  ]);
  window.addEventListener("keydown", (e) => {
    if (e.target.tagName === "INPUT" || e.target.tagName === "SELECT") return;
    if (e.key === "ArrowLeft") step(-0.1)();
    if (e.key === "ArrowRight") step(0.1)();
  });
  window.replayMagnify = (g) => { $("magnify").value = String(g); $("magnify").onchange({ target: $("magnify") }); };

  let drawCount = 0;
  window.drawHz = 0;
  setInterval(() => { window.drawHz = drawCount; drawCount = 0; }, 1000);

  function frame(now) {
    if (playing) {
      if (lastFrame != null) t += ((now - lastFrame) / 1000) * speed;
      lastFrame = now;
      if (t >= duration()) { t = duration(); setPlaying(false); }
      show();
    }
    for (const { view } of shown) if (view.robot.render(now)) drawCount++;
    requestAnimationFrame(frame);
  }

  select();
  window.replayReady = true;
  requestAnimationFrame(frame);
}
