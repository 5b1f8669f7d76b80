// The human skeleton preview of the 3D view.

import * as THREE from 'three';

/** A human skeleton (GET /api/motions/{id}/human) drawn with instanced spheres and bone cylinders. */
export class HumanSkeleton {
  constructor(data) {
    this.data = data;
    this.group = new THREE.Group();
    this.bones = data.parents.map((p, i) => [p, i]).filter(([p]) => p !== null && p !== undefined);
    const material = new THREE.MeshStandardMaterial({ color: 0xf08c2e, roughness: 0.6 });
    this.joints = new THREE.InstancedMesh(new THREE.SphereGeometry(0.035, 12, 8), material, data.joints.length);
    const bone = new THREE.CylinderGeometry(0.02, 0.02, 1, 8);
    bone.rotateX(Math.PI / 2); // length along Z so lookAt aligns it
    this.boneMesh = new THREE.InstancedMesh(bone, material, Math.max(1, this.bones.length));
    this.group.add(this.joints, this.boneMesh);
    this.offset = new THREE.Vector3();
    this.frameIndex = -1;
  }

  /** Places the clip so its first root position stands at world (x, y). */
  anchorAt(x, y) {
    const root = this.data.frames[0]?.[0] ?? [0, 0, 0];
    this.offset.set(x - root[0], y - root[1], 0);
  }

  setFrame(i) {
    if (i === this.frameIndex || !this.data.frames.length) return false;
    this.frameIndex = i;
    const f = this.data.frames[i];
    const m = new THREE.Matrix4();
    const a = new THREE.Vector3();
    const b = new THREE.Vector3();
    const up = new THREE.Vector3(0, 0, 1);
    const tmp = new THREE.Object3D();
    for (let j = 0; j < f.length; j++) {
      m.makeTranslation(f[j][0] + this.offset.x, f[j][1] + this.offset.y, f[j][2] + this.offset.z);
      this.joints.setMatrixAt(j, m);
    }
    this.bones.forEach(([p, c], k) => {
      a.fromArray(f[p]).add(this.offset);
      b.fromArray(f[c]).add(this.offset);
      tmp.position.copy(a).add(b).multiplyScalar(0.5);
      tmp.up.copy(up);
      tmp.lookAt(b);
      tmp.scale.set(1, 1, Math.max(1e-4, a.distanceTo(b)));
      tmp.updateMatrix();
      this.boneMesh.setMatrixAt(k, tmp.matrix);
    });
    this.joints.instanceMatrix.needsUpdate = true;
    this.boneMesh.instanceMatrix.needsUpdate = true;
    for (const mesh of [this.joints, this.boneMesh]) {
      mesh.computeBoundingBox();
      mesh.computeBoundingSphere();
    }
    return true;
  }

  dispose() {
    this.joints.geometry.dispose();
    this.boneMesh.geometry.dispose();
    this.joints.material.dispose();
  }
}

