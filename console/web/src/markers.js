// Marker placement (de Aguiar et al. 2007, Sect. 3.2): template and scan side by side with the
// marker pairs in matching colours; a click on the template adds a pair (the server proposes the
// closest scan vertex) or selects the pair there; with a pair selected, a click on the scan
// moves its scan partner; Delete removes it. Every edit re-deforms the current frame (right).
import { el, getBinary, getJson, postJson } from './api.js';
import { state } from './state.js';
import { ThreeView, THREE, parseMesh } from './three_view.js';

const kTemplateOffset = [-0.45, 0, 0];
const kScanOffset = [0.45, 0, 0];
const kSelectRadius = 0.04;  // m: a click this close to a marker selects it

function colourOf(k) {
  const c = new THREE.Color();
  c.setHSL((k * 0.618) % 1, 0.85, 0.55);
  return [c.r, c.g, c.b];
}

function nearestVertex(mesh, face, point) {
  let best = -1, bestD = Infinity;
  for (const v of [face.a, face.b, face.c]) {
    const dx = mesh.positions[3 * v] - point.x, dy = mesh.positions[3 * v + 1] - point.y, dz = mesh.positions[3 * v + 2] - point.z;
    const d = dx * dx + dy * dy + dz * dz;
    if (d < bestD) { bestD = d; best = v; }
  }
  return best;
}

function vertexOf(mesh, v) { return [mesh.positions[3 * v], mesh.positions[3 * v + 1], mesh.positions[3 * v + 2]]; }

