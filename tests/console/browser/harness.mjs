// Shared by the console's browser tests: starts `mvcap console` on a free port, reads the URL it
// prints, and opens it in Debian's headless Chromium through playwright-core (no browser
// download). Exits 77 (ctest: skipped) with a message when chromium or playwright-core is absent.
import { spawn, spawnSync } from 'node:child_process';
import { createRequire } from 'node:module';
import fs from 'node:fs';
import path from 'node:path';

export const bin = process.env.MVCAP_BIN;
export const testdata = process.env.MVCAP_TESTDATA_DIR;
export const out = process.env.MVCAP_TEST_OUT || '/tmp/mvcap_console_test';

export function skip(message) {
  console.log(`skipped: ${message}`);
  process.exit(77);
}

export function loadChromium() {
  const chromiumPath = process.env.MVCAP_CHROMIUM || '/usr/bin/chromium';
  if (!fs.existsSync(chromiumPath)) skip(`${chromiumPath} not found`);
  let playwright;
  try {
    playwright = createRequire(path.join(process.env.MVCAP_NODE_MODULES || '.', 'x.js'))('playwright-core');
  } catch (e) {
    skip(`playwright-core not found (${e.message})`);
  }
  return { chromium: playwright.chromium, chromiumPath };
}

export function fail(message) {
  console.error(`FAIL: ${message}`);
  process.exitCode = 1;
  throw new Error(message);
}

export function check(condition, message) {
  if (!condition) fail(message);
  console.log(`ok: ${message}`);
}

/// Starts the console with `args`; resolves to {proc, url, origin} once it printed its URL.
export function startConsole(args) {
  return new Promise((resolve, reject) => {
    const proc = spawn(bin, ['console', '--port', '0', ...args], { stdio: ['ignore', 'pipe', 'pipe'] });
    let stdout = '';
    let stderr = '';
    const timer = setTimeout(() => reject(new Error(`console did not start: ${stderr}`)), 60000);
    proc.stdout.on('data', (d) => {
      stdout += d;
      const m = stdout.match(/open (http:\/\/\S+)\r?\n/);
      if (m) {
        clearTimeout(timer);
        const url = new URL(m[1]);
        resolve({ proc, url: m[1], origin: url.origin, token: url.searchParams.get('token'), stderr: () => stderr });
      }
    });
    proc.stderr.on('data', (d) => { stderr += d; });
    proc.on('exit', (code) => reject(new Error(`console exited ${code}: ${stderr}`)));
  });
}

export async function stopConsole(c) {
  if (!c || c.proc.exitCode !== null) return;
  const exited = new Promise((r) => c.proc.once('exit', r));
  c.proc.kill('SIGTERM');
  await Promise.race([exited, new Promise((r) => setTimeout(r, 10000))]);
}

// Chromium's start-up on a loaded 2-core machine (load average 20-30) was measured past
// playwright's default 30 s launch timeout; allow 3 minutes, and one more try after a failed
// start (a launch that timed out leaves no browser behind).
const kLaunchTimeoutMs = 180000;
// The page's first load (the bundled three.js parsed, WebGL on SwiftShader) took over 90 s at
// load average 44 on 2 cores.
export const kPageLoadTimeoutMs = 240000;

async function launchChromium(chromium, chromiumPath) {
  const options = { executablePath: chromiumPath, args: ['--no-sandbox', '--enable-unsafe-swiftshader'], timeout: kLaunchTimeoutMs };
  try {
    return await chromium.launch(options);
  } catch (e) {
    console.error(`chromium did not start (${e.message.split('\n')[0]}); trying once more`);
    return chromium.launch(options);
  }
}

/// Runs `body({browser, page, console})` against a console started with `args`, always cleaning up.
export async function withConsole(args, body) {
  const { chromium, chromiumPath } = loadChromium();
  fs.mkdirSync(out, { recursive: true });
  let c = null;
  let browser = null;
  let page = null;
  try {
    c = await startConsole(args);
    browser = await launchChromium(chromium, chromiumPath);
    // bypassCSP: playwright's polling waitForFunction evaluates strings, which the page's CSP forbids.
    const context = await browser.newContext({ viewport: { width: 1280, height: 800 }, bypassCSP: true });
    page = await context.newPage();
    page.setDefaultTimeout(60000);
    page.on('pageerror', (e) => console.error(`page error: ${e.message}`));
    page.on('response', (r) => { if (r.status() >= 400) console.error(`page got ${r.status()}: ${r.url()}`); });
    await body({ browser, page, console: c });
  } catch (e) {
    console.error(e.stack || e.message);
    if (page) console.error(`page state: ${await page.evaluate(() => JSON.stringify({ ready: window.mvcap && window.mvcap.ready, error: window.mvcap && window.mvcap.error, view: window.mvcap && window.mvcap.view })).catch((x) => x.message)}`);
    if (c) console.error(c.stderr().slice(-2000));
    process.exitCode = 1;
  } finally {
    if (browser) await browser.close();
    await stopConsole(c);
  }
}

export const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

/// A small results folder with the layout `mvcap demo` writes (tracking/, animation/): the first
/// `frames` frames of the fixture's performance tracked with the ground-truth rig, and the scan
/// animated by them. Made once per build folder.
export function ensureResults(frames = 5) {
  const dir = path.join(out, `results_${frames}`);
  if (fs.existsSync(path.join(dir, 'animation', 'report.json'))) return dir;
  fs.rmSync(dir, { recursive: true, force: true });
  fs.mkdirSync(dir, { recursive: true });
  const run = (args) => {
    const r = spawnSync(bin, args, { encoding: 'utf8' });
    if (r.status !== 0) throw new Error(`mvcap ${args[0]} failed: ${r.stderr.slice(-1000)}`);
  };
  run(['track', '--take', `${testdata}/performance`, '--rig', `${testdata}/rig.yaml`, '--template',
       `${testdata}/bodies/template.json`, '--max-frames', String(frames), '--no-adapt-shape',
       '--out', path.join(dir, 'tracking')]);
  run(['animate', '--scan', `${testdata}/bodies/scan.ply`, '--template-seq', path.join(dir, 'tracking', 'template_mesh'),
       '--template-skin', `${testdata}/bodies/template.json`, '--out', path.join(dir, 'animation'), '--format', 'glb']);
  return dir;
}
