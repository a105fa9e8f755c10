// A picture of a plan in the viewer: start the service (or use FM2COVER_URL), load a
// request into the page as a paste would, plan it, and save a PNG.
//
//   node tests/browser/screenshot.mjs <request.json> <out.png> [--view V] [--pick N[/M]]
//
// --view: map (the map panel with its legend, the default), fleet (the map and the
// fleet's timeline; the default for a fleet plan), views (map, timeline and
// profile) or page (the whole page). --pick: a fleet's vehicle N, or its sortie M,
// picked on the timeline before the picture. FM2COVER_BIN and CHROMIUM as for
// viewer.test.mjs; FM2COVER_VIEWER_DIR serves the page's files from a directory.

import { mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, resolve } from 'node:path';
import { findBinary, launchBrowser, startService, stopService, viewerFromDisk } from './service.mjs';

function args(argv) {
  const [request, png, ...rest] = argv;
  if (!request || !png) {
    throw new Error('usage: node tests/browser/screenshot.mjs <request.json> <out.png> [--view map|fleet|views|page] [--pick N[/M]]');
  }
  const opts = { request: resolve(request), png: resolve(png), view: null, pick: null };
  for (let i = 0; i < rest.length; i += 2) {
    if (rest[i] === '--view' && ['map', 'fleet', 'views', 'page'].includes(rest[i + 1])) opts.view = rest[i + 1];
    else if (rest[i] === '--pick' && /^\d+(\/\d+)?$/.test(rest[i + 1] || '')) opts.pick = rest[i + 1];
    else throw new Error(`unknown option ${rest[i]} ${rest[i + 1] || ''}`);
  }
  return opts;
}

/** The box around the named elements, in the page's coordinates (not the window's). */
function clipOf(page, selectors) {
  return page.evaluate((selectors) => {
    const boxes = selectors.map((s) => document.querySelector(s)).filter((e) => e && !e.hidden)
      .map((e) => e.getBoundingClientRect());
    const x = Math.min(...boxes.map((b) => b.left)), y = Math.min(...boxes.map((b) => b.top));
    const r = Math.max(...boxes.map((b) => b.right)), bottom = Math.max(...boxes.map((b) => b.bottom));
    return { x: x + window.scrollX, y: y + window.scrollY, width: r - x, height: bottom - y };
  }, selectors);
}

async function picture(base, opts) {
  const profile = mkdtempSync(join(tmpdir(), 'fm2cover-chromium-'));
  const context = await launchBrowser(profile);
  try {
    const page = context.pages()[0] || (await context.newPage());
    page.setDefaultTimeout(60_000);
    await viewerFromDisk(page, base);
    await page.goto(`${base}/`);
    await page.waitForFunction(() => document.body.dataset.state === 'ready');
    await page.click('#toggle-paste');
    await page.fill('#paste-text', readFileSync(opts.request, 'utf8'));
    await page.click('#paste-apply');
    await page.waitForFunction(() => ['ready', 'error'].includes(document.body.dataset.state)
      && document.getElementById('scenario-note').textContent === 'A pasted request.' || document.body.dataset.state === 'error');
    await page.click('#plan');
    await page.waitForFunction(() => ['done', 'error'].includes(document.body.dataset.state), null, { timeout: 300_000 });
    if (await page.evaluate(() => document.body.dataset.state) === 'error') {
      throw new Error(`the plan failed: ${(await page.textContent('#error')).trim()}`);
    }
    const fleet = !(await page.isHidden('#fleet-panel'));
    if (opts.pick) {
      const [n, m] = opts.pick.split('/');
      await page.click(m ? `#fleet-timeline .tl-bar[data-vehicle="${n}"][data-sortie="${m}"]`
        : `#fleet-timeline .tl-row[data-vehicle="${n}"] .tl-label`);
    }
    await page.mouse.move(0, 0);
    const view = opts.view || (fleet ? 'fleet' : 'map');
    const selectors = { map: ['.map-panel'], fleet: ['.map-panel', '#fleet-panel'], views: ['.views'] }[view];
    if (view === 'page') await page.screenshot({ path: opts.png, fullPage: true });
    else await page.screenshot({ path: opts.png, fullPage: true, clip: await clipOf(page, selectors) });
    return `${(await page.textContent('#status')).trim()}`;
  } finally {
    await context.close().catch(() => {});
    rmSync(profile, { recursive: true, force: true });
  }
}

async function main() {
  const opts = args(process.argv.slice(2));
  if (process.env.FM2COVER_URL) return picture(process.env.FM2COVER_URL.replace(/\/$/, ''), opts);
  const service = startService(findBinary());
  try {
    return await picture(await service.ready, opts);
  } finally {
    await stopService(service.child);
  }
}

main().then((status) => {
  console.log(`${status}\nsaved ${args(process.argv.slice(2)).png}`);
  process.exit(0);
}, (e) => {
  console.log(e.stack || String(e));
  process.exit(1);
});
