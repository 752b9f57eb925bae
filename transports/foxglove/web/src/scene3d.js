// The 3D view: the skeleton of a foxglove.SceneUpdate entity (joint spheres, bones between the
// line-list points) in the daemon's z-up "motion" frame, a ground grid, and a camera that
// follows the root while the user can still orbit and zoom.
import * as THREE from "three";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";

const BONE_RADIUS = 0.025;

export class Scene3D {
  constructor(canvas) {
    this.canvas = canvas;
    // No MSAA and at most 1.5 device pixels per CSS pixel: on a software renderer (no GPU,
    // e.g. a robot's headless PC) a frame then costs a few ms instead of tens, which would
    // otherwise delay the WebSocket messages queued behind it on the page's one thread.
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: false });
    this.renderer.setPixelRatio(Math.min(window.devicePixelRatio, 1.5));
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0x14171c);
    this.camera = new THREE.PerspectiveCamera(45, 1, 0.05, 200);
    this.camera.up.set(0, 0, 1); // the motion frame is z up
    this.camera.position.set(3.2, -3.2, 1.9);
    this.controls = new OrbitControls(this.camera, canvas);
    this.controls.target.set(0, 0, 0.9);
    this.controls.enableDamping = true;

    this.scene.add(new THREE.HemisphereLight(0xdde6ff, 0x303030, 2.2));
    const sun = new THREE.DirectionalLight(0xffffff, 1.6);
    sun.position.set(3, -2, 6);
    this.scene.add(sun);
    const grid = new THREE.GridHelper(40, 80, 0x55606e, 0x2c333d);
    grid.rotation.x = Math.PI / 2; // GridHelper lies in x-z; the ground here is x-y
    this.scene.add(grid);
    this.scene.add(new THREE.AxesHelper(0.5));

    this.jointMat = new THREE.MeshStandardMaterial({ color: 0xffb454, roughness: 0.5 });
    this.boneMat = new THREE.MeshStandardMaterial({ color: 0x5fa8ff, roughness: 0.6 });
    this.joints = null;
    this.bones = null;
    this.root = new THREE.Vector3();
    this.follow = null; // smoothed root the camera follows
    this.tmp = { m: new THREE.Matrix4(), q: new THREE.Quaternion(), s: new THREE.Vector3(),
                 a: new THREE.Vector3(), b: new THREE.Vector3(), d: new THREE.Vector3() };
    this.up = new THREE.Vector3(0, 1, 0);
  }

  ensure(nJoints, nBones) {
    if (!this.joints || this.joints.count !== nJoints) {
      if (this.joints) this.scene.remove(this.joints);
      this.joints = new THREE.InstancedMesh(new THREE.SphereGeometry(1, 16, 12), this.jointMat, nJoints);
      this.scene.add(this.joints);
    }
    if (!this.bones || this.bones.count !== nBones) {
      if (this.bones) this.scene.remove(this.bones);
      // A unit cylinder along +y from 0 to 1, stretched per bone.
      const g = new THREE.CylinderGeometry(1, 1, 1, 10, 1);
      g.translate(0, 0.5, 0);
      this.bones = new THREE.InstancedMesh(g, this.boneMat, nBones);
      this.scene.add(this.bones);
    }
  }

  // entity: a SceneUpdate entity with spheres (joints) and lines[0] (LINE_LIST of bones).
  setPose(entity) {
    const spheres = entity.spheres || [];
    const pts = (entity.lines && entity.lines[0] && entity.lines[0].points) || [];
    const { m, q, s, a, b, d } = this.tmp;
    this.ensure(spheres.length, Math.floor(pts.length / 2));
    spheres.forEach((sp, i) => {
      const p = sp.pose.position;
      const r = (sp.size ? sp.size.x : 0.05) / 2;
      m.compose(a.set(p.x, p.y, p.z), q.identity(), s.set(r, r, r));
      this.joints.setMatrixAt(i, m);
    });
    this.joints.instanceMatrix.needsUpdate = true;
    for (let i = 0; i + 1 < pts.length; i += 2) {
      a.set(pts[i].x, pts[i].y, pts[i].z);
      b.set(pts[i + 1].x, pts[i + 1].y, pts[i + 1].z);
      d.subVectors(b, a);
      const len = d.length();
      q.setFromUnitVectors(this.up, len > 1e-9 ? d.divideScalar(len) : this.up);
      m.compose(a, q, s.set(BONE_RADIUS, len, BONE_RADIUS));
      this.bones.setMatrixAt(i / 2, m);
    }
    this.bones.instanceMatrix.needsUpdate = true;
    if (spheres.length) {
      const p = spheres[0].pose.position;
      this.root.set(p.x, p.y, 0.9);
    }
  }

  render() {
    const w = this.canvas.clientWidth, h = this.canvas.clientHeight;
    if (this.canvas.width !== Math.floor(w * this.renderer.getPixelRatio()) ||
        this.canvas.height !== Math.floor(h * this.renderer.getPixelRatio())) {
      this.renderer.setSize(w, h, false);
      this.camera.aspect = w / Math.max(1, h);
      this.camera.updateProjectionMatrix();
    }
    // Follow: move camera and target by the smoothed root's step, so a walk stays in view and
    // the user's orbit angle and zoom are kept.
    if (!this.follow) this.follow = this.root.clone();
    const step = this.root.clone().sub(this.follow).multiplyScalar(0.08);
    this.follow.add(step);
    this.camera.position.add(step);
    this.controls.target.add(step);
    this.controls.update();
    this.renderer.render(this.scene, this.camera);
  }
}
