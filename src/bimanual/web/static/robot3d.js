// The 3-D view of the iCub: the official model's meshes posed from the joint values, the ball
// squashed by its compression, the hands' frames and the contact force on demand.
// Frames are iCub's root frame (x backward, y to the robot's right, z up, metres), which is
// also the three.js world here (camera.up is +z).
import * as THREE from "three";
import { GLTFLoader } from "three/addons/loaders/GLTFLoader.js";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";
import { mergeGeometries } from "three/addons/utils/BufferGeometryUtils.js";
import { FrameCap } from "./pacing.js";
import { LIGHTS, vertexLitMaterial } from "./shading.js";

const BALL_COLORS = { held: 0x3ecf7a, dropped: 0x8a96a3, damaged: 0xff5d5d };
const ARM_TINT = { left: 0x4ea1ff, right: 0xff9a3c };  // leader blue, follower orange
const FORCE_M_PER_N = 0.04;   // arrow length per newton of contact force
const HOME_TARGET = [-0.24, 0.0, 0.16];
const HOME_EYE = [-1.05, 0.62, 0.52];
// The camera frames a sphere of this radius [m] about the ball (the hands, the ball and the
// forearms), looking from HOME_EYE's direction: the whole robot left the hands and the ball
// at ~7 % of a 1920 px view's width.
const FRAME_RADIUS_M = 0.14;
const MIN_PIXEL_RATIO = 0.5;  // the adaptive resolution goes no lower than half
const SOFTWARE_MAX_HZ = 40;   // frames per second at most without a GPU (see constructor)

// URDF's fixed-axis roll, pitch, yaw is Rz(y) Ry(p) Rx(r): three's Euler order "ZYX".
function placeFromUrdf(object, xyz, rpy) {
  object.position.set(xyz[0], xyz[1], xyz[2]);
  object.quaternion.setFromEuler(new THREE.Euler(rpy[0], rpy[1], rpy[2], "ZYX"));
}

// Draw an overlay over the meshes (the hand sits inside its frame and its force's arrow).
function onTop(object) {
  object.renderOrder = 10;
  object.traverse((node) => {
    if (node.material) { node.material.depthTest = false; node.material.transparent = true; }
  });
}

