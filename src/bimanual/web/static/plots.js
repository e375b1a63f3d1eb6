// The signals' plots (uPlot, vendored): distance error, contact force and the follower's gains,
// with time axes in seconds and autoscaled value axes with units. A cursor line marks the
// current time in replay; clicking a plot seeks there.
/* global uPlot */

const JOINT_COLORS = ["#4ea1ff", "#ff9a3c", "#3ecf7a", "#e86bd8", "#f2d94e", "#8a96a3", "#5ee0e0"];
const JOINTS = ["sh. pitch", "sh. roll", "sh. yaw", "elbow", "wr. prosup", "wr. pitch", "wr. yaw"];

export const RUN_COLORS = ["#ff9a3c", "#4ea1ff"];

// A unit as the registry spells it ("N m/rad", "1/s^2") as the page writes it ("N·m/rad",
// "1/s²").
export function unitText(unit) {
  return unit.replace(/ /g, "·").replace(/\^2/g, "²").replace(/\^3/g, "³");
}

// The four plots, each with its title (and unit), its series (label, color) after time and
// its legend ([text, color], drawn under the title; none for a single unnamed series).
// runs: the labels of the runs drawn (one series per run in the error and force plots); the
// gains are of the first run. units: the gains' units [Kp, Kd], the controller's own
// (ControllerSpec.gain_units, sent by the server); null when the controller is not known,
// then the titles say so rather than name a unit that may be wrong.
export function plotSpecs(runs = [""], units = null) {
  const per = (name) => runs.map((r, k) => [`${name} ${r}`.trim(), RUN_COLORS[k % 2]]);
  const runLegend = runs.length > 1 || runs[0] ? runs.map((r, k) => [r, RUN_COLORS[k % 2]]) : [];
  const jointLegend = JOINTS.map((j, i) => [j, JOINT_COLORS[i]]);
  const gains = runs.length > 1 ? ` — ${runs[0]}` : "";
  const unit = (k) => (units ? `[${unitText(units[k])}]` : "[unit unknown]");
  return [
    { id: "err", title: "distance error d [mm]", series: per("d"), legend: runLegend },
    { id: "force", title: "contact force |f| [N]", series: per("|f|"), legend: runLegend },
    { id: "kp", title: `follower Kp ${unit(0)}${gains}`, series: JOINTS.map((j, i) => [`Kp ${j}`, JOINT_COLORS[i]]), legend: jointLegend },
    { id: "kd", title: `follower Kd ${unit(1)}${gains}`, series: JOINTS.map((j, i) => [`Kd ${j}`, JOINT_COLORS[i]]), legend: jointLegend },
  ];
}

// The legend under a plot's title: a coloured line and the text per entry.
function legendOf(entries) {
  const box = document.createElement("div");
  box.className = "legend";
  for (const [text, color] of entries) {
    const item = document.createElement("span");
    item.style.setProperty("--c", color);
    item.textContent = text;
    box.appendChild(item);
  }
  return box;
}

function axisStyle() {
  const grid = { stroke: "#222a32", width: 1 };
  // Tick labels in at most 6 significant digits, never "-0".
  const values = (u, splits) => splits.map((v) => (v == null ? "" : String(+v.toPrecision(6) || 0)));
  return { stroke: "#8a96a3", grid, ticks: { stroke: "#2a323b", width: 1 }, font: "11px system-ui", values };
}

export class Plots {
  // container: the element holding one box per plot; onSeek(t): called on a click (or null);
  // specs: plotSpecs(...).
  constructor(container, onSeek, specs = plotSpecs()) {
    this.container = container;
    container.replaceChildren();
    this.charts = [];
    this.titles = {};
    this.cursorT = null;
    for (const spec of specs) {
      const box = document.createElement("div");
      box.className = "plot";
      box.dataset.plot = spec.id;
      const title = document.createElement("div");
      title.className = "plot-title";
      title.textContent = spec.title;
      box.appendChild(title);
      this.titles[spec.id] = title;
      if (spec.legend && spec.legend.length) box.appendChild(legendOf(spec.legend));
      const area = document.createElement("div");
      area.className = "plot-area";
      box.appendChild(area);
      container.appendChild(box);
      const opts = {
        width: 300,
        height: 150,
        legend: { show: false },
        cursor: { drag: { x: false, y: false } },
        scales: { x: { time: false } },
        axes: [
          { ...axisStyle(), label: "t [s]", labelSize: 14, size: 30 },
          { ...axisStyle(), size: 50 },
        ],
        series: [{}, ...spec.series.map(([label, stroke]) => ({ label, stroke, width: 1.5, points: { show: false } }))],
        hooks: { draw: [(u) => this._drawCursor(u)] },
      };
      const empty = [[], ...spec.series.map(() => [])];
      const chart = new uPlot(opts, empty, area);
      if (onSeek) {
        chart.over.addEventListener("click", (e) => {
          const t = chart.posToVal(e.offsetX, "x");
          if (Number.isFinite(t)) onSeek(t);
        });
      }
      this.charts.push({ spec, chart, area });
    }
    this.observer = new ResizeObserver(() => this.resize());
    this.observer.observe(container);
    this.resize();
  }

  destroy() {
    this.observer.disconnect();
    for (const { chart } of this.charts) chart.destroy();
    this.container.replaceChildren();
  }

  resize() {
    for (const { chart, area } of this.charts) {
      const w = Math.max(120, area.clientWidth), h = Math.max(60, area.clientHeight);
      chart.setSize({ width: w, height: h });
    }
  }

  // The plots' titles from specs (plotSpecs(...) again, e.g. for another controller's units).
  retitle(specs) {
    for (const spec of specs) if (this.titles[spec.id]) this.titles[spec.id].textContent = spec.title;
  }

  // data[id] = [t[], series1[], ...] in the plots' units.
  setData(data) {
    for (const { spec, chart } of this.charts) {
      if (data[spec.id]) chart.setData(data[spec.id]);
    }
  }

  setCursor(t) {
    this.cursorT = t;
    for (const { chart } of this.charts) chart.redraw(false, false);
  }

  _drawCursor(u) {
    if (this.cursorT == null) return;
    const x = u.valToPos(this.cursorT, "x", true);
    if (!Number.isFinite(x)) return;
    const ctx = u.ctx;
    ctx.save();
    ctx.strokeStyle = "#e6e9ec";
    ctx.lineWidth = 1.5;
    ctx.beginPath();
    ctx.moveTo(x, u.bbox.top);
    ctx.lineTo(x, u.bbox.top + u.bbox.height);
    ctx.stroke();
    ctx.restore();
  }

  // True when the plot has at least two distinct finite values (a trace that is not flat).
  hasTrace(id) {
    const item = this.charts.find((c) => c.spec.id === id);
    if (!item || !item.chart.data[1]) return false;
    const ys = Array.from(item.chart.data[1]).filter(Number.isFinite);
    return ys.length > 2 && Math.max(...ys) - Math.min(...ys) > 0;
  }
}
