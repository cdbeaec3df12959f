// Live view: a mosaic of every camera, refreshed at the rate the page chooses (one JPEG per
// camera per refresh, fetched only after the previous one arrived, so a slow page never queues
// work on the server), the capture session's status once a second, and record / stop.
import { el, getJson, postJson, url } from './api.js';
import { state } from './state.js';

export function createLiveView(root, info) {
  const live = state.live = { tiles: [], status: null, shown: [], error: '' };
  if (!info.views.live) {
    root.append(el('p', {}, 'No live cameras: start with --camera take:DIR or a camera spec.'));
    return { show() {}, hide() {} };
  }
  const rate = el('select', { id: 'live-rate' });
  for (const hz of [2, 5, 10, 25]) rate.append(el('option', { value: hz }, `${hz} Hz`));
  rate.value = '10';
  const width = el('select', { id: 'live-width' });
  for (const w of [160, 240, 320, 480]) width.append(el('option', { value: w }, `${w} px`));
  width.value = '240';
  const name = el('input', { id: 'take-name', value: 'take01', size: 12 });
  const seconds = el('input', { id: 'take-seconds', value: '0', size: 4, title: '0: until stop' });
  const recordInfo = el('span', { id: 'record-info' });
  const record = el('button', { id: 'record', onclick: async () => {
    try {
      await postJson('/api/live/record', { name: name.value, seconds: Number(seconds.value) });
      live.error = '';
    } catch (e) { live.error = e.message; }
  } }, 'Record');
  const stop = el('button', { id: 'stop', onclick: () => postJson('/api/live/stop') }, 'Stop');
  const trigger = el('span', { id: 'trigger' });
  root.append(el('div', { class: 'bar' }, 'refresh', rate, 'tile', width, 'take', name,
                 's', seconds, record, stop, recordInfo, trigger));
  const mosaic = el('div', { class: 'mosaic', id: 'mosaic' });
  root.append(mosaic);
  for (let c = 0; c < info.cameras; ++c) {
    const img = el('img', { alt: `camera ${c}` });
    const stats = el('div', { class: 'stats' }, '');
    const tile = el('div', { class: 'tile', 'data-camera': c }, img, stats);
    mosaic.append(tile);
    live.tiles.push({ tile, img, stats, frames: 0 });
    live.shown.push(0);
  }
  let active = false;
  let statusTimer = null;

  async function refreshTile(c) {
    const t = live.tiles[c];
    while (active) {
      const started = performance.now();
      await new Promise((resolve) => {
        t.img.onload = t.img.onerror = resolve;
        t.img.src = url('/api/live/frame', { cam: c, w: width.value, q: 70, n: t.frames });
      });
      if (t.img.naturalWidth > 0) live.shown[c] = ++t.frames;
      const wait = 1000 / Number(rate.value) - (performance.now() - started);
      if (wait > 0) await new Promise((r) => setTimeout(r, wait));
    }
  }

  async function refreshStatus() {
    try {
      const s = await getJson('/api/live/status');
      live.status = s;
      s.cameras.forEach((cam, c) => {
        const t = live.tiles[c];
        if (!t) return;
        t.tile.classList.toggle('stopped', cam.stopped);
        t.stats.textContent = `${cam.name}  ${cam.fps.toFixed(1)} fps  drop ${cam.dropped}\n` +
          `queue ${cam.queue_depth}  skew ${cam.offset_ms.toFixed(2)} ms` +
          (cam.stopped ? `\nSTOPPED ${cam.error}` : '');
      });
      trigger.textContent = `trigger: ${s.trigger}`;
      const r = s.recording;
      recordInfo.textContent = r.active ? `recording ${r.name || ''} ${(r.elapsed_s || 0).toFixed(1)} s`
        : (s.last_take && s.last_take.dir ? `last take: ${s.last_take.dir} (${s.last_take.termination || s.last_take.error})` : '');
      if (live.error) recordInfo.textContent = live.error;
      document.getElementById('cpu').textContent = `console CPU ${(100 * s.cpu_s / s.wall_s).toFixed(0)}% avg`;
    } catch (e) { live.error = e.message; }
  }

  return {
    show() {
      if (active) return;
      active = true;
      live.tiles.forEach((_, c) => refreshTile(c));
      refreshStatus();
      statusTimer = setInterval(refreshStatus, 1000);
    },
    hide() { active = false; clearInterval(statusTimer); },
  };
}
