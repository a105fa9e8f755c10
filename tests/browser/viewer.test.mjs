// The viewer in a real browser: start the service, load the page in Debian's
// headless chromium (through playwright-core), plan the built-in example, a hole and a
// no-fly zone drawn with the mouse, and the fleet example, and check what the page
// draws and shows against the API's own answer.
//
//   node tests/browser/viewer.test.mjs
//
// FM2COVER_BIN: the service binary (default: $CARGO_TARGET_DIR or target, then
// debug/fm2cover, then release/fm2cover). CHROMIUM: the browser (/usr/bin/chromium).
// BROWSER_OUT: where screenshots go (target/browser). FM2COVER_VIEWER_DIR: serve the
// page's files from that directory, not the binary (see service.mjs). Ends with a
// PASS or FAIL line; the exit status is 0 only on PASS.

import { mkdirSync, mkdtempSync, rmSync, readFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, resolve } from 'node:path';
import { findBinary, launchBrowser, root, startService, stopService, viewerFromDisk } from './service.mjs';

const started = Date.now();
const out = resolve(process.env.BROWSER_OUT || join(root, 'target', 'browser'));
const TIMEOUT_MS = 120_000;
let serviceChild = null; // stopped on every way out, the time-out included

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

/** World (m) to page coordinates on the example's map, as the page lays it out. */
async function exampleScreen(page) {
  await page.evaluate(() => window.scrollTo(0, 0));
  const wrapBox = await page.locator('#map-wrap').boundingBox();
  const [ex, ey, pad] = [1180, 870, 10];
  const s = Math.min((wrapBox.width - 2 * pad) / ex, (wrapBox.height - 2 * pad) / ey);
  const [ox, oy] = [(wrapBox.width - ex * s) / 2, (wrapBox.height - ey * s) / 2];
  return { s, at: (x, y) => [wrapBox.x + ox + x * s, wrapBox.y + oy + (ey - y) * s] };
}

/** Distance from p to the segment ab. */
function toSegment(p, a, b) {
  const [dx, dy] = [b[0] - a[0], b[1] - a[1]];
  const t = Math.max(0, Math.min(1, ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / (dx * dx + dy * dy || 1)));
  return Math.hypot(p[0] - a[0] - t * dx, p[1] - a[1] - t * dy);
}

function crosses(a, b, c, d) {
  const side = (p, q, r) => Math.sign((q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]));
  return side(a, b, c) * side(a, b, d) < 0 && side(c, d, a) * side(c, d, b) < 0;
}

function insideRing(p, ring) {
  let inside = false;
  for (let i = 0, j = ring.length - 1; i < ring.length; j = i++) {
    const [a, b] = [ring[i], ring[j]];
    if ((a[1] > p[1]) !== (b[1] > p[1]) && p[0] < ((b[0] - a[0]) * (p[1] - a[1])) / (b[1] - a[1]) + a[0]) inside = !inside;
  }
  return inside;
}

/** Least distance from a polyline to a polygon (0 when it enters it), by exact segment tests. */
function lineToPolygon(line, ring) {
  let best = Infinity;
  for (let i = 0; i < line.length; i++) {
    const p = line[i];
    if (insideRing(p, ring)) return 0;
    for (let k = 0; k < ring.length; k++) {
      const [c, d] = [ring[k], ring[(k + 1) % ring.length]];
      best = Math.min(best, toSegment(p, c, d));
      if (i > 0) {
        const a = line[i - 1];
        if (crosses(a, p, c, d)) return 0;
        best = Math.min(best, toSegment(c, a, p), toSegment(d, a, p));
      }
    }
  }
  return best;
}

