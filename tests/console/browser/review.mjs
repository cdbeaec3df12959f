// Review view: the demo-layout results of the fixture's performance; step frames.
import path from 'node:path';
import { check, ensureResults, out, testdata, withConsole, kPageLoadTimeoutMs } from './harness.mjs';

const results = ensureResults(5);

await withConsole(['--take', results, '--rig', `${testdata}/rig.yaml`], async ({ page, console: c }) => {
  await page.goto(`${c.url}#review`, { timeout: kPageLoadTimeoutMs });
  await page.waitForFunction(() => window.mvcap && window.mvcap.review && window.mvcap.review.shownIndex === 0, null, { polling: 200 });
  const first = await page.evaluate(() => window.mvcap.review);
  check(first.info.cameras === 8 && first.info.frames === 5, `review of ${first.info.cameras} cameras x ${first.info.frames} frames`);
  check(first.loaded === 8, `${first.loaded} camera images with the outline and skeleton`);
  check(first.templateVertices > 0, `template in 3D (${first.templateVertices} vertices)`);
  check(first.scanVertices > 0, `animated scan in 3D (${first.scanVertices} vertices)`);
  const tile = page.locator('#view-review .tile img').first();
  const before = await tile.screenshot();
  await page.screenshot({ path: path.join(out, 'review.png') });
  for (let i = 1; i <= 2; ++i) {
    await page.click('#review-next');
    await page.waitForFunction((k) => window.mvcap.review.shownIndex === k, i, { polling: 200 });
    const r = await page.evaluate(() => window.mvcap.review);
    check(r.frame === i && r.loaded === 8, `stepped to frame ${r.frame}, 8 images`);
  }
  const after = await tile.screenshot();
  check(!before.equals(after), 'the camera image changed between frames 0 and 2');
  await page.click('#review-prev');
  await page.waitForFunction(() => window.mvcap.review.shownIndex === 1, null, { polling: 200 });
  check(true, 'stepped back to frame 1');
});