export class Robot3D {
  // container: the element the canvas fills; scene: /api/page's scene (or null: sticks).
  constructor(container, scene, sceneError) {
    this.container = container;
    // No MSAA and diffuse shading at the vertices: in a software renderer (headless chromium,
    // SwiftShader) per-pixel PBR and 4x samples cost most of the frame; the robot reads as
    // well without.
    // An opaque canvas without stencil: the compositor blends and copies less.
    this.renderer = new THREE.WebGLRenderer({
      antialias: false, alpha: false, stencil: false, powerPreference: "high-performance",
    });
    // A CPU renderer (SwiftShader, llvmpipe: no GPU) shares the CPU with the simulation's
    // 1 kHz loop on the same machine: the page then draws at most SOFTWARE_MAX_HZ.
    const gl = this.renderer.getContext();
    const info = gl.getExtension("WEBGL_debug_renderer_info");
    const name = info ? String(gl.getParameter(info.UNMASKED_RENDERER_WEBGL)) : "";
    this.software = /swiftshader|llvmpipe|software/i.test(name);
    this.cap = new FrameCap(this.software ? SOFTWARE_MAX_HZ : Infinity);
    this.maxPixelRatio = Math.min(window.devicePixelRatio || 1, 2);
    this.pixelRatio = this.maxPixelRatio;
    this.renderer.setPixelRatio(this.pixelRatio);
    this.renderer.setClearColor(0x0c1014);
    container.appendChild(this.renderer.domElement);
    this.canvas = this.renderer.domElement;
    this.camera = new THREE.PerspectiveCamera(38, 1, 0.02, 20);
    this.camera.up.set(0, 0, 1);
    this.camera.position.set(...HOME_EYE);
    this.controls = new OrbitControls(this.camera, this.canvas);
    this.controls.target.set(...HOME_TARGET);
    this.controls.update();
    this.dirty = true;            // something changed since the last render
    this.controls.addEventListener("change", () => { this.dirty = true; });
    this.framing = null;          // the ball's centre the camera frames (once a pose came)
    this.userMoved = false;       // the user orbited or zoomed: the camera is theirs
    this.controls.addEventListener("start", () => { this.userMoved = true; });
    this.world = new THREE.Scene();
    // The lights of the ball and the overlays; the robot's material computes the same.
    const sky = new THREE.HemisphereLight(LIGHTS.sky, LIGHTS.ground, LIGHTS.hemisphere);
    sky.position.set(0, 0, 1);   // the sky above (three's default is +y)
    this.world.add(sky);
    const sun = new THREE.DirectionalLight(LIGHTS.sun, LIGHTS.sunIntensity);
    sun.position.set(...LIGHTS.sunFrom);
    this.world.add(sun);
    this.robotMaterial = vertexLitMaterial();
    const grid = new THREE.GridHelper(1.2, 24, 0x2a323b, 0x1d252d);
    grid.rotation.x = Math.PI / 2;  // three's grid lies in xz; ours is the xy plane
    grid.position.z = -0.12;        // about the robot's waist, below the lap belt
    this.world.add(grid);
    this.world.add(new THREE.AxesHelper(0.08));
    this.links = {};                // link name -> Object3D (the link's frame)
    this.visuals = {};              // link name -> its visuals' holders
    this.joints = {};               // joint name -> { pivot, axis }
    this.scene = scene;
    this.sceneError = sceneError;
    this.meshesLoaded = 0;
    this.meshesTotal = 0;
    this.meshesFailed = 0;
    this.showFrames = false;
    this.showForce = false;
    this._buildBall();
    this._buildOverlays();
    this.sticks = null;
    if (scene) this._buildRobot(scene); else this._buildSticks();
    new ResizeObserver(() => this.resize()).observe(container);
    this.resize();
  }

  // True when the meshes are the robot's shape (the model matches the scenario's arm).
  usesMeshes(robotVersion) {
    return !!this.scene && (!robotVersion || robotVersion === this.scene.hardware_version);
  }

  _buildRobot(scene) {
    const root = new THREE.Group();
    this.links[scene.root] = root;
    this.world.add(root);
    for (const j of scene.joints) {
      const origin = new THREE.Group();
      placeFromUrdf(origin, j.xyz, j.rpy);
      this.links[j.parent].add(origin);
      const pivot = new THREE.Group();   // turned by the joint's value about its axis
      origin.add(pivot);
      this.links[j.child] = pivot;
      if (j.type === "revolute" || j.type === "continuous") {
        this.joints[j.name] = { pivot, axis: new THREE.Vector3(...j.axis).normalize() };
      }
    }
    const armOf = {};
    for (const [side, names] of Object.entries(scene.arms)) {
      for (const n of names) armOf[n] = side;
    }
    const loader = new GLTFLoader();
    for (const [link, visuals] of Object.entries(scene.visuals)) {
      const side = this._sideOfLink(scene, link, armOf);
      for (const v of visuals) {
        this.meshesTotal++;
        const holder = new THREE.Group();
        placeFromUrdf(holder, v.xyz, v.rpy);
        holder.scale.set(...v.scale);
        this.links[link].add(holder);
        (this.visuals[link] ||= []).push(holder);
        loader.load(v.url, (gltf) => {
          holder.add(this._merged(gltf, side ? ARM_TINT[side] : null));
          this.meshesLoaded++;
          this.dirty = true;
        }, undefined, () => { this.meshesFailed++; });
      }
    }
    this.handFrames = {};
    for (const [side, link] of Object.entries(scene.hands)) {
      const axes = new THREE.AxesHelper(0.06);
      axes.visible = false;
      onTop(axes);
      this.links[link].add(axes);
      this.handFrames[side] = axes;
    }
  }

