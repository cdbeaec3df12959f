// Load: 8 cameras replayed at 25 fps while the page shows them at its default refresh (10 Hz,
// 240 px tiles): the console's own CPU time with the page closed and open, and the recorder's
// drops over a take (MVCAP_LOAD_SECONDS, default 10 s; MVCAP_LOAD_CODEC picks --codec) recorded first with the page closed
// (through the API from node), then with it open, at the same machine load, with the console's
// CPU seconds per frame of each take (replay, encoding and page together: load-independent).
// Prints the figures; asserts that both takes are consistent and, when the machine is quiet
// (1-minute load average below the number of cores), that nothing dropped with the page open.
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { check, out, sleep, testdata, withConsole, kPageLoadTimeoutMs } from './harness.mjs';

const kWindowMs = 15000;
const kRecordSeconds = Number(process.env.MVCAP_LOAD_SECONDS || 10);
const recordDir = path.join(out, 'load_records');
fs.rmSync(recordDir, { recursive: true, force: true });
fs.mkdirSync(recordDir, { recursive: true });

function cpuSeconds(pid) {
  const fields = fs.readFileSync(`/proc/${pid}/stat`, 'utf8').split(') ')[1].split(' ');
  return (Number(fields[11]) + Number(fields[12])) / 100;  // utime + stime, clock ticks at 100 Hz
}

// CPU seconds of the browser: every live descendant of this node process but the console.
function browserCpuSeconds(consolePid) {
  const parent = new Map();
  const cpu = new Map();
  for (const name of fs.readdirSync('/proc')) {
    if (!/^[0-9]+$/.test(name)) continue;
    try {
      const fields = fs.readFileSync(`/proc/${name}/stat`, 'utf8').split(') ')[1].split(' ');
      parent.set(Number(name), Number(fields[1]));
      cpu.set(Number(name), (Number(fields[11]) + Number(fields[12])) / 100);
    } catch (e) { /* exited meanwhile */ }
  }
  let total = 0;
  for (const [pid, seconds] of cpu) {
    if (pid === consolePid) continue;
    for (let p = parent.get(pid); p > 1; p = parent.get(p)) {
      if (p === consolePid) break;
      if (p === process.pid) { total += seconds; break; }
    }
  }
  return total;
}

async function cpuShare(pid) {
  const c0 = cpuSeconds(pid);
  const t0 = Date.now();
  await sleep(kWindowMs);
  return (cpuSeconds(pid) - c0) / ((Date.now() - t0) / 1000);
}

// Records a take through the API without a page (node's fetch, the token in a header) and
// resolves to its last_take status.
async function recordWithoutPage(c, name) {
  const headers = { 'X-Mvcap-Token': c.token };
  const cpu0 = cpuSeconds(c.proc.pid);
  await fetch(`${c.origin}/api/live/record`, { method: 'POST', headers, body: JSON.stringify({ name, seconds: kRecordSeconds }) });
  for (;;) {
    await sleep(500);
    const s = await (await fetch(`${c.origin}/api/live/status`, { headers })).json();
    if (!s.recording.active && s.last_take && s.last_take.name === name)
      return { ...s.last_take, cpu_s: cpuSeconds(c.proc.pid) - cpu0 };
  }
}

// The console's CPU over the take per frame the cameras delivered (written or dropped).
function cpuPerFrame(take) {
  const frames = take.cameras.reduce((a, cam) => a + cam.written + cam.dropped, 0);
  return `${(1000 * take.cpu_s / frames).toFixed(2)} ms CPU per frame (${take.cpu_s.toFixed(1)} s over ${take.wall_s.toFixed(1)} s: ` +
         `${(100 * take.cpu_s / take.wall_s).toFixed(0)}% of a core)`;
}

function drops(take) {
  return `${take.cameras.reduce((a, cam) => a + cam.dropped, 0)} dropped of ${kRecordSeconds * 25 * 8} ` +
         `(${take.cameras.map((cam) => `${cam.name} ${cam.dropped}`).join(', ')})`;
}

