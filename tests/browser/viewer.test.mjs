// The viewer in a real browser: start the service, load the page in Debian's
// headless chromium (through playwright-core), plan the built-in example, and check
// what the page draws and shows against the API's own answer.
//
//   node tests/browser/viewer.test.mjs
//
// FM2COVER_BIN: the service binary (default: $CARGO_TARGET_DIR or target, then
// debug/fm2cover, then release/fm2cover). CHROMIUM: the browser (/usr/bin/chromium).
// BROWSER_OUT: where screenshots go (target/browser). Ends with a PASS or FAIL line;
// the exit status is 0 only on PASS.

import { spawn } from 'node:child_process';
import { existsSync, mkdirSync, mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { dirname, join, resolve } from 'node:path';
import { createInterface } from 'node:readline';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

const started = Date.now();
const root = resolve(dirname(fileURLToPath(import.meta.url)), '..', '..');
const out = resolve(process.env.BROWSER_OUT || join(root, 'target', 'browser'));
const TIMEOUT_MS = 60_000;
let serviceChild = null; // stopped on every way out, the time-out included

function findBinary() {
  if (process.env.FM2COVER_BIN) {
    const bin = resolve(process.env.FM2COVER_BIN);
    if (!existsSync(bin)) throw new Error(`FM2COVER_BIN=${bin} does not exist`);
    return bin;
  }
  const targets = [process.env.CARGO_TARGET_DIR, join(root, 'target')].filter(Boolean);
  for (const t of targets) {
    for (const profile of ['debug', 'release']) {
      const candidate = resolve(root, t, profile, 'fm2cover');
      if (existsSync(candidate)) return candidate;
    }
  }
  throw new Error('no fm2cover binary: run `cargo build` (or set FM2COVER_BIN)');
}

/** Start the service on a free port; resolves with its base URL once it logs `serving`. */
function startService(bin) {
  const child = spawn(bin, ['serve', '--addr', '127.0.0.1:0', '--log-format', 'json'], {
    env: { ...process.env, RUST_LOG: 'info' },
    stdio: ['ignore', 'ignore', 'pipe'],
  });
  const log = [];
  const ready = new Promise((ok, fail) => {
    const timer = setTimeout(() => fail(new Error(`the service did not start:\n${log.join('\n')}`)), 20_000);
    child.on('error', (e) => fail(new Error(`the service cannot start: ${e.message}`)));
    child.on('exit', (code) => fail(new Error(`the service exited (${code}):\n${log.join('\n')}`)));
    createInterface({ input: child.stderr }).on('line', (line) => {
      log.push(line);
      if (log.length > 200) log.shift();
      let entry;
      try { entry = JSON.parse(line); } catch { return; }
      const addr = entry.fields && entry.fields.addr;
      if (entry.fields && entry.fields.message === 'serving' && addr) {
        clearTimeout(timer);
        ok(`http://${addr}`);
      }
    });
  });
  return { child, ready, log };
}

async function stopService(child) {
  if (child.pid === undefined || child.exitCode !== null) return child.exitCode;
  const exited = new Promise((ok) => child.once('exit', (code, signal) => ok(code ?? signal)));
  child.kill('SIGTERM');
  const timer = setTimeout(() => child.kill('SIGKILL'), 10_000);
  const code = await exited;
  clearTimeout(timer);
  return code;
}

const checks = [];
function check(ok, what, detail = '') {
  checks.push({ ok: !!ok, what });
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}${detail ? ` (${detail})` : ''}`);
  if (!ok) throw new Error(`check failed: ${what}${detail ? ` (${detail})` : ''}`);
}

/** Pixels of a canvas, counted in the page: all drawn ones, and those near a colour. */
async function countPixels(page, id, colour, tolerance = 40) {
  return page.evaluate(([id, colour, tolerance]) => {
    // Read a copy: reading the page's own canvases back would make chromium warn.
    const source = document.getElementById(id);
    const c = document.createElement('canvas');
    c.width = source.width;
    c.height = source.height;
    const ctx = c.getContext('2d', { willReadFrequently: true });
    ctx.drawImage(source, 0, 0);
    const data = ctx.getImageData(0, 0, c.width, c.height).data;
    let drawn = 0, near = 0;
    for (let i = 0; i < data.length; i += 4) {
      if (data[i + 3] === 0) continue;
      drawn++;
      if (colour && Math.abs(data[i] - colour[0]) + Math.abs(data[i + 1] - colour[1]) + Math.abs(data[i + 2] - colour[2]) <= tolerance) near++;
    }
    return { drawn, near, total: c.width * c.height };
  }, [id, colour, tolerance]);
}

async function main() {
  mkdirSync(out, { recursive: true });
  const bin = findBinary();
  console.log(`service: ${bin}`);
  const service = startService(bin);
  serviceChild = service.child;
  const profile = mkdtempSync(join(tmpdir(), 'fm2cover-chromium-'));
  let context;
  try {
    const base = await service.ready;
    console.log(`listening: ${base}`);
    context = await chromium.launchPersistentContext(profile, {
      executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
      headless: true,
      args: [
        '--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
        '--disable-background-networking', '--disable-component-update', '--disable-sync',
      ],
      viewport: { width: 1440, height: 900 },
      deviceScaleFactor: 1,
    });
    const page = context.pages()[0] || (await context.newPage());
    page.setDefaultTimeout(30_000);

    // Everything the console or the network says that is wrong.
    const problems = [];
    page.on('console', (m) => { if (m.type() === 'error' || m.type() === 'warning') problems.push(`console ${m.type()}: ${m.text()}`); });
    page.on('pageerror', (e) => problems.push(`page error: ${e.message}`));
    page.on('requestfailed', (r) => problems.push(`request failed: ${r.url()} ${r.failure() && r.failure().errorText}`));
    page.on('response', (r) => { if (r.status() >= 400) problems.push(`HTTP ${r.status()}: ${r.url()}`); });
    const foreign = [];
    page.on('request', (r) => { if (!r.url().startsWith(base) && !r.url().startsWith('data:')) foreign.push(r.url()); });

    await page.goto(`${base}/`);
    await page.waitForFunction(() => document.body.dataset.state === 'ready');
    check(true, 'the page loads the example and its terrain');
    const terrain = await countPixels(page, 'map-terrain');
    check(terrain.drawn > 0.5 * terrain.total, 'the terrain is drawn on the map', `${terrain.drawn} of ${terrain.total} pixels`);
    const form = await page.inputValue('#f-band');
    check(form === '80', 'the form holds the example\'s band spacing', form);

    await page.click('#plan');
    await page.waitForFunction(() => ['done', 'error'].includes(document.body.dataset.state), null, { timeout: 45_000 });
    const status = await page.textContent('#status');
    check(await page.evaluate(() => document.body.dataset.state) === 'done', 'the plan succeeds in the page', status);

    const jobId = await page.evaluate(() => document.body.dataset.jobId);
    const result = await (await fetch(`${base}/v1/jobs/${jobId}/result`)).json();
    check(Array.isArray(result.path) && result.path.length > 100, 'the API has the job\'s result', `${result.path.length} path points`);

    // The path layer holds the path only: its drawn pixels are the path's.
    const path = await countPixels(page, 'map-path');
    const minPathPixels = 2000;
    check(path.drawn > minPathPixels, 'the FM² path is drawn on the map', `${path.drawn} pixels`);
    const pale = await countPixels(page, 'map-path', [255, 255, 191], 60);
    check(pale.near > 500, 'the path is coloured by its height error (mostly on level: pale)', `${pale.near} pale pixels`);
    const plan = await countPixels(page, 'map-plan');
    check(plan.drawn > 1000, 'the area and the zigzag are drawn', `${plan.drawn} pixels`);

    // The profile: path (red), ideal path (green, dashed), terrain (tan).
    const profilePath = await countPixels(page, 'profile', [192, 57, 43], 60);
    const profileIdeal = await countPixels(page, 'profile', [26, 127, 55], 60);
    const profileTerrain = await countPixels(page, 'profile', [182, 156, 116], 24);
    check(profilePath.near > 300, 'the profile draws the path', `${profilePath.near} pixels`);
    check(profileIdeal.near > 150, 'the profile draws the ideal path', `${profileIdeal.near} pixels`);
    check(profileTerrain.near > 5000, 'the profile draws the terrain', `${profileTerrain.near} pixels`);

    // Table I: the numbers shown are the API's.
    const table = await page.$$eval('#de-table tbody tr', (rows) => rows.map((r) => ({
      row: r.dataset.row,
      cells: Array.from(r.querySelectorAll('td')).map((td) => ({ col: td.dataset.col, value: td.dataset.value, text: td.textContent })),
    })));
    check(table.length === 4, 'Table I has best, worst, median and mean', table.map((r) => r.row).join(', '));
    for (const { row, cells } of table) {
      for (const { col, value, text } of cells) {
        const expected = result.de[row][col];
        check(Number(value) === expected && text === expected.toFixed(2),
          `Table I ${row} ${col} is the API's`, `${text} vs ${expected}`);
      }
    }
    const summary = await page.textContent('#summary');
    check(summary.includes(result.alpha_deg.toFixed(2)) && summary.includes(result.cost_m.toFixed(1)),
      'the summary shows α* and Ct', `α* ${result.alpha_deg.toFixed(2)}, Ct ${result.cost_m.toFixed(1)}`);

    // Downloads point at the job's exports, which answer.
    for (const format of ['geojson', 'qgc', 'wpl', 'kml']) {
      const href = await page.getAttribute(`#dl-${format}`, 'href');
      check(href === `/v1/jobs/${jobId}/result?format=${format}`, `the ${format} button links the export`, href);
      const r = await fetch(`${base}${href}`);
      check(r.status === 200 && (await r.text()).length > 100, `the ${format} export downloads`, `HTTP ${r.status}`);
    }

    // Hovering the profile marks the point on the map.
    const box = await page.locator('#profile').boundingBox();
    await page.mouse.move(box.x + box.width * 0.4, box.y + box.height * 0.4);
    const marker = await page.evaluate(() => document.getElementById('profile').dataset.marker);
    await page.mouse.move(0, 0);
    check(marker !== undefined, 'hovering the profile picks a path point', `point ${marker}`);

    // Replanning: draw a 60 m no-fly box across the middle of band 2, replan, see
    // the detour drawn round it.
    await page.click('#draw-obstacle');
    await page.locator('#map-wrap').scrollIntoViewIfNeeded();
    const wrapBox = await page.locator('#map-wrap').boundingBox();
    const [ex, ey, pad] = [1180, 870, 10];
    const s = Math.min((wrapBox.width - 2 * pad) / ex, (wrapBox.height - 2 * pad) / ey);
    const [ox, oy] = [(wrapBox.width - ex * s) / 2, (wrapBox.height - ey * s) / 2];
    const screen = (x, y) => [wrapBox.x + ox + x * s, wrapBox.y + oy + (ey - y) * s];
    const band = result.bands[2];
    const mid = [(band.start[0] + band.end[0]) / 2, (band.start[1] + band.end[1]) / 2];
    await page.mouse.move(...screen(mid[0] - 30, mid[1] - 30));
    await page.mouse.down();
    await page.mouse.move(...screen(mid[0] + 30, mid[1] + 30), { steps: 5 });
    await page.mouse.up();
    check(!(await page.isDisabled('#replan')), 'a drawn obstacle can be replanned around');
    await page.click('#replan');
    await page.waitForFunction(() => ['done', 'error'].includes(document.body.dataset.state)
      && !document.getElementById('replan-summary').hidden || document.body.dataset.state === 'error');
    const ways = await page.evaluate(() => document.getElementById('replan-summary').dataset.ways);
    check(ways && ways.includes('around'), 'the replan goes around the obstacle', ways);
    const detour = await countPixels(page, 'map-ui', [255, 159, 28], 40);
    check(detour.near > 500, 'the replanned path is drawn on the map', `${detour.near} pixels`);
    const obstacle = await countPixels(page, 'map-ui', [214, 39, 40], 60);
    check(obstacle.near > 20, 'the new obstacle is drawn on the map', `${obstacle.near} pixels`);
    await page.screenshot({ path: join(out, 'viewer-replan.png'), fullPage: true });
    await page.click('#clear-obstacles');

    check(problems.length === 0, 'the console and the network show no errors', problems.join('; '));
    check(foreign.length === 0, 'the page loads nothing from elsewhere', foreign.join(', '));
    await page.screenshot({ path: join(out, 'viewer.png'), fullPage: true });
    console.log(`screenshot: ${join(out, 'viewer.png')}`);

    // An invalid value: the job is refused (422 at submit) and the page says why, in words.
    await page.fill('#f-band', '-5');
    await page.click('#plan');
    await page.waitForFunction(() => document.body.dataset.state === 'error');
    const error = await page.textContent('#error');
    check(error.includes('Band spacing') && !error.includes('/params/'), 'an invalid band spacing is explained in plain words', error.trim());
    check(await page.getAttribute('#f-band', 'aria-invalid') === 'true', 'the band spacing field is marked');
    await page.screenshot({ path: join(out, 'viewer-error.png'), fullPage: true });
    // The refusal itself is the one error allowed: the 422 of POST /v1/jobs, and
    // chromium's console line for that response.
    const refusal = (p) => (p.startsWith('HTTP 422: ') && p.endsWith('/v1/jobs'))
      || (p.startsWith('console error: Failed to load resource') && p.includes('422'));
    const unexpected = problems.filter((p) => !refusal(p));
    check(problems.some(refusal) && unexpected.length === 0,
      'a refused job leaves only its 422 in the console', problems.join('; '));
    problems.length = 0;

    // Draw a new area with the mouse and plan it: the service plans what was drawn.
    await page.fill('#f-band', '80');
    await page.click('#draw-area');
    // The settings can make the page taller than the window: bring the map back up.
    await page.evaluate(() => window.scrollTo(0, 0));
    const map = await page.locator('#map-wrap').boundingBox();
    for (const [fx, fy] of [[0.3, 0.3], [0.72, 0.28], [0.7, 0.72], [0.32, 0.68]]) {
      await page.mouse.click(map.x + map.width * fx, map.y + map.height * fy);
    }
    await page.keyboard.press('Enter');
    const drawn = (await page.inputValue('#area-text')).trim().split('\n').map((l) => l.split(' ').map(Number));
    check(drawn.length === 4, 'four clicks draw a four-vertex area', JSON.stringify(drawn));
    await page.click('#plan');
    await page.waitForFunction(() => ['done', 'error'].includes(document.body.dataset.state), null, { timeout: 45_000 });
    check(await page.evaluate(() => document.body.dataset.state) === 'done', 'the drawn area is planned', await page.textContent('#status'));
    const drawnJob = await page.evaluate(() => document.body.dataset.jobId);
    const drawnResult = await (await fetch(`${base}/v1/jobs/${drawnJob}/result`)).json();
    const same = drawnResult.area.length === 4 && drawnResult.area.every((p, i) => Math.abs(p[0] - drawn[i][0]) < 0.06 && Math.abs(p[1] - drawn[i][1]) < 0.06);
    check(same, 'the planned area is the drawn one', JSON.stringify(drawnResult.area));
    check(problems.length === 0, 'drawing and planning leave the console clean', problems.join('; '));

    // A home: the transit legs are drawn on their own layer, dashed magenta, and
    // the summary gives the mission's length as the API does.
    const magenta = [214, 58, 214];
    const before = await countPixels(page, 'map-transit', magenta, 60);
    check(before.drawn === 0, 'without a home no transit is drawn', `${before.drawn} pixels`);
    await page.fill('#f-home-x', '100');
    await page.fill('#f-home-y', '100');
    await page.fill('#f-transit', '15');
    await page.click('#plan');
    await page.waitForFunction(() => ['done', 'error'].includes(document.body.dataset.state), null, { timeout: 45_000 });
    check(await page.evaluate(() => document.body.dataset.state) === 'done', 'a mission with a home is planned', await page.textContent('#status'));
    const homeJob = await page.evaluate(() => document.body.dataset.jobId);
    const homeResult = await (await fetch(`${base}/v1/jobs/${homeJob}/result`)).json();
    const t = homeResult.transit;
    check(t && t.home[0] === 100 && t.home[1] === 100 && t.agl_m === 15, 'the API planned the home and transit height given', JSON.stringify(t && t.home));
    const transit = await countPixels(page, 'map-transit', magenta, 60);
    check(transit.near > 150, 'the transit legs are drawn in magenta', `${transit.near} magenta pixels`);
    // Dashed: along the legs, magenta and gaps (the dark casing) alternate.
    check(transit.drawn > 1.3 * transit.near, 'the transit is dashed on a dark casing', `${transit.near} of ${transit.drawn} pixels`);
    const homeSummary = await page.textContent('#summary');
    check(homeSummary.includes(homeResult.mission_length_m.toFixed(1)) && homeSummary.includes(t.out_m.toFixed(1)),
      'the summary shows the transit and the mission length', homeSummary.slice(-120));
    const first = homeResult.path[0];
    check(t.out[t.out.length - 1].every((v, i) => v === first[i]), 'the leg out ends where the survey path starts');
    await page.screenshot({ path: join(out, 'viewer-home.png'), fullPage: true });
    check(problems.length === 0, 'a home mission leaves the console clean', problems.join('; '));
    for (const id of ['#f-home-x', '#f-home-y', '#f-transit']) await page.fill(id, '');

    // A survey: a camera picked from the list, a GSD; the photos on the map and the
    // survey's figures in the side panel.
    const cameras = await page.$$eval('#f-camera option', (os) => os.map((o) => o.value));
    check(cameras.includes('Sony a6000 16mm') && cameras.length >= 9, 'the camera picker lists the built-in cameras', `${cameras.length - 1} cameras`);
    await page.selectOption('#f-camera', 'Sony a6000 16mm');
    await page.fill('#f-gsd', '2');
    await page.fill('#f-side', '0.6');
    await page.click('#plan');
    await page.waitForFunction(() => ['done', 'error'].includes(document.body.dataset.state), null, { timeout: 45_000 });
    check(await page.evaluate(() => document.body.dataset.state) === 'done', 'the survey is planned', await page.textContent('#status'));
    const surveyJob = await page.evaluate(() => document.body.dataset.jobId);
    const surveyResult = await (await fetch(`${base}/v1/jobs/${surveyJob}/result`)).json();
    const panel = await page.textContent('#survey');
    check(!(await page.isHidden('#survey-box')) && panel.includes(String(surveyResult.survey.photo_count)) && panel.includes('2.00 cm/px'),
      'the side panel shows the photos and the GSD', panel.slice(0, 120));
    const photoDots = await countPixels(page, 'map-path', [21, 101, 192], 60);
    check(photoDots.near > 50, 'the photos are drawn on the map', `${photoDots.near} pixels`);
    check(problems.length === 0, 'the survey leaves the console clean', problems.join('; '));
    await page.selectOption('#f-camera', '');
    for (const id of ['#f-gsd', '#f-side']) await page.fill(id, '');

    // Open a GeoTIFF (written by GDAL: scripts/dem/terrain.py's terrain, EPSG:4326,
    // tiled Deflate) as a drop would: its terrain is drawn, an area drawn on it plans.
    await page.setInputFiles('#dem-file', join(root, 'tests', 'browser', 'terrain-4326.tif'));
    await page.waitForFunction(() => document.body.dataset.state === 'error'
      || (document.body.dataset.state === 'ready' && /terrain-4326/.test(document.getElementById('scenario-note').textContent)));
    const note = `${await page.textContent('#scenario-note')} ${await page.textContent('#status')}`;
    check(/a \d+ × \d+ grid of 10 m cells/.test(note), 'a GeoTIFF opened in the page becomes the map', note);
    // The survey's panel made the page taller: the map is measured again.
    await page.evaluate(() => window.scrollTo(0, 0));
    const demMap = await page.locator('#map-wrap').boundingBox();
    for (const [fx, fy] of [[0.35, 0.35], [0.65, 0.35], [0.65, 0.65], [0.35, 0.65]]) {
      await page.mouse.click(demMap.x + demMap.width * fx, demMap.y + demMap.height * fy);
    }
    await page.keyboard.press('Enter');
    await page.click('#plan');
    await page.waitForFunction(() => ['done', 'error'].includes(document.body.dataset.state), null, { timeout: 45_000 });
    check(await page.evaluate(() => document.body.dataset.state) === 'done', 'an area drawn on the GeoTIFF is planned', `${await page.textContent('#status')} ${await page.textContent('#error')}`);
    const demJob = await page.evaluate(() => document.body.dataset.jobId);
    const demResult = await (await fetch(`${base}/v1/jobs/${demJob}/result`)).json();
    check(demResult.grid.dem && demResult.grid.dem.crs === 'EPSG:4326', 'the plan ran on the GeoTIFF', JSON.stringify(demResult.grid.dem));
    check(problems.length === 0, 'the GeoTIFF leaves the console clean', problems.join('; '));
  } finally {
    if (context) await context.close().catch(() => {});
    rmSync(profile, { recursive: true, force: true });
    const code = await stopService(service.child);
    console.log(`service stopped (${code})`);
  }
}

const timer = setTimeout(() => {
  if (serviceChild && serviceChild.exitCode === null) serviceChild.kill('SIGKILL');
  console.log(`FAIL viewer browser test: over ${TIMEOUT_MS / 1000} s`);
  process.exit(1);
}, TIMEOUT_MS);

main().then(() => {
  clearTimeout(timer);
  console.log(`PASS viewer browser test: ${checks.length} checks in ${((Date.now() - started) / 1000).toFixed(1)} s`);
  process.exit(0);
}, (e) => {
  clearTimeout(timer);
  console.log(e.stack || String(e));
  console.log(`FAIL viewer browser test: ${String(e.message).split('\n')[0]} (${((Date.now() - started) / 1000).toFixed(1)} s)`);
  process.exit(1);
});