  // The arm a link belongs to: the side of the joint that moves it, or of an ancestor's.
  _sideOfLink(scene, link, armOf) {
    const parentJoint = {};
    for (const j of scene.joints) parentJoint[j.child] = j;
    for (let l = link; parentJoint[l]; l = parentJoint[l].parent) {
      const side = armOf[parentJoint[l].name];
      if (side) return side;
    }
    return null;
  }

  // One mesh per glTF file: its parts merged into one geometry coloured per vertex (tinted for
  // an arm), under the robot's vertex-lit material (shading.js): in a software renderer
  // (headless chromium's SwiftShader) per-pixel shading costs a good part of a frame.
  _merged(gltf, tintColor) {
    const tint = tintColor == null ? null : new THREE.Color(tintColor);
    const parts = [];
    gltf.scene.updateMatrixWorld(true);
    gltf.scene.traverse((node) => {
      if (!node.isMesh) return;
      const g = node.geometry.clone();
      if (!g.index) g.setIndex([...Array(g.attributes.position.count).keys()]);
      g.applyMatrix4(node.matrixWorld);
      for (const name of Object.keys(g.attributes)) {
        if (name !== "position" && name !== "normal") g.deleteAttribute(name);
      }
      if (!g.attributes.normal) g.computeVertexNormals();
      const color = node.material.color ? node.material.color.clone() : new THREE.Color(0xb0b8c0);
      if (tint) color.lerp(tint, 0.45);
      const n = g.attributes.position.count, rgb = new Float32Array(n * 3);
      for (let i = 0; i < n; i++) rgb.set([color.r, color.g, color.b], i * 3);
      g.setAttribute("color", new THREE.BufferAttribute(rgb, 3));
      parts.push(g);
    });
    const merged = mergeGeometries(parts, false);
    parts.forEach((g) => g.dispose());
    return new THREE.Mesh(merged, this.robotMaterial);
  }

  _buildSticks() {
    const make = (color) => {
      const line = new THREE.Line(new THREE.BufferGeometry(),
                                  new THREE.LineBasicMaterial({ color, linewidth: 3 }));
      line.geometry.setAttribute("position", new THREE.Float32BufferAttribute(new Float32Array(24), 3));
      this.world.add(line);
      return line;
    };
    this.sticks = { left: make(ARM_TINT.left), right: make(ARM_TINT.right) };
    this.handFrames = {};
    for (const side of ["left", "right"]) {
      const axes = new THREE.AxesHelper(0.06);
      axes.visible = false;
      onTop(axes);
      this.world.add(axes);
      this.handFrames[side] = axes;
    }
  }

  _buildBall() {
    const material = new THREE.MeshLambertMaterial({
      color: BALL_COLORS.held, transparent: true, opacity: 0.6,
    });
    this.ball = new THREE.Mesh(new THREE.SphereGeometry(1, 24, 16), material);  // 720 triangles
    this.ball.visible = false;
    this.world.add(this.ball);
  }

  _buildOverlays() {
    this.arrow = new THREE.ArrowHelper(new THREE.Vector3(0, 1, 0), new THREE.Vector3(), 0.05, 0xff5d5d, 0.015, 0.01);
    this.arrow.visible = false;
    onTop(this.arrow);
    this.world.add(this.arrow);
  }

  resize() {
    const w = Math.max(1, this.container.clientWidth), h = Math.max(1, this.container.clientHeight);
    this.renderer.setSize(w, h, false);
    this.canvas.style.width = "100%";
    this.canvas.style.height = "100%";
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    if (this.framing && !this.userMoved) this._frame();
    this.dirty = true;
  }

  // Aim at the framed centre from HOME_EYE's direction, as far as the sphere of
  // FRAME_RADIUS_M about it needs to fit the narrower of the view's two angles.
  _frame() {
    const centre = new THREE.Vector3(...this.framing);
    const dir = new THREE.Vector3(...HOME_EYE).sub(new THREE.Vector3(...HOME_TARGET)).normalize();
    const half = THREE.MathUtils.degToRad(this.camera.fov) / 2;
    const narrow = Math.min(half, Math.atan(Math.tan(half) * this.camera.aspect));
    this.camera.position.copy(centre).addScaledVector(dir, FRAME_RADIUS_M / Math.sin(narrow));
    this.controls.target.copy(centre);
    this.controls.update();
    this.dirty = true;
  }

