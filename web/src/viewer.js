// The 3D view: one three.js renderer drawing the executed robot, its translucent reference ghost, a human
// skeleton preview and the five-robot line-up. Everything in the API's Z-up world lives under `world`, which is
// rotated −90° about X into three's Y-up frame, so server positions are used as they are.
//
// Rendering is on demand: a frame is drawn only when something changed (a streamed pose, the camera, a preview
// tick), which keeps an idle page at ~0 % GPU and a 60 Hz stream at 60 fps.
//
// The parts: viewer/robot.js (URDF robots and their poses), viewer/human.js (the skeleton preview),
// viewer/stage.js (floor, shadow, renderer check); this file is the scene, camera, layout and line-up.

import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

import { HumanSkeleton } from './viewer/human.js';
import { RobotInstance, loadRobotTemplate } from './viewer/robot.js';
import { makeBlobShadow, makeGround, softwareRenderer } from './viewer/stage.js';

/** Camera directions in three's axes (x = the world's forward, y = up, z = the world's −Y): front-right, above. */
const ROBOT_VIEW = new THREE.Vector3(0.75, 0.32, 0.58);
const LINEUP_VIEW = new THREE.Vector3(1, 0.28, 0.08);

export class Viewer extends EventTarget {
  /** @param {HTMLCanvasElement} canvas; @param {HTMLElement} labels overlay for line-up names */
  constructor(canvas, labels) {
    super();
    this.canvas = canvas;
    this.labelsBox = labels;
    this.gpu = softwareRenderer();
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: !this.gpu.software, powerPreference: 'high-performance' });
    this.renderer.setPixelRatio(this.gpu.software ? 1 : Math.min(window.devicePixelRatio || 1, 2));
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0xeef2f6);
    this.scene.fog = new THREE.Fog(0xeef2f6, 14, 40);
    this.camera = new THREE.PerspectiveCamera(40, 1, 0.02, 200);
    this.camera.position.set(2.6, 1.4, 2.6);
    this.controls = new OrbitControls(this.camera, canvas);
    this.controls.target.set(0, 0.8, 0);
    this.controls.enableDamping = true;
    this.controls.dampingFactor = 0.15;
    this.controls.addEventListener('change', () => this.requestRender());

    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x8d949e, 1.9));
    const sun = new THREE.DirectionalLight(0xffffff, 1.9);
    sun.position.set(4, 8, 5);
    this.scene.add(sun);
    const fill = new THREE.DirectionalLight(0xdfe8ff, 0.8);
    fill.position.set(-5, 3, -4);
    this.scene.add(fill);

    this.scene.add(makeGround(this.renderer, this.gpu));
    this.shadow = makeBlobShadow();
    this.scene.add(this.shadow);

    /** The API's Z-up world. */
    this.world = new THREE.Group();
    this.world.rotation.x = -Math.PI / 2;
    this.scene.add(this.world);
    /** The reference ghost's frame: offset sideways in the side-by-side layout. */
    this.refFrame = new THREE.Group();
    this.world.add(this.refFrame);

    this.exe = null; // RobotInstance
    this.ghost = null; // RobotInstance
    this.human = null; // HumanSkeleton
    this.humanClock = 0;
    this.lineup = null; // {instances, group}
    this.options = { ghost: true, layout: 'overlay', follow: true, human: true };
    this.streaming = false;
    this.hooks = new Set();
    this.dirty = true;
    this.frameCount = 0;
    this.fps = 0;
    this.#fpsWindow = { t: performance.now(), n: 0 };
    this.lastTime = performance.now();

    new ResizeObserver(() => this.resize()).observe(canvas.parentElement);
    this.resize();
    canvas.addEventListener('click', (e) => this.#pick(e));
    this.renderer.setAnimationLoop((t) => this.#tick(t));
  }

  #fpsWindow;

  requestRender() { this.dirty = true; }

  /** `fn(dtSeconds)` runs before each animation frame; it returns true to ask for a render. */
  addHook(fn) { this.hooks.add(fn); return () => this.hooks.delete(fn); }

  resize() {
    const box = this.canvas.parentElement;
    const w = Math.max(1, box.clientWidth);
    const h = Math.max(1, box.clientHeight);
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.requestRender();
  }

  /** Shows `detail`'s robot (and its ghost) in the default pose; resolves when the meshes are loaded. */
  async setRobot(detail) {
    const token = (this.robotToken = Symbol(detail.name));
    const { robot, missing } = await loadRobotTemplate(detail);
    if (this.robotToken !== token) return { missing }; // a newer pick won
    this.clearRobot();
    this.exe = new RobotInstance(detail, robot.clone(true));
    this.ghost = new RobotInstance(detail, robot.clone(true), { ghost: true });
    this.world.add(this.exe.robot);
    this.refFrame.add(this.ghost.robot);
    this.exe.standAt();
    this.ghost.standAt();
    this.#applyLayout();
    this.#placeHuman();
    if (!this.lineup) this.reframe();
    this.requestRender();
    return { missing };
  }

  clearRobot() {
    if (this.exe) this.world.remove(this.exe.robot);
    if (this.ghost) this.refFrame.remove(this.ghost.robot);
    this.exe = this.ghost = null;
  }

  setOptions(patch) {
    Object.assign(this.options, patch);
    this.#applyLayout();
    if ('human' in patch || 'layout' in patch) this.#placeHuman();
    this.requestRender();
  }

  /** Whether a rollout stream drives the robots (ghost shown, camera following, human preview hidden). */
  setStreaming(on) {
    if (on === this.streaming) return;
    this.streaming = on;
    if (!on && this.exe) {
      this.exe.standAt();
      this.ghost.standAt();
    }
    this.#applyLayout();
    this.#placeHuman();
    this.reframe();
  }

  /** Sideways offset of the reference in the side-by-side layout (metres, world Y). */
  sideOffset() {
    const h = this.exe?.detail.height_m ?? 1.5;
    return Math.max(0.5, 0.6 * h);
  }

  #applyLayout() {
    if (!this.ghost) return;
    const side = this.options.layout === 'side';
    this.refFrame.position.set(0, side ? this.sideOffset() : 0, 0);
    this.ghost.robot.visible = this.options.ghost && this.streaming && !this.lineup;
    this.exe.robot.visible = !this.lineup;
  }

  /** Pose from one stream message: `ref` to the ghost, `exe` to the robot. */
  applyFrame(msg) {
    if (!this.exe) return;
    if (msg.exe) this.exe.setState(msg.exe);
    if (msg.ref) this.ghost.setState(msg.ref);
    this.requestRender();
  }

  /** Joint angles of the idle robot (the pose panel), then back on the ground. */
  setIdleQ(q) {
    if (!this.exe || this.streaming) return;
    this.exe.setQ(q);
    this.exe.robot.position.z = 0;
    this.exe.dropToGround();
    this.requestRender();
  }

  // --- human preview ---------------------------------------------------------------------------------------

  setHumanPreview(data) {
    if (this.human) {
      this.world.remove(this.human.group);
      this.human.dispose();
      this.human = null;
    }
    if (data && data.frames?.length) {
      this.human = new HumanSkeleton(data);
      this.humanClock = 0;
      this.world.add(this.human.group);
      this.#placeHuman();
      this.human.setFrame(0);
      if (!this.streaming && !this.lineup) this.reframe();
    }
    this.requestRender();
  }

  #placeHuman() {
    if (!this.human) return;
    this.human.anchorAt(0, this.sideOffset() + 0.3);
    this.human.frameIndex = -1;
    this.human.group.visible = this.options.human && !this.streaming && !this.lineup;
  }

  // --- line-up of all robots --------------------------------------------------------------------------------

  /** Shows every robot in `details` side by side; `onPick(name)` when one is clicked. */
  async showLineup(details) {
    this.hideLineup();
    const group = new THREE.Group();
    const lineup = { group, instances: [] };
    this.lineup = lineup;
    this.#applyLayout();
    if (this.human) this.human.group.visible = false;
    const loaded = await Promise.all(details.map((d) => loadRobotTemplate(d).then((t) => [d, t])));
    if (this.lineup !== lineup) return;
    this.world.add(group);
    let y = 0; // robots stand along +Y, left to right as seen from the front, each as wide as its own arms
    for (const [d, { robot }] of loaded) {
      const inst = new RobotInstance(d, robot.clone(true));
      group.add(inst.robot);
      inst.standAt(0, 0);
      group.updateMatrixWorld(true);
      const box = new THREE.Box3().setFromObject(inst.robot); // three's Z is the world's −Y
      inst.robot.position.y = y + box.max.z;
      y += box.max.z - box.min.z + 0.3;
      inst.robot.userData.robotName = d.name;
      lineup.instances.push(inst);
    }
    for (const inst of lineup.instances) inst.robot.position.y -= (y - 0.3) / 2; // centre the row
    this.#makeLabels();
    this.frame(group, 1.0, LINEUP_VIEW);
    this.requestRender();
  }

  hideLineup() {
    if (!this.lineup) return;
    this.world.remove(this.lineup.group);
    this.lineup = null;
    this.labelsBox.replaceChildren();
    this.#applyLayout();
    this.#placeHuman();
    this.reframe();
    this.requestRender();
  }

  #makeLabels() {
    this.labelsBox.replaceChildren(...this.lineup.instances.map((inst) => {
      const div = document.createElement('div');
      div.className = 'viewer-label';
      div.textContent = inst.detail.display_name;
      div.dataset.robot = inst.detail.name;
      return div;
    }));
  }

  #updateLabels() {
    if (!this.lineup) return;
    const w = this.canvas.clientWidth;
    const h = this.canvas.clientHeight;
    const v = new THREE.Vector3();
    this.lineup.instances.forEach((inst, k) => {
      const box = new THREE.Box3().setFromObject(inst.robot);
      v.set((box.min.x + box.max.x) / 2, box.max.y + 0.08, (box.min.z + box.max.z) / 2).project(this.camera);
      const div = this.labelsBox.children[k];
      if (div) div.style.transform = `translate(${((v.x + 1) / 2) * w}px, ${((1 - v.y) / 2) * h}px) translate(-50%, -100%)`;
    });
  }

  #pick(event) {
    if (!this.lineup) return;
    const rect = this.canvas.getBoundingClientRect();
    const ndc = new THREE.Vector2(((event.clientX - rect.left) / rect.width) * 2 - 1,
      -((event.clientY - rect.top) / rect.height) * 2 + 1);
    const ray = new THREE.Raycaster();
    ray.setFromCamera(ndc, this.camera);
    const hit = ray.intersectObject(this.lineup.group, true)[0];
    let o = hit?.object;
    while (o && !o.userData.robotName) o = o.parent;
    if (o) this.dispatchEvent(new CustomEvent('pick', { detail: o.userData.robotName }));
  }

  // --- camera --------------------------------------------------------------------------------------------------

  /** Points the camera at `objects` (one or a list) from the front-right, far enough to see all of them. */
  frame(objects, margin = 1.05, direction = ROBOT_VIEW) {
    this.scene.updateMatrixWorld(true);
    const box = new THREE.Box3();
    for (const o of [objects].flat()) if (o?.visible) box.expandByObject(o);
    if (box.isEmpty()) return;
    const center = box.getCenter(new THREE.Vector3());
    const radius = box.getBoundingSphere(new THREE.Sphere()).radius * margin;
    const fov = (this.camera.fov * Math.PI) / 180;
    const fit = Math.min(fov, 2 * Math.atan(Math.tan(fov / 2) * this.camera.aspect));
    const dist = radius / Math.sin(fit / 2);
    const dir = direction.clone().normalize();
    this.controls.target.copy(center);
    this.camera.position.copy(center).addScaledVector(dir, dist);
    this.camera.near = Math.max(0.01, dist / 100);
    this.camera.updateProjectionMatrix();
    this.controls.update();
    this.requestRender();
  }

  /** Frames the current robot (or the line-up), with the ghost or the human preview when they are shown. */
  reframe() {
    if (this.lineup) this.frame(this.lineup.group, 1.0, LINEUP_VIEW);
    else if (this.exe) this.frame([this.exe.robot, this.ghost?.robot, this.human?.group]);
  }

  #follow(dt) {
    if (!this.options.follow || !this.streaming || !this.exe || this.lineup) return false;
    const target = this.exe.robot.getWorldPosition(new THREE.Vector3());
    if (this.options.layout === 'side' && this.ghost.robot.visible) {
      target.lerp(this.ghost.robot.getWorldPosition(new THREE.Vector3()), 0.5);
    }
    const delta = target.sub(this.controls.target);
    delta.y *= 0.5; // vertical bobbing is damped more
    if (delta.lengthSq() < 1e-8) return false;
    delta.multiplyScalar(1 - Math.exp(-8 * dt));
    this.controls.target.add(delta);
    this.camera.position.add(delta);
    return true;
  }

  #placeShadow() {
    const r = this.exe?.robot;
    this.shadow.visible = !!r && r.visible;
    if (!this.shadow.visible) return;
    const p = r.getWorldPosition(new THREE.Vector3());
    const s = 0.75 * (this.exe.detail.height_m ?? 1.5);
    this.shadow.position.set(p.x, 0.002, p.z);
    this.shadow.scale.set(s, s, 1);
  }

  // --- loop ------------------------------------------------------------------------------------------------------

  #tick(now) {
    const dt = Math.min(0.1, (now - this.lastTime) / 1000);
    this.lastTime = now;
    let render = this.dirty;
    for (const hook of this.hooks) if (hook(dt)) render = true;
    if (this.human?.group.visible) {
      this.humanClock += dt;
      const n = this.human.data.frames.length;
      const i = Math.floor(this.humanClock * (this.human.data.fps || 30)) % n;
      if (this.human.setFrame(i)) render = true;
    }
    if (this.#follow(dt)) render = true;
    this.#placeShadow();
    if (this.controls.update()) render = true;
    if (!render) return;
    this.dirty = false;
    this.#updateLabels();
    this.renderer.render(this.scene, this.camera);
    this.frameCount++;
    this.#fpsWindow.n++;
    if (now - this.#fpsWindow.t > 1000) {
      this.fps = (this.#fpsWindow.n * 1000) / (now - this.#fpsWindow.t);
      this.#fpsWindow = { t: now, n: 0 };
    }
  }
}

