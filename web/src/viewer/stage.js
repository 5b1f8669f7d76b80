// The stage of the 3D view: the floor, the robot's blob shadow, and the check for a software renderer.

import * as THREE from 'three';

/** A large floor with a 1 m / 0.25 m grid drawn into a repeating texture (lines of width 1 px are not drawn by
 * every WebGL implementation, a texture is). */
export function makeGround(renderer, { software = false } = {}) {
  const size = 512;
  const canvas = document.createElement('canvas');
  canvas.width = canvas.height = size;
  const g = canvas.getContext('2d');
  g.fillStyle = '#d5dbe2';
  g.fillRect(0, 0, size, size);
  g.strokeStyle = '#c3cad3';
  g.lineWidth = 2;
  for (let k = 1; k < 4; k++) {
    g.beginPath();
    g.moveTo((k * size) / 4, 0); g.lineTo((k * size) / 4, size);
    g.moveTo(0, (k * size) / 4); g.lineTo(size, (k * size) / 4);
    g.stroke();
  }
  g.strokeStyle = '#9fa9b5';
  g.lineWidth = 4;
  g.strokeRect(0, 0, size, size);
  const texture = new THREE.CanvasTexture(canvas);
  texture.colorSpace = THREE.SRGBColorSpace;
  texture.wrapS = texture.wrapT = THREE.RepeatWrapping;
  const extent = 200; // metres; one texture tile per metre
  texture.repeat.set(extent, extent);
  texture.anisotropy = software ? 1 : Math.min(8, renderer.capabilities.getMaxAnisotropy());
  // unlit: the floor's shading would cost a lighting pass over most of the screen for no information
  const ground = new THREE.Mesh(new THREE.PlaneGeometry(extent, extent), new THREE.MeshBasicMaterial({ map: texture }));
  ground.rotation.x = -Math.PI / 2;
  ground.name = 'ground';
  return ground;
}

/** A soft dark disc under the robot's root, so it reads as standing on the floor. */
export function makeBlobShadow() {
  const canvas = document.createElement('canvas');
  canvas.width = canvas.height = 128;
  const g = canvas.getContext('2d');
  const grad = g.createRadialGradient(64, 64, 0, 64, 64, 64);
  grad.addColorStop(0, 'rgba(20,30,40,0.35)');
  grad.addColorStop(1, 'rgba(20,30,40,0)');
  g.fillStyle = grad;
  g.fillRect(0, 0, 128, 128);
  const mesh = new THREE.Mesh(new THREE.PlaneGeometry(1, 1),
    new THREE.MeshBasicMaterial({ map: new THREE.CanvasTexture(canvas), transparent: true, depthWrite: false }));
  mesh.rotation.x = -Math.PI / 2;
  mesh.position.y = 0.002;
  mesh.renderOrder = 1;
  mesh.name = 'shadow';
  return mesh;
}

/**
 * Whether WebGL runs on the CPU (SwiftShader, llvmpipe: headless browsers, machines without a GPU driver), where
 * multisampling and anisotropic filtering cost more than they are worth.
 */
export function softwareRenderer() {
  const canvas = document.createElement('canvas');
  const gl = canvas.getContext('webgl2') ?? canvas.getContext('webgl');
  if (!gl) return { software: false, name: 'no WebGL' };
  let name = String(gl.getParameter(gl.RENDERER));
  if (!/swiftshader|llvmpipe|softpipe|software/i.test(name)) {
    const info = gl.getExtension('WEBGL_debug_renderer_info');
    if (info) name = String(gl.getParameter(info.UNMASKED_RENDERER_WEBGL));
  }
  gl.getExtension('WEBGL_lose_context')?.loseContext();
  return { software: /swiftshader|llvmpipe|softpipe|software/i.test(name), name };
}

