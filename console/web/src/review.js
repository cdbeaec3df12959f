// Review view: every camera's overlay video (tracked outline) with the skeleton, scrubbed frame
// by frame; IoU per camera over time with re-initializations marked; the template, skeleton and
// animated scan in 3D.
import { el, getBinary, getJson, url } from './api.js';
import { state } from './state.js';
import { ThreeView, parseMesh } from './three_view.js';

const kColours = ['#e6194b', '#3cb44b', '#ffe119', '#4363d8', '#f58231', '#911eb4', '#46f0f0', '#f032e6'];

function drawIou(canvas, info, index) {
  const ctx = canvas.getContext('2d');
  const w = canvas.width = canvas.clientWidth || 600;
  const h = canvas.height = 160;
  ctx.fillStyle = '#111'; ctx.fillRect(0, 0, w, h);
  const n = info.frames.length;
  const x = (i) => 30 + (w - 40) * (n > 1 ? i / (n - 1) : 0.5);
  const lo = 0.5, hi = 1.0;
  const y = (v) => h - 15 - (h - 25) * (Math.min(hi, Math.max(lo, v)) - lo) / (hi - lo);
  ctx.strokeStyle = '#444'; ctx.fillStyle = '#aaa'; ctx.font = '10px monospace';
  for (const v of [0.5, 0.75, 1.0]) { ctx.beginPath(); ctx.moveTo(30, y(v)); ctx.lineTo(w, y(v)); ctx.stroke(); ctx.fillText(v.toFixed(2), 0, y(v) + 3); }
  for (const f of info.reinitialized) {
    const i = info.frames.indexOf(f);
    ctx.strokeStyle = '#f33'; ctx.beginPath(); ctx.moveTo(x(i), 5); ctx.lineTo(x(i), h - 15); ctx.stroke();
  }
  info.cameras.forEach((cam, c) => {
    const values = info.iou[cam] || [];
    ctx.strokeStyle = kColours[c % kColours.length]; ctx.beginPath();
    values.forEach((v, i) => (i ? ctx.lineTo(x(i), y(v)) : ctx.moveTo(x(i), y(v))));
    ctx.stroke();
  });
  ctx.strokeStyle = '#fff'; ctx.beginPath(); ctx.moveTo(x(index), 5); ctx.lineTo(x(index), h - 15); ctx.stroke();
  ctx.fillStyle = '#aaa'; ctx.fillText('IoU per camera (red: re-initialized)', 40, h - 2);
}

export function createReviewView(root, info) {
  const review = state.review = { index: 0, frame: null, loaded: 0, templateVertices: 0, scanVertices: 0 };
  if (!info.views.review) {
    root.append(el('p', {}, 'No results to review: start with --take DEMO_OUT (mvcap demo\'s output).'));
    return { show() {}, hide() {} };
  }
  let data = null;
  let view = null;
  const slider = el('input', { type: 'range', id: 'review-slider', min: 0, value: 0, style: 'width: 400px' });
  const prev = el('button', { id: 'review-prev' }, '◀');
  const next = el('button', { id: 'review-next' }, '▶');
  const label = el('span', { id: 'review-frame' });
  root.append(el('div', { class: 'bar' }, prev, slider, next, label));
  const tiles = el('div', { class: 'mosaic' });
  const plot = el('canvas', { id: 'iou-plot', style: 'width: 100%; height: 160px' });
  const canvas = el('canvas', { id: 'review-3d', style: 'height: 420px' });
  root.append(el('div', { class: 'split review' }, el('div', {}, tiles, plot), el('div', {}, canvas)));
  const images = [];

  async function showFrame(i) {
    i = Math.max(0, Math.min(data.frames.length - 1, i));
    review.index = i;
    review.frame = data.frames[i];
    slider.value = i;
    label.textContent = `frame ${data.frames[i]} (${i + 1}/${data.frames.length}) ${data.state[i] || ''}`;
    drawIou(plot, data, i);
    const loads = images.map((img, c) => new Promise((resolve) => {
      img.onload = img.onerror = resolve;
      img.src = url('/api/review/frame', { cam: c, i, w: 240 });
    }));
    const meshes = [];
    if (data.has_template_mesh)
      meshes.push(getBinary('/api/review/mesh', { kind: 'template', i }).then((b) => {
        const m = parseMesh(b); review.templateVertices = m.vertexCount; view.setMesh('template', m, 0x88aacc);
      }));
    if (data.has_scan)
      meshes.push(getBinary('/api/review/mesh', { kind: 'scan', i }).then((b) => {
        const m = parseMesh(b); review.scanVertices = m.vertexCount; view.setMesh('scan', m, 0xd8b89a, [1.0, 0, 0]);
      }));
    const joints = data.joints[i];
    const segments = [];
    joints.forEach((p, j) => {
      const parent = data.joint_parents[j];
      if (parent >= 0 && p && joints[parent]) segments.push(...p, ...joints[parent]);
    });
    view.setLines('skeleton', segments, 0xffff00);
    await Promise.all([...loads, ...meshes]);
    review.loaded = images.filter((img) => img.naturalWidth > 0).length;
    review.shownIndex = i;
  }

  return {
    async show() {
      if (data) return;
      data = await getJson('/api/review/info');
      review.info = { frames: data.frames.length, cameras: data.cameras.length, reinitialized: data.reinitialized };
      slider.max = data.frames.length - 1;
      data.cameras.forEach((cam) => {
        const img = el('img', { alt: cam });
        images.push(img);
        tiles.append(el('div', { class: 'tile' }, img, el('div', { class: 'stats' }, cam)));
      });
      view = new ThreeView(canvas);
      view.resize();
      slider.addEventListener('input', () => showFrame(Number(slider.value)));
      prev.addEventListener('click', () => showFrame(review.index - 1));
      next.addEventListener('click', () => showFrame(review.index + 1));
      await showFrame(0);
    },
    hide() {},
  };
}