  // Keep the frame rate where the renderer is slow (no GPU: SwiftShader renders on the CPU):
  // below 80 % of the wanted rate, render fewer pixels (the canvas is scaled up); well above
  // it, more again, up to the screen's.
  adaptResolution(achievedHz, wantedHz) {
    let ratio = this.pixelRatio;
    if (achievedHz < 0.8 * wantedHz) ratio = Math.max(MIN_PIXEL_RATIO, ratio - 0.125);
    else if (achievedHz > 0.95 * wantedHz) ratio = Math.min(this.maxPixelRatio, ratio + 0.0625);
    if (ratio !== this.pixelRatio) {
      this.pixelRatio = ratio;
      this.renderer.setPixelRatio(ratio);
      this.resize();
    }
  }

  // Copy another view's camera (the replay's side-by-side views move together).
  followCamera(other) {
    this.camera.position.copy(other.camera.position);
    this.controls.target.copy(other.controls.target);
    this.camera.updateMatrixWorld();
    this.dirty = true;
  }

  resetCamera() {
    this.userMoved = false;
    if (this.framing) { this._frame(); return; }
    this.camera.position.set(...HOME_EYE);
    this.controls.target.set(...HOME_TARGET);
    this.controls.update();
    this.dirty = true;
  }

  // The page-pixel box [x0, y0, x1, y1] of world points [[x, y, z], ...] (for the tests).
  screenBoxOf(points) {
    this.camera.updateMatrixWorld();
    const r = this.canvas.getBoundingClientRect();
    const xs = [], ys = [];
    for (const q of points) {
      const p = new THREE.Vector3(...q).project(this.camera);
      xs.push(r.left + ((p.x + 1) / 2) * r.width);
      ys.push(r.top + ((1 - p.y) / 2) * r.height);
    }
    return [Math.min(...xs), Math.min(...ys), Math.max(...xs), Math.max(...ys)];
  }

  // Pose the robot and the ball. pose: { q_left, q_right (rad, 7 each), hand_left,
  // hand_right, force_n (3), compression_m, ball_radius_m, ball_state, frames_left/right }.
  update(pose, robotVersion) {
    if (!pose || (pose === this._lastPose && this._lastFlags === this._flags())) return;
    this._lastPose = pose;
    this._lastFlags = this._flags();
    this.dirty = true;
    const meshes = this.usesMeshes(robotVersion);
    if (this.scene) {
      for (const [side, key] of [["left", "q_left"], ["right", "q_right"]]) {
        const q = pose[key];
        if (!q) continue;
        this.scene.arms[side].forEach((name, i) => {
          const j = this.joints[name];
          if (j) j.pivot.quaternion.setFromAxisAngle(j.axis, q[i]);
        });
      }
      this.links[this.scene.root].visible = meshes;
    }
    if (this.sticks || !meshes) this._updateSticks(pose, !meshes);
    const hl = pose.hand_left, hr = pose.hand_right;
    if (hl && hr && pose.ball_radius_m) this._updateBall(pose, hl, hr);
    if (hl && hr && !this.framing) {   // the first pose: frame its ball
      this.framing = hl.map((v, i) => (v + hr[i]) / 2);
      if (!this.userMoved) this._frame();
    }
    this._updateArrow(pose, hr);
    for (const axes of Object.values(this.handFrames)) axes.visible = this.showFrames;
  }

  _updateSticks(pose, visible) {
    if (!this.sticks) this._buildSticks();
    for (const side of ["left", "right"]) {
      const frames = pose[`frames_${side}`];
      const line = this.sticks[side];
      line.visible = visible && !!frames;
      if (!frames) continue;
      const attr = line.geometry.getAttribute("position");
      frames.forEach((p, i) => attr.setXYZ(i, p[0], p[1], p[2]));
      attr.needsUpdate = true;
      line.geometry.computeBoundingSphere();
      if (!this.scene) this.handFrames[side].position.set(...frames[frames.length - 1]);
    }
  }

