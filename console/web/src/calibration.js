// Calibration view: per camera the image cells that have seen board corners (brightness: corner
// count, number: the most oblique board view there, degrees), frames accepted, co-observations
// per camera pair; then run calibrate and show its report with the cameras in 3D.
import { el, getJson, postJson } from './api.js';
import { state } from './state.js';
import { ThreeView } from './three_view.js';

function drawCoverage(canvas, cam, grid) {
  const ctx = canvas.getContext('2d');
  const w = canvas.width = 240, h = canvas.height = 180;
  ctx.fillStyle = '#000'; ctx.fillRect(0, 0, w, h);
  const cw = w / grid.cols, ch = h / grid.rows;
  const max = Math.max(1, ...cam.cells.flat());
  ctx.font = '10px monospace';
  cam.cells.forEach((row, r) => row.forEach((n, c) => {
    if (n > 0) {
      ctx.fillStyle = `rgba(60, 220, 90, ${0.25 + 0.75 * n / max})`;
      ctx.fillRect(c * cw + 1, r * ch + 1, cw - 2, ch - 2);
      ctx.fillStyle = '#000';
      ctx.fillText(`${Math.round(cam.tilt_deg[r][c])}°`, c * cw + 3, r * ch + 12);
    } else {
      ctx.strokeStyle = '#333'; ctx.strokeRect(c * cw + 1, r * ch + 1, cw - 2, ch - 2);
    }
  }));
}

export function createCalibrationView(root, info) {
  const calib = state.calibration = { status: null };
  if (!info.views.calibration) {
    root.append(el('p', {}, 'No calibration feedback: start with --camera take:CALIBRATION_TAKE (or cameras) and --board board.yaml.'));
    return { show() {}, hide() {} };
  }
  const run = el('button', { id: 'calib-run', onclick: async () => {
    try { await postJson('/api/calib/run'); } catch (e) { message.textContent = e.message; }
  } }, 'Run calibrate');
  const message = el('span', { id: 'calib-message' });
  root.append(el('div', { class: 'bar' }, 'Wave the board until every camera\'s cells are green, then', run, message));
  const grid = el('div', { class: 'cover', id: 'coverage' });
  const pairs = el('table', { id: 'pairs' });
  const report = el('div', { id: 'calib-report' });
  const canvas3d = el('canvas', { id: 'calib-3d', style: 'height: 300px' });
  root.append(grid, el('div', { class: 'split' }, el('div', {}, el('h3', {}, 'co-observations per pair'), pairs), el('div', {}, report, canvas3d)));
  const tiles = [];
  let timer = null;
  let view = null;
  let reportShown = false;

  function showReport(r) {
    const cams = r.cameras || [];
    const weakest = cams.reduce((a, b) => (!a || b.rms_px > a.rms_px ? b : a), null);
    report.replaceChildren(el('h3', {}, `calibrated: RMS ${Number(r.rms_px).toFixed(3)} px; weakest camera ${weakest ? weakest.name : '-'}`),
      el('table', {}, el('tr', {}, el('th', {}, 'camera'), el('th', {}, 'RMS px'), el('th', {}, 'coverage'), el('th', {}, 'frames used')),
        ...cams.map((c) => el('tr', {}, el('td', {}, c.name), el('td', {}, Number(c.rms_px).toFixed(3)),
          el('td', {}, c.coverage !== undefined ? Number(c.coverage).toFixed(2) : '-'), el('td', {}, String(c.frames_used ?? '-'))))));
    if (!view) { view = new ThreeView(canvas3d, { target: [0, 0, 1], distance: 9 }); view.resize(); }
    const points = [], colours = [];
    for (const c of cams) if (c.centre_in_world) { points.push(...c.centre_in_world); colours.push(1, c === weakest ? 0.2 : 1, 0.2); }
    view.setPoints('cameras', points, colours, 12);
    calib.reportShown = true;
  }

  async function refresh() {
    const s = await getJson('/api/calib/status');
    calib.status = s;
    s.cameras.forEach((cam, c) => {
      if (!tiles[c]) {
        const canvas = el('canvas', {});
        const label = el('div', { class: 'stats' });
        tiles[c] = { canvas, label };
        grid.append(el('div', { class: 'tile' }, canvas, label));
      }
      drawCoverage(tiles[c].canvas, cam, s.grid);
      tiles[c].label.textContent = `${cam.name}  accepted ${cam.accepted}/${cam.processed}  cells ${(100 * cam.covered).toFixed(0)}%`;
    });
    pairs.replaceChildren(el('tr', {}, el('th', {}, 'pair'), el('th', {}, 'framesets')),
      ...s.pairs.filter((p) => p.co_observations > 0).map((p) => el('tr', {}, el('td', {}, `${p.a}-${p.b}`), el('td', {}, String(p.co_observations)))));
    const k = s.calibration;
    message.textContent = k.state === 'running' ? 'calibrating...' : k.state === 'failed' ? `failed: ${k.error}` : k.state === 'done' ? `report: ${k.out}/report.json` : '';
    if (k.state === 'done' && k.report && !reportShown) { reportShown = true; showReport(k.report); }
  }

  return {
    show() { refresh(); timer = setInterval(() => refresh().catch(() => {}), 1000); },
    hide() { clearInterval(timer); },
  };
}
