// A small three.js viewport: z-up world (mvcap's), orbit controls, meshes from the server's
// binary blobs (console/mesh_wire.h), line skeletons, point markers.
import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';

export function parseMesh(buffer) {
  const counts = new Uint32Array(buffer, 0, 2);
  const positions = new Float32Array(buffer, 8, counts[0] * 3);
  const faces = new Uint32Array(buffer, 8 + counts[0] * 12, counts[1] * 3);
  return { positions, faces, vertexCount: counts[0], faceCount: counts[1] };
}

export class ThreeView {
  constructor(canvas, { target = [0.5, 0, 0.85], distance = 4.2 } = {}) {
    THREE.Object3D.DEFAULT_UP.set(0, 0, 1);
    this.canvas = canvas;
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0x202428);
    this.camera = new THREE.PerspectiveCamera(40, 1, 0.05, 100);
    this.camera.up.set(0, 0, 1);
    this.camera.position.set(target[0] + distance * 0.6, target[1] - distance, target[2] + 0.6);
    this.controls = new OrbitControls(this.camera, canvas);
    this.controls.target.set(...target);
    this.controls.update();
    this.controls.addEventListener('change', () => this.render());
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x404040, 2.2));
    const sun = new THREE.DirectionalLight(0xffffff, 1.5);
    sun.position.set(2, -3, 4);
    this.scene.add(sun);
    const grid = new THREE.GridHelper(4, 8, 0x555555, 0x333333);
    grid.rotation.x = Math.PI / 2;
    this.scene.add(grid);
    this.objects = {};
  }

  resize() {
    const w = this.canvas.clientWidth || 400;
    const h = this.canvas.clientHeight || 300;
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.render();
  }

  setMesh(name, mesh, color, offset = [0, 0, 0]) {
    let obj = this.objects[name];
    if (!obj || obj.geometry.attributes.position.count !== mesh.vertexCount) {
      if (obj) { this.scene.remove(obj); obj.geometry.dispose(); }
      const geometry = new THREE.BufferGeometry();
      geometry.setAttribute('position', new THREE.BufferAttribute(new Float32Array(mesh.positions), 3));
      if (mesh.faceCount) geometry.setIndex(new THREE.BufferAttribute(new Uint32Array(mesh.faces), 1));
      obj = new THREE.Mesh(geometry, new THREE.MeshStandardMaterial({ color, roughness: 0.7, side: THREE.DoubleSide }));
      obj.position.set(...offset);
      this.objects[name] = obj;
      this.scene.add(obj);
    } else {
      obj.geometry.attributes.position.array.set(mesh.positions);
      obj.geometry.attributes.position.needsUpdate = true;
    }
    obj.geometry.computeVertexNormals();
    obj.geometry.computeBoundingSphere();
    this.render();
    return obj;
  }

  setLines(name, points, color, offset = [0, 0, 0]) {
    if (this.objects[name]) { this.scene.remove(this.objects[name]); this.objects[name].geometry.dispose(); }
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.BufferAttribute(new Float32Array(points), 3));
    const obj = new THREE.LineSegments(geometry, new THREE.LineBasicMaterial({ color, depthTest: false }));
    obj.position.set(...offset);
    obj.renderOrder = 2;
    this.objects[name] = obj;
    this.scene.add(obj);
    this.render();
  }

  /// Points drawn `size` pixels wide whatever their distance.
  setPoints(name, points, colors, size = 8, offset = [0, 0, 0]) {
    if (this.objects[name]) { this.scene.remove(this.objects[name]); this.objects[name].geometry.dispose(); }
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.BufferAttribute(new Float32Array(points), 3));
    geometry.setAttribute('color', new THREE.BufferAttribute(new Float32Array(colors), 3));
    const obj = new THREE.Points(geometry, new THREE.PointsMaterial({ size, sizeAttenuation: false, vertexColors: true, depthTest: false }));
    obj.position.set(...offset);
    obj.renderOrder = 3;
    this.objects[name] = obj;
    this.scene.add(obj);
    this.render();
  }

  /// The object named `name` under the pixel (x, y) of the canvas: {point (world, without the
  /// object's offset), faceIndex} or null.
  pick(name, x, y) {
    const obj = this.objects[name];
    if (!obj) return null;
    const rect = this.canvas.getBoundingClientRect();
    const ndc = new THREE.Vector2(((x - rect.left) / rect.width) * 2 - 1, -((y - rect.top) / rect.height) * 2 + 1);
    const ray = new THREE.Raycaster();
    ray.setFromCamera(ndc, this.camera);
    const hit = ray.intersectObject(obj)[0];
    if (!hit) return null;
    return { point: hit.point.clone().sub(obj.position), face: hit.face };
  }

  render() { this.renderer.render(this.scene, this.camera); }
}

export { THREE };