/** Draw a hole and a no-fly zone on the example with the mouse, plan, and check what is drawn. */
async function zonesByClicks(page, base, problems) {
  await page.click('#load-example');
  await page.waitForFunction(() => document.body.dataset.state === 'ready' && /built-in example/.test(document.getElementById('scenario-note').textContent));
  const { at } = await exampleScreen(page);
  const hole = [[450, 300], [550, 300], [550, 380], [450, 380]];
  const zone = [[330, 440], [900, 440], [900, 500], [330, 500]];
  await page.click('#draw-hole');
  for (const p of hole) await page.mouse.click(...at(...p));
  await page.keyboard.press('Enter');
  await page.fill('#f-margin', '20');
  await page.click('#draw-no-fly');
  for (const p of zone.slice(0, -1)) await page.mouse.click(...at(...p));
  await page.mouse.dblclick(...at(...zone[zone.length - 1]));
  const held = await page.evaluate(() => ({
    holes: JSON.parse(document.getElementById('zones-box').dataset.holes),
    noFly: JSON.parse(document.getElementById('zones-box').dataset.noFly),
  }));
  // A click lands on a pixel: about 1.4 m on this map.
  const near = (ring, want) => ring.length === want.length && ring.every((p, i) => Math.hypot(p[0] - want[i][0], p[1] - want[i][1]) < 2);
  check(held.holes.length === 1 && near(held.holes[0], hole), 'four clicks and Enter draw a hole', JSON.stringify(held.holes));
  check(held.noFly.length === 1 && near(held.noFly[0].polygon, zone) && held.noFly[0].margin_m === 20,
    'clicks and a double-click draw a no-fly zone with its margin', JSON.stringify(held.noFly));
  await page.click('#plan');
  await page.waitForFunction(() => ['done', 'error'].includes(document.body.dataset.state), null, { timeout: 45_000 });
  check(await page.evaluate(() => document.body.dataset.state) === 'done', 'the area with a hole and a no-fly zone is planned',
    `${await page.textContent('#status')} ${await page.textContent('#error')}`);
  const job = await page.evaluate(() => document.body.dataset.jobId);
  const result = await (await fetch(`${base}/v1/jobs/${job}/result`)).json();
  const ex = result.exclusions;
  check(ex && ex.holes === 1 && ex.no_fly_zones === 1 && near(ex.hole_rings[0], held.holes[0]) && near(ex.zones[0].polygon, held.noFly[0].polygon)
    && ex.zones[0].margin_m === 20, 'the API planned the hole and the zone the page drew', JSON.stringify(ex && ex.zones.map((z) => z.polygon)));
  // The path and the waypoints keep the margin from the zone, checked segment by segment here.
  const ring = ex.zones[0].polygon;
  const pathGap = lineToPolygon(result.path, ring);
  const waypointGap = lineToPolygon(result.waypoints.points, ring);
  check(pathGap >= 20 - 1e-6 && waypointGap >= 20 - 1e-6 && ex.clear_of_no_fly,
    'the path and its waypoints keep 20 m from the no-fly zone', `path ${pathGap.toFixed(2)} m, waypoints ${waypointGap.toFixed(2)} m`);
  const drawn = await page.evaluate(() => document.getElementById('map-plan').dataset.uncovered);
  check(ex.uncovered.length > 0 && drawn === String(ex.uncovered.length), 'every uncovered piece is drawn', `${drawn} of ${ex.uncovered.length} rings, ${ex.uncovered_m2.toFixed(0)} m²`);
  const yellow = await countPixels(page, 'map-plan', [255, 200, 0], 40);
  check(yellow.near > 300, 'the uncovered part is drawn, yellow hatched', `${yellow.near} pixels`);
  const crimson = await countPixels(page, 'map-plan', [142, 14, 60], 40);
  check(crimson.near > 300, 'the no-fly zone is drawn', `${crimson.near} pixels`);
  const summary = await page.textContent('#summary');
  check(summary.includes(`${(ex.covered_m2 / 1e4).toFixed(2)} / ${(ex.uncovered_m2 / 1e4).toFixed(2)} ha`), 'the summary gives the covered and uncovered area',
    `${(ex.uncovered_m2 / 1e4).toFixed(2)} ha uncovered`);
  const widths = await page.evaluate(() => [document.documentElement.scrollWidth, window.innerWidth]);
  check(widths[0] <= widths[1], 'the zones\' figures fit the window\'s width', `${widths[0]} of ${widths[1]} px`);
  await page.screenshot({ path: join(out, 'viewer-no-fly.png'), fullPage: true });
  check(problems.length === 0, 'holes and no-fly zones leave the console clean', problems.join('; '));
}