  _updateBall(pose, hl, hr) {
    const a = new THREE.Vector3(...hl), b = new THREE.Vector3(...hr);
    const line = b.clone().sub(a);
    const d = line.length();
    const r = pose.ball_radius_m;
    // Squashed along the hands' line to their distance 2r - delta, widened across it so that
    // the volume stays about the same (a foam ball bulges when squeezed).
    const along = Math.max(0.2, Math.min(1, d / (2 * r)));
    const across = 1 / Math.sqrt(along);
    this.ball.position.copy(a).add(b).multiplyScalar(0.5);
    this.ball.quaternion.setFromUnitVectors(new THREE.Vector3(1, 0, 0), line.normalize());
    this.ball.scale.set(r * along, r * across, r * across);
    this.ball.material.color.setHex(BALL_COLORS[pose.ball_state] || BALL_COLORS.held);
    this.ball.visible = true;
  }

  _updateArrow(pose, hr) {
    const f = pose.force_n;
    const n = f ? Math.hypot(f[0], f[1], f[2]) : 0;
    this.arrow.visible = this.showForce && !!hr && n > 1e-6;
    if (!this.arrow.visible) return;
    // The ball's force on the follower's hand, from that hand.
    this.arrow.position.set(...hr);
    this.arrow.setDirection(new THREE.Vector3(f[0] / n, f[1] / n, f[2] / n));
    const len = Math.max(0.01, n * FORCE_M_PER_N);
    this.arrow.setLength(len, Math.min(0.03, len * 0.3), Math.min(0.015, len * 0.2));
  }

  _flags() { return `${this.showFrames}${this.showForce}${this.meshesLoaded}`; }

  // Show or hide the hands' frames and the contact force's arrow (redrawn at once).
  setOverlays(frames, force) {
    this.showFrames = frames;
    this.showForce = force;
    for (const axes of Object.values(this.handFrames)) axes.visible = frames;
    if (this._lastPose) this._updateArrow(this._lastPose, this._lastPose.hand_right);
    this.dirty = true;
  }

  get maxHz() { return this.cap.maxHz; }
  set maxHz(hz) { this.cap.maxHz = hz; }

  // Render if anything changed (pose, camera, size, meshes), at most maxHz frames per second
  // (one call per animation frame, now: its timestamp [ms]); returns whether it did.
  render(now = performance.now()) {
    this.controls.update();
    this.cap.tick(now);
    if (!this.dirty || !this.cap.take()) return false;
    this.dirty = false;
    this.renderer.render(this.world, this.camera);
    return true;
  }

  // The page-pixel box [x0, y0, x1, y1] of a link's meshes on screen (for the render test).
  screenBox(link) {
    const holders = this.visuals[link];
    if (!holders) return null;
    this.world.updateMatrixWorld(true);
    const box = new THREE.Box3();
    holders.forEach((h) => box.expandByObject(h));
    const r = this.canvas.getBoundingClientRect();
    let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
    for (const i of [0, 1, 2, 3, 4, 5, 6, 7]) {
      const p = new THREE.Vector3(i & 1 ? box.max.x : box.min.x, i & 2 ? box.max.y : box.min.y,
                                  i & 4 ? box.max.z : box.min.z).project(this.camera);
      const x = r.left + ((p.x + 1) / 2) * r.width, y = r.top + ((1 - p.y) / 2) * r.height;
      x0 = Math.min(x0, x); y0 = Math.min(y0, y); x1 = Math.max(x1, x); y1 = Math.max(y1, y);
    }
    return [x0, y0, x1, y1];
  }

  // The world position [m] of a hand's frame as the meshes are posed (for the FK test).
  handPosition(side) {
    if (!this.scene) return null;
    this.world.updateMatrixWorld(true);
    const p = new THREE.Vector3();
    this.links[this.scene.hands[side]].getWorldPosition(p);
    return [p.x, p.y, p.z];
  }
}
