// Marker placement: add, move and delete a pair by clicking; each edit changes the deformed
// scan; save writes markers.json, which mvcap animate --markers reads.
import fs from 'node:fs';
import path from 'node:path';
import { spawnSync } from 'node:child_process';
import { bin, check, ensureResults, out, testdata, withConsole, kPageLoadTimeoutMs } from './harness.mjs';

const results = ensureResults(5);
const saveDir = path.join(out, 'markers_save');
fs.rmSync(saveDir, { recursive: true, force: true });
fs.mkdirSync(saveDir, { recursive: true });

async function editAndWait(page, action) {
  const edits = await page.evaluate(() => window.mvcap.markers.edits || 0);
  await action();
  await page.waitForFunction((n) => (window.mvcap.markers.edits || 0) > n && !window.mvcap.markers.busy, edits, { polling: 200, timeout: 120000 });
  return page.evaluate(() => ({ ...window.mvcap.markers, screenOf: undefined }));
}

await withConsole(['--take', results, '--rig', `${testdata}/rig.yaml`, '--scan', `${testdata}/bodies/scan.ply`,
                   '--template-skin', `${testdata}/bodies/template.json`, '--record-dir', saveDir], async ({ page, console: c }) => {
  await page.goto(`${c.url}#markers`, { timeout: kPageLoadTimeoutMs });
  await page.waitForFunction(() => window.mvcap.markers && window.mvcap.markers.ready, null, { polling: 200, timeout: 120000 });
  const start = await page.evaluate(() => ({ ...window.mvcap.markers, screenOf: undefined }));
  check(start.count >= 4, `${start.count} automatic marker pairs, scan of ${start.scanVertices} vertices`);

  // Add: click a template vertex on the torso that is no marker (vertex chosen by the page's own projection).
  const state = await page.evaluate(() => fetch(`/api/markers/state?token=${new URLSearchParams(location.search).get('token')}`).then((r) => r.json()));
  const used = new Set(state.markers.map((m) => m.template));
  let target = null;
  for (let v = 0; v < start.templateVertices && !target; v += 37) {
    if (used.has(v)) continue;
    const p = await page.evaluate((k) => window.mvcap.markers.screenOf('template', k), v);
    const hit = await page.evaluate(({ x, y }) => document.elementFromPoint(x, y)?.id, p);
    if (hit === 'markers-edit') target = p;
  }
  const added = await editAndWait(page, () => page.mouse.click(target.x, target.y));
  check(added.count === start.count + 1 && !added.error, `click on the template added a pair (${added.count})`);
  check(added.deformedSum !== start.deformedSum, 'the deformed scan changed');
  await page.screenshot({ path: path.join(out, 'markers.png') });  // with the edit's cost shown
  console.log(`edit: ${added.lastEdit.total_ms.toFixed(0)} ms on the server (precompute ${added.lastEdit.precompute_s.toFixed(2)} s, solve ${added.lastEdit.solve_ms.toFixed(0)} ms), ${added.editMs.toFixed(0)} ms to the page`);

  // Move: with the new pair selected, click the scan.
  const after = await page.evaluate(() => fetch(`/api/markers/state?token=${new URLSearchParams(location.search).get('token')}`).then((r) => r.json()));
  const newPair = after.markers[after.markers.length - 1];
  const onScan = await page.evaluate((k) => window.mvcap.markers.screenOf('scan', k), (newPair.scan + 500) % start.scanVertices);
  const moved = await editAndWait(page, () => page.mouse.click(onScan.x, onScan.y));
  const afterMove = await page.evaluate(() => fetch(`/api/markers/state?token=${new URLSearchParams(location.search).get('token')}`).then((r) => r.json()));
  check(!moved.error && afterMove.markers[afterMove.markers.length - 1].scan !== newPair.scan, `click on the scan moved the pair's scan vertex ${newPair.scan} -> ${afterMove.markers[afterMove.markers.length - 1].scan}`);
  check(moved.deformedSum !== added.deformedSum, 'the deformed scan changed again');

  // Delete the selected pair.
  const deleted = await editAndWait(page, () => page.click('#marker-delete'));
  check(deleted.count === start.count && !deleted.error, `delete removed the pair (${deleted.count})`);

  // Add again, save, and let mvcap animate read the file.
  await editAndWait(page, () => page.mouse.click(target.x, target.y));
  const saved = await editAndWait(page, () => page.click('#markers-save'));
  const file = path.join(saveDir, 'markers.json');
  check(saved.saved === file && fs.existsSync(file), `saved ${file}`);
  const markers = JSON.parse(fs.readFileSync(file, 'utf8')).markers;
  check(markers.length === start.count + 1, `markers.json holds ${markers.length} pairs`);
  const r = spawnSync(bin, ['animate', '--scan', `${testdata}/bodies/scan.ply`, '--template-seq', path.join(results, 'tracking', 'template_mesh'),
    '--markers', file, '--frames', '0:2', '--out', path.join(saveDir, 'animated'), '--format', 'ply'], { encoding: 'utf8' });
  check(r.status === 0, `mvcap animate --markers reads it (${r.status}: ${r.stderr.trim().split('\n').pop()})`);
});
