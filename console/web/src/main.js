import { getJson } from './api.js';
import { state } from './state.js';
import { createLiveView } from './live.js';
import { createReviewView } from './review.js';
import { createCalibrationView } from './calibration.js';
import { createMarkersView } from './markers.js';

const factories = { live: createLiveView, review: createReviewView, calibration: createCalibrationView, markers: createMarkersView };

async function main() {
  const info = await getJson('/api/info');
  state.info = info;
  const views = {};
  for (const [name, make] of Object.entries(factories))
    views[name] = make(document.getElementById(`view-${name}`), info);
  const buttons = document.querySelectorAll('#tabs button');
  function select(name) {
    for (const b of buttons) b.classList.toggle('active', b.dataset.view === name);
    for (const section of document.querySelectorAll('.view'))
      section.classList.toggle('active', section.id === `view-${name}`);
    for (const [n, v] of Object.entries(views)) if (n === name) v.show(); else v.hide();
    state.view = name;
    history.replaceState(null, '', `?token=${encodeURIComponent(new URLSearchParams(location.search).get('token'))}#${name}`);
  }
  for (const b of buttons) b.addEventListener('click', () => select(b.dataset.view));
  select((location.hash || '#live').slice(1));
  state.ready = true;
}

main().catch((e) => {
  state.error = e.message;
  document.body.append(Object.assign(document.createElement('p'), { className: 'error', textContent: e.message }));
});
