// A cap on the frames drawn per second, counted in time: each call gets the animation frame's
// timestamp and earns maxHz frames per second of it. Counting animation frames instead (a
// display of 60 Hz assumed) draws too few wherever the browser calls back less often: a
// software renderer's slow frames make it call back at 40-45 Hz, and a 40 Hz cap counted in
// 60 Hz frames then drew 2/3 of them, 27-30 frames per second.

const MAX_BUDGET = 2;  // frames owed at most: a pause earns no burst beyond the next frame
const EARLY = 0.02;    // timestamps jitter: a frame 2 % early is not put off to the next one

export class FrameCap {
  constructor(maxHz) {
    this.maxHz = maxHz;
    this.budget = 1;
    this.last = null;
  }

  // Earn the time since the last call (now: ms, an animation frame's timestamp).
  tick(now) {
    if (this.last != null && Number.isFinite(this.maxHz)) {
      const earned = (Math.max(0, now - this.last) / 1000) * this.maxHz;
      this.budget = Math.min(MAX_BUDGET, this.budget + earned);
    }
    this.last = now;
  }

  // Whether a frame may be drawn now; if so, it is paid for.
  take() {
    if (!Number.isFinite(this.maxHz)) return true;
    if (this.budget < 1 - EARLY) return false;
    this.budget -= 1;
    return true;
  }
}
