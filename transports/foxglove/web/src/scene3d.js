// The 3D view: the skeleton of a foxglove.SceneUpdate entity (joint spheres, bones between the
// line-list points) in the daemon's z-up "motion" frame, the robot from its
// foxglove.FrameTransforms when the daemon drives one, a ground grid, and a camera that
// follows the root while the user can still orbit and zoom.
import * as THREE from "three";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";

const BONE_RADIUS = 0.025;
const UP = new THREE.Vector3(0, 1, 0);

// Spheres at points and cylinders between pairs of points, as two instanced meshes (two draw
// calls whatever the count: frames stay cheap on a software renderer).
class Figure {
  constructor(scene, jointColor, boneColor, boneRadius) {
    this.scene = scene;
    this.jointMat = new THREE.MeshStandardMaterial({ color: jointColor, roughness: 0.5 });
    this.boneMat = new THREE.MeshStandardMaterial({ color: boneColor, roughness: 0.6 });
    this.boneRadius = boneRadius;
    this.joints = null;
    this.bones = null;
    this.m = new THREE.Matrix4();
    this.q = new THREE.Quaternion();
    this.s = new THREE.Vector3();
    this.a = new THREE.Vector3();
    this.b = new THREE.Vector3();
    this.d = new THREE.Vector3();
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

  // center(i, v) fills v, radius(i) -> r; segment(i, from, to) fills both ends of bone i.
  set(nJoints, center, radius, nBones, segment) {
    const { m, q, s, a, b, d } = this;
    this.ensure(nJoints, nBones);
    for (let i = 0; i < nJoints; i++) {
      const r = radius(i);
      m.compose(center(i, a), q.identity(), s.set(r, r, r));
      this.joints.setMatrixAt(i, m);
    }
    this.joints.instanceMatrix.needsUpdate = true;
    for (let i = 0; i < nBones; i++) {
      segment(i, a, b);
      d.subVectors(b, a);
      const len = d.length();
      q.setFromUnitVectors(UP, len > 1e-9 ? d.divideScalar(len) : UP);
      m.compose(a, q, s.set(len > 1e-9 ? this.boneRadius : 0, len, len > 1e-9 ? this.boneRadius : 0));
      this.bones.setMatrixAt(i, m);
    }
    this.bones.instanceMatrix.needsUpdate = true;
  }

  setVisible(v) {
    if (this.joints) this.joints.visible = v;
    if (this.bones) this.bones.visible = v;
  }
}

// SwiftShader, llvmpipe and the like: WebGL without a GPU.
function isSoftwareRenderer(gl) {
  const ext = gl.getExtension("WEBGL_debug_renderer_info");
  const name = String(gl.getParameter(ext ? ext.UNMASKED_RENDERER_WEBGL : gl.RENDERER) || "");
  return /swiftshader|llvmpipe|softpipe|lavapipe|software/i.test(name);
}

export class Scene3D {
  constructor(canvas) {
    this.canvas = canvas;
    // No MSAA and at most 1.5 device pixels per CSS pixel. On a software renderer (no GPU,
    // e.g. a robot's headless PC, or SwiftShader in the browser test) half a pixel per CSS
    // pixel: there the page's compositor reads every WebGL frame back and the page's thread
    // waits for it, so the frame's cost is how late the next pose is shown; a quarter of the
    // pixels makes that wait shorter (bench/results/viewer.md).
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: false });
    this.software = isSoftwareRenderer(this.renderer.getContext());
    this.renderer.setPixelRatio(this.software ? 0.5 : Math.min(window.devicePixelRatio, 1.5));
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0x14171c);
    this.camera = new THREE.PerspectiveCamera(45, 1, 0.05, 200);
    this.camera.up.set(0, 0, 1); // the motion frame is z up
    this.camera.position.set(3.4, -3.4, 1.9);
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

    this.human = new Figure(this.scene, 0xffb454, 0x5fa8ff, BONE_RADIUS);
    // The robot in greens (nothing else on the page is green: the browser test counts them).
    this.robot = new Figure(this.scene, 0x8ff0a0, 0x3fc060, 0.018);
    this.showRobot = true;
    this.frameRoot = new THREE.Object3D(); // frame "motion"; used for the math, never drawn
    this.frames = new Map([["motion", this.frameRoot]]);
    this.root = new THREE.Vector3();
    this.follow = null; // smoothed root the camera follows
    this.tmp = { a: new THREE.Vector3() };
    this.dirty = true; // something other than a pose changed (robot toggle, first frame)
    this.controls.addEventListener("change", () => (this.dirty = true));
  }

  invalidate() {
    this.dirty = true;
  }

  // entity: a SceneUpdate entity with spheres (joints) and lines[0] (LINE_LIST of bones).
  setPose(entity) {
    const spheres = entity.spheres || [];
    const pts = (entity.lines && entity.lines[0] && entity.lines[0].points) || [];
    const a = this.tmp.a;
    this.human.set(
      spheres.length, (i) => { const p = spheres[i].pose.position; return a.set(p.x, p.y, p.z); },
      (i) => (spheres[i].size ? spheres[i].size.x : 0.05) / 2,
      Math.floor(pts.length / 2), (i, from, to) => {
        from.set(pts[2 * i].x, pts[2 * i].y, pts[2 * i].z);
        to.set(pts[2 * i + 1].x, pts[2 * i + 1].y, pts[2 * i + 1].z);
      });
    if (spheres.length) {
      const p = spheres[0].pose.position;
      // With a robot the camera aims between the two (the robot stands 1.2 m to the right).
      this.root.set(p.x, p.y - (this.frames.size > 1 ? 0.6 : 0), 0.9);
    }
  }

  // msg: a foxglove.FrameTransforms (/motion/robot/transforms). Each transform places a child
  // frame in its parent; three.js composes them into world poses (the daemon's FK, unchanged),
  // then a sphere marks each link origin and a cylinder joins it to its parent link's origin.
  // Returns the number of link frames drawn.
  setRobot(msg) {
    const tfs = msg.transforms || [];
    for (const t of tfs) {
      let child = this.frames.get(t.child_frame_id);
      if (!child) {
        child = new THREE.Object3D();
        this.frames.set(t.child_frame_id, child);
      }
      const parent = this.frames.get(t.parent_frame_id);
      if (parent && child.parent !== parent) parent.add(child);
      child.position.set(t.translation.x, t.translation.y, t.translation.z);
      child.quaternion.set(t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w);
      child.userData.parentFrame = t.parent_frame_id;
    }
    this.frameRoot.updateMatrixWorld(true);
    // Links: every frame below robot_world (the base and its descendants).
    const links = tfs.filter((t) => t.parent_frame_id !== "motion");
    const bones = links.filter((t) => t.parent_frame_id !== "robot_world");
    this.robot.set(
      links.length, (i, v) => v.setFromMatrixPosition(this.frames.get(links[i].child_frame_id).matrixWorld),
      (i) => (links[i].parent_frame_id === "robot_world" ? 0.035 : 0.022),
      bones.length, (i, from, to) => {
        from.setFromMatrixPosition(this.frames.get(bones[i].parent_frame_id).matrixWorld);
        to.setFromMatrixPosition(this.frames.get(bones[i].child_frame_id).matrixWorld);
      });
    this.robot.setVisible(this.showRobot);
    return links.length;
  }

  // Draws the scene when `changed` (a new pose or robot state), the view was resized, or the
  // camera moves (following the root, the user's orbit, damping); returns whether it drew.
  render(changed) {
    const w = this.canvas.clientWidth, h = this.canvas.clientHeight;
    if (this.canvas.width !== Math.floor(w * this.renderer.getPixelRatio()) ||
        this.canvas.height !== Math.floor(h * this.renderer.getPixelRatio())) {
      this.renderer.setSize(w, h, false);
      this.camera.aspect = w / Math.max(1, h);
      this.camera.updateProjectionMatrix();
      this.dirty = true;
    }
    // Follow: move camera and target by the smoothed root's step, so a walk stays in view and
    // the user's orbit angle and zoom are kept.
    if (!this.follow) this.follow = this.root.clone();
    const step = this.root.clone().sub(this.follow).multiplyScalar(0.08);
    this.follow.add(step);
    this.camera.position.add(step);
    this.controls.target.add(step);
    const moved = this.controls.update() || step.lengthSq() > 1e-10;
    if (!changed && !moved && !this.dirty) return false;
    this.dirty = false;
    this.renderer.render(this.scene, this.camera);
    return true;
  }
}
