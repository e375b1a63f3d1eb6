// A small perspective renderer for the two arms and the ball, on a 2-D canvas.
// Points are in iCub's root frame: x backward, y to the robot's right, z up (metres).
"use strict";

class View3D {
  constructor(canvas) {
    this.canvas = canvas;
    this.ctx = canvas.getContext("2d");
    this.yaw = Math.PI * 0.82;   // camera in front of the robot, a little to its left
    this.pitch = 0.35;
    this.distance = 0.9;          // [m]
    this.target = [-0.22, 0.0, 0.12];
    this._dragging = null;
    canvas.addEventListener("pointerdown", (e) => {
      this._dragging = [e.clientX, e.clientY];
      canvas.setPointerCapture(e.pointerId);
    });
    canvas.addEventListener("pointermove", (e) => {
      if (!this._dragging) return;
      const [x0, y0] = this._dragging;
      this.yaw -= (e.clientX - x0) * 0.008;
      this.pitch = Math.max(-1.4, Math.min(1.4, this.pitch + (e.clientY - y0) * 0.008));
      this._dragging = [e.clientX, e.clientY];
    });
    canvas.addEventListener("pointerup", () => { this._dragging = null; });
    canvas.addEventListener("wheel", (e) => {
      e.preventDefault();
      this.distance = Math.max(0.3, Math.min(3.0, this.distance * Math.exp(e.deltaY * 0.001)));
    }, { passive: false });
  }

  _basis() {
    const cp = Math.cos(this.pitch);
    const eye = [
      this.target[0] + this.distance * cp * Math.cos(this.yaw),
      this.target[1] + this.distance * cp * Math.sin(this.yaw),
      this.target[2] + this.distance * Math.sin(this.pitch),
    ];
    const f = norm(sub(this.target, eye));
    const r = norm(cross(f, [0, 0, 1]));
    const u = cross(r, f);
    return { eye, f, r, u };
  }

  // Project a root-frame point to canvas pixels; returns [x, y, depth] (depth <= 0: behind).
  project(p, basis) {
    const d = sub(p, basis.eye);
    const zc = dot(d, basis.f);
    const focal = this.canvas.height * 1.4;
    return [
      this.canvas.width / 2 + (focal * dot(d, basis.r)) / zc,
      this.canvas.height / 2 - (focal * dot(d, basis.u)) / zc,
      zc,
    ];
  }

  draw(state) {
    const ctx = this.ctx, W = this.canvas.width, H = this.canvas.height;
    ctx.fillStyle = "#0c1014";
    ctx.fillRect(0, 0, W, H);
    const b = this._basis();
    this._grid(b);
    this._axes(b);
    if (!state || !state.frames_left) return;
    this._arm(state.frames_left, "#4ea1ff", b);
    this._arm(state.frames_right, "#ff9a3c", b);
    this._ball(state, b);
  }

  _line(a, c, color, width, b) {
    const p = this.project(a, b), q = this.project(c, b);
    if (p[2] <= 0 || q[2] <= 0) return;
    const ctx = this.ctx;
    ctx.strokeStyle = color;
    ctx.lineWidth = width;
    ctx.beginPath();
    ctx.moveTo(p[0], p[1]);
    ctx.lineTo(q[0], q[1]);
    ctx.stroke();
  }

  _grid(b) {
    for (let i = -6; i <= 6; i++) {
      const s = i * 0.05;
      this._line([-0.6, s, 0], [0.1, s, 0], "#1d252d", 1, b);
    }
    for (let i = -12; i <= 2; i++) {
      const s = i * 0.05;
      this._line([s, -0.3, 0], [s, 0.3, 0], "#1d252d", 1, b);
    }
  }

  _axes(b) {
    const o = [0, 0, 0], L = 0.08;
    this._line(o, [L, 0, 0], "#c0504d", 2, b);
    this._line(o, [0, L, 0], "#4caf50", 2, b);
    this._line(o, [0, 0, L], "#5b8def", 2, b);
  }

  _arm(frames, color, b) {
    const ctx = this.ctx;
    for (let i = 0; i + 1 < frames.length; i++) this._line(frames[i], frames[i + 1], color, 5, b);
    frames.forEach((f, i) => {
      const p = this.project(f, b);
      if (p[2] <= 0) return;
      ctx.fillStyle = i === frames.length - 1 ? "#ffffff" : color;
      ctx.beginPath();
      ctx.arc(p[0], p[1], i === frames.length - 1 ? 6 : 3.5, 0, 2 * Math.PI);
      ctx.fill();
    });
  }

  _ball(state, b) {
    const c = this.project(state.ball_center, b);
    if (c[2] <= 0) return;
    const focal = this.canvas.height * 1.4;
    const radius = (focal * state.ball_radius_m) / c[2];
    const colors = { held: "#3ecf7a", dropped: "#8a96a3", damaged: "#ff5d5d" };
    const ctx = this.ctx;
    ctx.globalAlpha = 0.55;
    ctx.fillStyle = colors[state.ball_state] || "#3ecf7a";
    ctx.beginPath();
    ctx.arc(c[0], c[1], radius, 0, 2 * Math.PI);
    ctx.fill();
    ctx.globalAlpha = 1;
    ctx.strokeStyle = "#dfe";
    ctx.lineWidth = 1;
    ctx.stroke();
  }
}

function sub(a, b) { return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]; }
function dot(a, b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
function cross(a, b) {
  return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
}
function norm(a) { const n = Math.hypot(a[0], a[1], a[2]) || 1; return [a[0] / n, a[1] / n, a[2] / n]; }
