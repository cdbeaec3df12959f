// Calibration view: the fixture's calibration take replayed as the live rig; coverage for all
// 8 cameras, frames accepted, co-observations.
import fs from 'node:fs';
import path from 'node:path';
import { check, out, testdata, withConsole, kPageLoadTimeoutMs } from './harness.mjs';

// Cells with corners per camera before the test is satisfied: the waved part of the take moves
// the board through most of every image; 3 of 48 cells is far below that but proves the
// detections reach the page.
const kMinCells = 3;
const recordDir = path.join(out, 'calibration_records');
fs.mkdirSync(recordDir, { recursive: true });

await withConsole(['--camera', `take:${testdata}/calibration`, '--board', `${testdata}/board.yaml`,
                   '--record-dir', recordDir], async ({ page, console: c }) => {
  await page.goto(`${c.url}#calibration`, { timeout: kPageLoadTimeoutMs });
  await page.waitForFunction((k) => {
    const s = window.mvcap.calibration && window.mvcap.calibration.status;
    return s && s.cameras.length === 8 && s.cameras.every((cam) => cam.cells.flat().filter((n) => n > 0).length >= k);
  }, kMinCells, { polling: 500, timeout: 120000 });
  const s = await page.evaluate(() => window.mvcap.calibration.status);
  for (const cam of s.cameras) {
    const cells = cam.cells.flat().filter((n) => n > 0).length;
    check(cam.accepted > 0 && cells >= kMinCells, `${cam.name}: ${cam.accepted} of ${cam.processed} frames accepted, ${cells} cells covered`);
    const tilts = cam.tilt_deg.flat().filter((t) => t >= 0);
    check(tilts.every((t) => t <= 90), `${cam.name}: board tilts within 0-90 degrees`);
  }
  check(s.pairs.some((p) => p.co_observations > 0), 'some camera pairs co-observed the board');
  await page.screenshot({ path: path.join(out, 'calibration.png') });
});