/** Paste the fleet example, plan it: one colour and one timeline row per vehicle, the sorties' times the API's. */
async function fleetTimeline(page, base, problems) {
  const request = readFileSync(join(root, 'examples', 'paper_fleet.json'), 'utf8');
  await page.click('#toggle-paste');
  await page.fill('#paste-text', request);
  await page.click('#paste-apply');
  await page.waitForFunction(() => document.body.dataset.state === 'ready' && document.getElementById('scenario-note').textContent === 'A pasted request.');
  const zones = await page.evaluate(() => document.getElementById('zones-box').dataset.noFly);
  check(zones === '[]', 'a new request drops the zones drawn before', zones);
  await page.click('#plan');
  await page.waitForFunction(() => ['done', 'error'].includes(document.body.dataset.state), null, { timeout: 60_000 });
  check(await page.evaluate(() => document.body.dataset.state) === 'done', 'the fleet example is planned', await page.textContent('#status'));
  const job = await page.evaluate(() => document.body.dataset.jobId);
  const { fleet } = await (await fetch(`${base}/v1/jobs/${job}/result`)).json();
  check(!(await page.isHidden('#fleet-panel')), 'a fleet plan shows the fleet panel');
  const rows = await page.$$eval('#fleet-timeline .tl-row[data-vehicle]', (rs) => rs.map((r) => {
    const track = r.querySelector('.tl-track').getBoundingClientRect();
    return {
      vehicle: Number(r.dataset.vehicle), colour: r.dataset.colour, left: track.left, width: track.width,
      bars: Array.from(r.querySelectorAll('.tl-bar')).map((b) => {
        const box = b.getBoundingClientRect();
        return { start: Number(b.dataset.startS), time: Number(b.dataset.timeS), colour: b.dataset.colour, left: box.left, width: box.width };
      }),
    };
  }));
  const colours = new Set(rows.map((r) => r.colour));
  check(rows.length === fleet.vehicles.length && colours.size === rows.length, 'one timeline row and one colour per vehicle',
    `${rows.length} rows, ${colours.size} colours, ${fleet.vehicles.length} vehicles`);
  const total = Math.max(...fleet.vehicles.flatMap((v) => v.sorties.map((s) => s.start_s + s.time_s)));
  fleet.vehicles.forEach((v, i) => {
    const row = rows[i];
    const same = row.bars.length === v.sorties.length && row.bars.every((b, j) => b.start === v.sorties[j].start_s
      && b.time === v.sorties[j].time_s && b.colour === row.colour);
    check(same, `vehicle ${i + 1}'s bars are its sorties' take-off and flight times`, `${row.bars.length} bars, ${v.sorties.length} sorties`);
    // Placed on the time axis: within a pixel and a half of start / total and time / total.
    const off = Math.max(...row.bars.map((b, j) => Math.max(
      Math.abs(b.left - row.left - (v.sorties[j].start_s / total) * row.width),
      Math.abs(b.width - (v.sorties[j].time_s / total) * row.width))));
    check(off < 1.5, `vehicle ${i + 1}'s bars sit at their times`, `${off.toFixed(2)} px off at most`);
  });
  const mark = await page.$eval('#fleet-timeline .tl-approach', (m) => ({ time: Number(m.dataset.timeS), left: m.getBoundingClientRect().left }));
  const a = fleet.closest_approach;
  const markOff = Math.abs(mark.left - rows[0].left - (a.time_s / total) * rows[0].width);
  check(mark.time === a.time_s && markOff < 1.5, 'the closest approach is marked at its time', `${a.distance_m.toFixed(1)} m at ${a.time_s.toFixed(0)} s, ${markOff.toFixed(2)} px off`);
  const hex = (c) => [1, 3, 5].map((k) => parseInt(c.slice(k, k + 2), 16));
  for (const r of rows) {
    const px = await countPixels(page, 'map-transit', hex(r.colour), 30);
    check(px.near > 300, `vehicle ${r.vehicle}'s share is drawn in its colour`, `${px.near} ${r.colour} pixels`);
  }
  // Picking a sortie: its figures and its mission file.
  const s = fleet.vehicles[1].sorties[0];
  await page.click('#fleet-timeline .tl-bar[data-vehicle="2"][data-sortie="1"]');
  const detail = await page.textContent('#fleet-detail');
  check(detail.includes('Vehicle 2, sortie 1') && detail.includes(`${s.start_s.toFixed(0)} – ${(s.start_s + s.time_s).toFixed(0)} s`),
    'a picked sortie shows its take-off and landing', detail.slice(0, 80));
  await page.waitForFunction(() => /vehicle 2, sortie 1/.test(document.getElementById('profile-of').textContent));
  const sortieProfile = await countPixels(page, 'profile', [192, 57, 43], 60);
  check(sortieProfile.near > 300, "the profile shows the picked sortie's survey path", `${sortieProfile.near} pixels`);
  const marked = await page.evaluate(() => {
    const c = document.getElementById('profile'), b = c.getBoundingClientRect();
    c.dispatchEvent(new MouseEvent('mousemove', { clientX: b.left + b.width * 0.95, clientY: b.top + b.height * 0.4, bubbles: true }));
    return Number(c.dataset.marker);
  });
  // Near the right end: near the end of the sortie's path (the joined path has ten times the points).
  check(marked > 0.5 * s.path.length && marked < s.path.length, "hovering it picks a point of the sortie's path", `point ${marked} of ${s.path.length}`);
  const href = await page.getAttribute('#fleet-files a:first-child', 'href');
  const file = await fetch(`${base}${href}`);
  check(href.endsWith('format=qgc&vehicle=2&sortie=1') && file.status === 200 && (await file.text()).includes('"mission"'),
    "the picked sortie's .plan downloads", `${href}: HTTP ${file.status}`);
  const widths = await page.evaluate(() => [document.documentElement.scrollWidth, window.innerWidth]);
  check(widths[0] <= widths[1], 'the fleet panel and summary fit the window\'s width', `${widths[0]} of ${widths[1]} px`);
  await page.screenshot({ path: join(out, 'viewer-fleet.png'), fullPage: true });
  check(problems.length === 0, 'the fleet plan leaves the console clean', problems.join('; '));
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
    context = await launchBrowser(profile);
    const page = context.pages()[0] || (await context.newPage());
    page.setDefaultTimeout(30_000);
    if (await viewerFromDisk(page, base)) console.log(`viewer files: ${process.env.FM2COVER_VIEWER_DIR}`);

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

    await zonesByClicks(page, base, problems);
    await fleetTimeline(page, base, problems);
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