const codec = process.env.MVCAP_LOAD_CODEC ? ['--codec', process.env.MVCAP_LOAD_CODEC] : [];
await withConsole(['--camera', `take:${testdata}/performance`, '--record-dir', recordDir, ...codec], async ({ page, console: c }) => {
  const loadBefore = os.loadavg()[0];
  await sleep(3000);
  const closed = await cpuShare(c.proc.pid);
  const closedTake = await recordWithoutPage(c, 'load_closed');
  const loadClosed = os.loadavg()[0];
  console.log(`FIGURES: page closed: recorder over ${kRecordSeconds} s: ${drops(closedTake)}; ${cpuPerFrame(closedTake)}; load average ${loadClosed.toFixed(1)}`);
  await page.goto(c.url, { timeout: kPageLoadTimeoutMs });
  await page.waitForFunction(() => window.mvcap && window.mvcap.ready, null, { polling: 500, timeout: 180000 });
  const shown0 = await page.evaluate(() => window.mvcap.live.shown.reduce((a, b) => a + b, 0));
  const browser0 = browserCpuSeconds(c.proc.pid);
  const tBrowser0 = Date.now();
  const open = await cpuShare(c.proc.pid);
  const browserShare = (browserCpuSeconds(c.proc.pid) - browser0) / ((Date.now() - tBrowser0) / 1000);
  const shown1 = await page.evaluate(() => window.mvcap.live.shown.reduce((a, b) => a + b, 0));
  const tileRate = (shown1 - shown0) / 8 / (kWindowMs / 1000);
  console.log(`FIGURES: console CPU ${(100 * closed).toFixed(0)}% of a core with the page closed, ${(100 * open).toFixed(0)}% with it open (tiles refreshed ${tileRate.toFixed(1)} Hz each); headless Chromium showing the page ${(100 * browserShare).toFixed(0)}% of a core`);
  // Recording through the API from the page (the live test drives the buttons).
  const cpuOpen0 = cpuSeconds(c.proc.pid);
  const browserTake0 = browserCpuSeconds(c.proc.pid);
  await page.evaluate((s) => fetch(`/api/live/record?token=${new URLSearchParams(location.search).get('token')}`,
    { method: 'POST', body: JSON.stringify({ name: 'load', seconds: s }) }), kRecordSeconds);
  await page.waitForFunction(() => {
    const s = window.mvcap.live.status;
    return s && !s.recording.active && s.last_take && s.last_take.name === 'load';
  }, null, { polling: 500, timeout: 120000 });
  const last = { ...(await page.evaluate(() => window.mvcap.live.status.last_take)), cpu_s: cpuSeconds(c.proc.pid) - cpuOpen0 };
  const browserTake = browserCpuSeconds(c.proc.pid) - browserTake0;
  const dropped = last.cameras.reduce((a, cam) => a + cam.dropped, 0);
  const loadAfter = os.loadavg()[0];
  console.log(`FIGURES: console CPU ${(100 * closed).toFixed(0)}% of a core with the page closed, ${(100 * open).toFixed(0)}% with it open ` +
              `(tiles refreshed ${tileRate.toFixed(1)} Hz each); recorder over ${kRecordSeconds} s: page closed ${drops(closedTake)}, ` +
              `page open ${drops(last)}; console CPU per frame: page closed ${cpuPerFrame(closedTake)}, page open ${cpuPerFrame(last)}, Chromium meanwhile ${(100 * browserTake / last.wall_s).toFixed(0)}% of a core; codec ${process.env.MVCAP_LOAD_CODEC || 'default'}; load average ${loadBefore.toFixed(1)} -> ${loadClosed.toFixed(1)} -> ${loadAfter.toFixed(1)} on ${os.cpus().length} cores`);
  for (const take of [closedTake, last])
    for (const cam of take.cameras) check(cam.written + cam.dropped === kRecordSeconds * 25, `${take.name} ${cam.name}: written + dropped = ${kRecordSeconds * 25}`);
  if (Math.max(loadBefore, loadAfter) < os.cpus().length) check(dropped === 0, 'no drops on the quiet machine');
  else console.log(`not judging drops: the machine is loaded (load average ${loadAfter.toFixed(1)})`);
});
