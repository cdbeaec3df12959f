// Live view faults: a copy of the fixture's take with cam05's timestamps 4 ms late (a skewed rig)
// whose cam03 video is removed once the page shows it (the replay plays the open file to the
// take's end, then cannot reopen it: the camera stops, as an unplugged one does). The stopped tile turns red (its
// border's computed colour) and says STOPPED; cam05's tile shows the skew computed from the
// replayed timestamps (6/7 of the delay after the mean time of the 7 cameras still delivering);
// the others stay green.
import fs from 'node:fs';
import path from 'node:path';
import { check, out, testdata, withConsole, kPageLoadTimeoutMs } from './harness.mjs';

const kDelayNs = 4000000;
const kRed = 'rgb(238, 51, 51)';  // .tile.stopped in console/web/style.css

const take = path.join(out, 'faults_take');
fs.rmSync(take, { recursive: true, force: true });
fs.cpSync(path.join(testdata, 'performance'), take, { recursive: true });
const csv = path.join(take, 'timestamps', 'cam05.csv');
const [header, ...rows] = fs.readFileSync(csv, 'utf8').trim().split('\n');
fs.writeFileSync(csv, [header, ...rows.map((r) => { const [f, t] = r.split(','); return `${f},${Number(t) + kDelayNs}`; })].join('\n') + '\n');

await withConsole(['--camera', `take:${take}`, '--record-dir', path.join(out, 'faults_records')], async ({ page, console: c }) => {
  await page.goto(c.url, { timeout: kPageLoadTimeoutMs });
  await page.waitForFunction(() => window.mvcap && window.mvcap.ready, null, { polling: 500, timeout: 150000 });
  await page.waitForFunction(() => window.mvcap.live.shown[3] >= 1, null, { polling: 200, timeout: kPageLoadTimeoutMs });
  fs.rmSync(path.join(take, 'cam03.avi'));
  await page.waitForFunction(() => {
    const s = window.mvcap.live.status;
    return s && s.cameras[3].stopped && s.cameras[5].offset_ms !== 0;
  }, null, { polling: 250, timeout: 90000 });
  // cam05's offset is 6/7 of the delay in a frameset of the 7 cameras still delivering; on a
  // loaded machine some framesets are emitted without a late camera (fewer in the mean), so
  // wait for a complete one on the tile.
  const expected = (kDelayNs / 1e6 * 6 / 7).toFixed(2);
  await page.waitForFunction((e) => document.querySelectorAll('.tile .stats')[5].textContent.includes(`skew ${e} ms`),
    expected, { polling: 100, timeout: 90000 }).catch(() => {});
  const tiles = await page.evaluate(() => [...document.querySelectorAll('.tile')].map((t) => ({
    stopped: t.classList.contains('stopped'), border: getComputedStyle(t).borderTopColor,
    text: t.querySelector('.stats').textContent })));
  check(tiles.length === 8, '8 tiles');
  tiles.forEach((t, i) => {
    if (i === 3) {
      check(t.stopped && t.border === kRed, `cam03 stopped and red (${t.border})`);
      check(t.text.includes('STOPPED'), `cam03 says STOPPED: ${JSON.stringify(t.text)}`);
    } else {
      check(!t.stopped && t.border !== kRed, `cam0${i} not red (${t.border})`);
    }
  });
  // If no complete frameset came in time (the replay starved: 10 fps at load 28), the offset is
  // still that of a frameset of n cameras, 2 <= n <= 7: the delay times (1 - 1/n).
  const shown = Number((tiles[5].text.match(/skew (-?[0-9.]+) ms/) || [])[1]);
  const fractions = [2, 3, 4, 5, 6, 7].map((n) => (kDelayNs / 1e6 * (1 - 1 / n)).toFixed(2));
  if (!tiles[5].text.includes(`skew ${expected} ms`)) console.log(`no complete frameset shown in time; cam05 shows ${shown} ms`);
  check(fractions.includes(shown.toFixed(2)), `cam05 shows the skew of a frameset (${shown} ms; ${expected} ms for all 7): ${JSON.stringify(tiles[5].text)}`);
  // The rig's skew (spread of the offsets): the delay when cam05 and another camera last met
  // in complete framesets; polled for the same reason.
  await page.waitForFunction((d) => Math.abs(window.mvcap.live.status.skew_ms - d) < 1e-3, kDelayNs / 1e6,
    { polling: 100, timeout: 90000 }).catch(() => {});
  const status = await page.evaluate(() => window.mvcap.live.status);
  if (Math.abs(status.skew_ms - kDelayNs / 1e6) >= 1e-3) {
    // Offsets from framesets of different sizes: the spread is at least cam05's own offset.
    console.log(`no complete framesets for the rig's skew in time: ${status.skew_ms} ms`);
    check(status.skew_ms >= status.cameras[5].offset_ms - 1e-3 && status.cameras[5].offset_ms > 0,
          `rig skew ${status.skew_ms} ms >= cam05's offset ${status.cameras[5].offset_ms} ms`);
  } else {
    check(true, `rig skew ${status.skew_ms} ms`);
  }
  await page.screenshot({ path: path.join(out, 'live_faults.png') });
});
