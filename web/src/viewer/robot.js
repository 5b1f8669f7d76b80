// Robots for the 3D view: a robot's URDF and meshes loaded once (urdf-loader; Collada meshes too) and cloned
// for every use, and the instance that poses a clone from streamed joint angles and root poses.

import * as THREE from 'three';
import { ColladaLoader } from 'three/addons/loaders/ColladaLoader.js';
import URDFLoader from 'urdf-loader';

const GHOST_MATERIAL = new THREE.MeshStandardMaterial({
  color: 0x3d9bff,
  transparent: true,
  opacity: 0.3,
  depthWrite: false,
  roughness: 0.5,
  metalness: 0.0,
});

/** URDF templates per robot name (loaded once, every use is a clone sharing geometry). */
const templates = new Map();

/**
 * Loads a robot's URDF and every mesh it references. Resolves when all meshes are in (or failed: their URLs are
 * in `missing`), so a first render shows the whole robot.
 */
export function loadRobotTemplate(detail) {
  if (templates.has(detail.name)) return templates.get(detail.name);
  const promise = new Promise((resolve, reject) => {
    const manager = new THREE.LoadingManager();
    const missing = [];
    let robot = null;
    manager.onError = (url) => missing.push(url);
    manager.onLoad = () => {
      if (!robot) return; // the URDF itself failed; reported below
      robot.traverse((o) => {
        if (o.isMesh) {
          o.castShadow = false;
          for (const m of [o.material].flat()) if (m && 'shininess' in m) m.shininess = 20;
        }
      });
      resolve({ robot, missing });
    };
    const loader = new URDFLoader(manager);
    loader.parseCollision = false;
    loader.loadMeshCb = (path, mgr, material, done) => {
      if (/\.dae$/i.test(path)) loadCollada(path, mgr, done);
      else loader.defaultMeshLoader(path, mgr, material, done);
    };
    loader.load(detail.urdf_url, (r) => { robot = r; }, undefined, (err) => {
      templates.delete(detail.name);
      reject(new Error(`could not load ${detail.urdf_url}: ${err?.message ?? err}`));
    });
  });
  templates.set(detail.name, promise);
  return promise;
}

/**
 * A COLLADA mesh, with two edits to the file's text before parsing:
 * - no <ambient> textures: three's ColladaLoader turns one into a light map, which is not what these FBX-exported
 *   files mean by it, and ATLAS's upstream files name ambient images that do not exist (each would be a 404).
 *   Diffuse textures are kept.
 * - no <up_axis>: the loader would rotate a Z-up file to Y-up (with a console warning per file), and urdf-loader
 *   resets that rotation anyway, since a URDF mesh is in its link's frame whatever the file says.
 */
function loadCollada(url, manager, done) {
  new THREE.FileLoader(manager).load(url, (text) => {
    const cleaned = text
      .replace(/<ambient>\s*<texture\b[\s\S]*?<\/ambient>/g, '<ambient><color>0 0 0 1</color></ambient>')
      .replace(/<up_axis>[^<]*<\/up_axis>/, '');
    try {
      done(new ColladaLoader(manager).parse(cleaned, THREE.LoaderUtils.extractUrlBase(url)).scene);
    } catch (err) {
      done(null, err);
    }
  }, undefined, (err) => done(null, err));
}

/** One robot instance with the API's joint order, posable from streamed state. */
export class RobotInstance {
  /** @param {object} detail GET /api/robots/{name}; @param {THREE.Object3D} robot a URDFRobot clone */
  constructor(detail, robot, { ghost = false } = {}) {
    this.detail = detail;
    this.robot = robot;
    this.jointNames = detail.joints.map((j) => j.name);
    const unknown = this.jointNames.filter((n) => !robot.joints?.[n]);
    if (unknown.length && !ghost) console.warn(`${detail.name}: joints not in the URDF: ${unknown.join(', ')}`);
    if (ghost) {
      robot.traverse((o) => {
        if (o.isMesh) {
          o.material = GHOST_MATERIAL;
          o.renderOrder = 2;
        }
      });
    }
  }

  /** Joint angles in API order (radians). */
  setQ(q) {
    const n = Math.min(q.length, this.jointNames.length);
    for (let i = 0; i < n; i++) this.robot.setJointValue(this.jointNames[i], q[i]);
  }

  /** Streamed state `{root_pos, root_quat_wxyz, q}` (server [w,x,y,z] → three (x,y,z,w)). */
  setState(state) {
    if (state.root_pos) this.robot.position.fromArray(state.root_pos);
    if (state.root_quat_wxyz) {
      const [w, x, y, z] = state.root_quat_wxyz;
      this.robot.quaternion.set(x, y, z, w).normalize();
    }
    if (state.q) this.setQ(state.q);
  }

  /** The default joint pose with the root upright and the lowest point on the ground at `xy`. */
  standAt(x = 0, y = 0) {
    this.robot.quaternion.identity();
    this.robot.position.set(x, y, 0);
    this.setQ(this.detail.default_q_rad ?? []);
    this.dropToGround();
  }

  /** Moves the root up or down so the lowest mesh point touches z = 0. */
  dropToGround() {
    const parent = this.robot.parent;
    parent?.updateMatrixWorld(true);
    const box = new THREE.Box3().setFromObject(this.robot);
    if (!box.isEmpty()) this.robot.position.z -= box.min.y; // three's Y is the world's Z
  }
}

