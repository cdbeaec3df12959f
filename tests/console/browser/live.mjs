// Live view: 8 tiles from a take: rig at the recorded 25 fps; record 5 s and check the take.
import fs from 'node:fs';
import path from 'node:path';
import { execFileSync } from 'node:child_process';
import { check, out, sleep, testdata, withConsole, kPageLoadTimeoutMs } from './harness.mjs';

const kFps = 25;
// The status counts frames over 1 s intervals: one frame more or less per interval is 4%, a
// replay thread delayed by the shared machine a few more; 15% flags a rig that is not paced.
const kFpsTolerance = 0.15;
const kRecordSeconds = 5;

const recordDir = path.join(out, 'live_records');
fs.rmSync(recordDir, { recursive: true, force: true });
fs.mkdirSync(recordDir, { recursive: true });

await withConsole(['--camera', `take:${testdata}/performance`, '--record-dir', recordDir], async ({ page, console: c }) => {
  await page.goto(c.url, { timeout: kPageLoadTimeoutMs });
  await page.waitForFunction(() => window.mvcap && window.mvcap.ready, null, { polling: 500, timeout: 150000 });
  check(await page.locator('.tile').count() === 8, '8 live tiles');
  await page.waitForFunction(() => window.mvcap.live.shown.every((n) => n >= 3), null, { polling: 200, timeout: 60000 });
  check(true, 'every tile shows frames');
  // The page refreshes its tiles at 5 Hz (its own choice); the rig's rate is the session's.
  await page.selectOption('#live-rate', '5');
  const samples = [];
  for (let i = 0; i < 4; ++i) {
    await sleep(1100);
    samples.push(await page.evaluate(() => window.mvcap.live.status.cameras.map((c) => c.fps)));
  }
  const names = await page.evaluate(() => window.mvcap.live.status.cameras.map((c) => c.name));
  names.forEach((name, c) => {
    const fps = samples.map((s) => s[c]).reduce((a, b) => a + b, 0) / samples.length;
    check(Math.abs(fps - kFps) <= kFpsTolerance * kFps, `${name}: ${fps.toFixed(2)} fps near ${kFps}`);
  });
  await page.screenshot({ path: path.join(out, 'live.png') });

  await page.fill('#take-name', 'take_e2e');
  await page.fill('#take-seconds', String(kRecordSeconds));
  await page.click('#record');
  await page.waitForFunction(() => window.mvcap.live.status && window.mvcap.live.status.recording.active, null, { polling: 200, timeout: 10000 });
  check(true, 'recording started');
  await page.waitForFunction(() => {
    const s = window.mvcap.live.status;
    return s && !s.recording.active && s.last_take && s.last_take.name === 'take_e2e';
  }, null, { polling: 200, timeout: 30000 });
  const last = await page.evaluate(() => window.mvcap.live.status.last_take);
  check(last.ok, `take recorded: ${last.termination} ${last.error || ''}`);

  const dir = path.join(recordDir, 'take_e2e');
  const take = JSON.parse(fs.readFileSync(path.join(dir, 'take.json'), 'utf8'));
  const frames = kRecordSeconds * kFps;
  check(take.cameras.length === 8, 'take.json lists 8 cameras');
  check(take.frame_count === frames, `take.json frame_count ${take.frame_count} = ${frames}`);
  for (const cam of take.cameras) {
    check(cam.frames + cam.dropped === frames, `${cam.name}: frames ${cam.frames} + dropped ${cam.dropped} = ${frames}`);
    const rows = fs.readFileSync(path.join(dir, 'timestamps', `${cam.name}.csv`), 'utf8').trim().split('\n').slice(1);
    check(rows.length === cam.frames, `${cam.name}: ${rows.length} timestamps`);
    const ts = rows.map((r) => Number(r.split(',')[1]));
    const steps = ts.slice(1).map((t, i) => t - ts[i]);
    check(steps.every((d) => d > 0), `${cam.name}: timestamps increase`);
    const packets = execFileSync('ffprobe', ['-v', 'error', '-select_streams', 'v:0', '-count_packets',
      '-show_entries', 'stream=nb_read_packets', '-of', 'csv=p=0', path.join(dir, cam.video)]).toString().trim();
    check(Number(packets) === cam.frames, `${cam.name}: ${packets} frames in ${cam.video}`);
  }
});