export function createMarkersView(root, info) {
  const ui = state.markers = { count: 0, selected: -1, deformedSum: 0, lastEdit: null, editMs: 0, saved: '', busy: false, error: '' };
  if (!info.views.markers) {
    root.append(el('p', {}, 'No marker placement: start with --take RESULTS --scan scan.ply --template-skin template.json.'));
    return { show() {}, hide() {} };
  }
  const slider = el('input', { type: 'range', id: 'markers-slider', min: 0, value: 0, style: 'width: 300px' });
  const del = el('button', { id: 'marker-delete' }, 'Delete pair');
  const save = el('button', { id: 'markers-save' }, 'Save markers.json');
  const label = el('span', { id: 'markers-info' });
  root.append(el('div', { class: 'bar' }, 'frame', slider, del, save, label));
  const left = el('canvas', { id: 'markers-edit', style: 'height: 520px' });
  const right = el('canvas', { id: 'markers-result', style: 'height: 520px' });
  root.append(el('div', { class: 'split markers' }, left, right));
  let editView = null, resultView = null, data = null, template = null, scan = null;

  function drawMarkers() {
    const tp = [], tc = [], sp = [], sc = [];
    data.markers.forEach((m, k) => {
      const c = k === ui.selected ? [1, 1, 1] : colourOf(k);
      tp.push(...vertexOf(template, m.template)); tc.push(...c);
      sp.push(...vertexOf(scan, m.scan)); sc.push(...c);
    });
    editView.setPoints('tmarkers', tp, tc, 7, kTemplateOffset);
    editView.setPoints('smarkers', sp, sc, 7, kScanOffset);
    label.textContent = `${data.markers.length} pairs` + (ui.selected >= 0 ? `, pair ${ui.selected} selected` : '') +
      (data.last_edit.total_ms ? `; last edit ${data.last_edit.total_ms.toFixed(0)} ms server (` +
        (data.last_edit.mode === 'low-rank' ? `low-rank, ${data.last_edit.changed_vertices} changed vertices`
          : `full precompute ${data.last_edit.precompute_s.toFixed(2)} s`) + `), ${ui.editMs.toFixed(0)} ms to the page` : '') +
      (data.saved ? `; saved ${data.saved}` : '') + (ui.error ? `; ${ui.error}` : '');
  }

  async function refreshResult() {
    const [d, t] = await Promise.all([getBinary('/api/markers/mesh', { which: 2, faces: 0 }), getBinary('/api/markers/mesh', { which: 3, faces: 0 })]);
    const deformed = parseMesh(d), moving = parseMesh(t);
    deformed.faces = scan.faces; deformed.faceCount = scan.faceCount;
    moving.faces = template.faces; moving.faceCount = template.faceCount;
    resultView.setMesh('deformed', deformed, 0xd8b89a, kScanOffset);
    resultView.setMesh('moving', moving, 0x88aacc, kTemplateOffset);
    let sum = 0;
    for (let i = 0; i < deformed.positions.length; ++i) sum += deformed.positions[i] * ((i % 7) + 1);
    ui.deformedSum = sum;
  }

  async function apply(request) {
    ui.busy = true;
    const t0 = performance.now();
    try {
      data = await request();
      ui.error = '';
      await refreshResult();
    } catch (e) { ui.error = e.message; }
    ui.editMs = performance.now() - t0;
    ui.count = data.markers.length;
    ui.lastEdit = data.last_edit;
    ui.saved = data.saved;
    ui.busy = false;
    ui.edits = (ui.edits || 0) + 1;
    drawMarkers();
  }

  function markerNear(kind, point) {
    let best = -1, bestD = kSelectRadius;
    data.markers.forEach((m, k) => {
      const p = kind === 'template' ? vertexOf(template, m.template) : vertexOf(scan, m.scan);
      const d = Math.hypot(p[0] - point.x, p[1] - point.y, p[2] - point.z);
      if (d < bestD) { bestD = d; best = k; }
    });
    return best;
  }

  async function onClick(event) {
    if (ui.busy) return;
    const onTemplate = editView.pick('template', event.clientX, event.clientY);
    const onScan = editView.pick('scan', event.clientX, event.clientY);
    if (onTemplate) {
      const k = markerNear('template', onTemplate.point);
      if (k >= 0) { ui.selected = k; drawMarkers(); return; }
      const v = nearestVertex(template, onTemplate.face, onTemplate.point);
      await apply(() => postJson('/api/markers/edit', { op: 'add', template: v }));
      if (!ui.error) ui.selected = data.markers.length - 1;
      drawMarkers();
    } else if (onScan) {
      const v = nearestVertex(scan, onScan.face, onScan.point);
      if (ui.selected >= 0) {
        await apply(() => postJson('/api/markers/edit', { op: 'move', marker: ui.selected, scan: v }));
      } else {
        const k = markerNear('scan', onScan.point);
        if (k >= 0) { ui.selected = k; drawMarkers(); }
      }
    }
  }

  // For tests and scripting: the canvas pixel where a vertex of the template or scan appears.
  ui.screenOf = (kind, v) => {
    const mesh = kind === 'template' ? template : scan;
    const offset = kind === 'template' ? kTemplateOffset : kScanOffset;
    const p = new THREE.Vector3(...vertexOf(mesh, v)).add(new THREE.Vector3(...offset)).project(editView.camera);
    const rect = left.getBoundingClientRect();
    return { x: rect.left + (p.x + 1) / 2 * rect.width, y: rect.top + (1 - p.y) / 2 * rect.height };
  };

  return {
    async show() {
      if (data) return;
      data = await getJson('/api/markers/state');
      slider.max = data.frames.length - 1;
      const [t, s] = await Promise.all([getBinary('/api/markers/mesh', { which: 0 }), getBinary('/api/markers/mesh', { which: 1 })]);
      template = parseMesh(t);
      scan = parseMesh(s);
      ui.templateVertices = template.vertexCount;
      ui.scanVertices = scan.vertexCount;
      editView = new ThreeView(left, { target: [0, 0, 0.9], distance: 3.2 });
      resultView = new ThreeView(right, { target: [0, 0, 0.9], distance: 3.2 });
      editView.resize(); resultView.resize();
      editView.setMesh('template', template, 0x88aacc, kTemplateOffset);
      editView.setMesh('scan', scan, 0xd8b89a, kScanOffset);
      await refreshResult();
      ui.count = data.markers.length;
      ui.lastEdit = data.last_edit;
      drawMarkers();
      left.addEventListener('click', onClick);
      del.addEventListener('click', () => {
        if (ui.selected < 0) return;
        const k = ui.selected;
        ui.selected = -1;
        apply(() => postJson('/api/markers/edit', { op: 'delete', marker: k }));
      });
      save.addEventListener('click', () => apply(() => postJson('/api/markers/save')));
      slider.addEventListener('change', () => apply(() => postJson('/api/markers/frame', { index: Number(slider.value) })));
      ui.ready = true;
    },
    hide() {},
  };
}
