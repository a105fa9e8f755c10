// fm2cover viewer: plain JavaScript and canvas, no dependencies, same origin only.
// It loads a request (the built-in example or a pasted one), shows its terrain from
// POST /v1/terrain, lets the user draw the area and set the planner's settings,
// submits a job to POST /v1/jobs, follows it, and draws the result.
'use strict';

(() => {
  const $ = (id) => document.getElementById(id);

  const state = {
    request: null, // the request as loaded (map, area, params)
    areaSpecEdited: false, // the area was drawn or typed: send state.area as a polygon
    area: [], // vertices [x, y] in metres
    terrain: null, // answer of /v1/terrain
    grad: null, // ground gradients at cell centres, for the shading
    view: null, // world → screen transform of the map
    drawing: false,
    drag: -1, // index of the vertex being dragged
    hover: null, // [x, y] under the pointer while drawing
    marker: null, // path point highlighted from the profile
    profile: null, // the profile's scales, for hovering
    jobId: null,
    polling: null,
    result: null,
    ground: null, // ground under each path point
    stale: false, // the inputs changed since the result
    token: sessionStorage.getItem('fm2cover-token') || '',
  };
  // The holes and no-fly zones (zones.js) and the fleet panel (fleet.js), made in init.
  let zones = null, fleet = null;

  // ---------------------------------------------------------------- API

  /** A problem document (RFC 9457), or a failure that reads like one. */
  class Problem extends Error {
    constructor(p) {
      super(p.detail || p.title || 'request failed');
      this.problem = p;
    }
  }

  async function api(method, path, body) {
    const headers = { Accept: 'application/json' };
    if (body !== undefined) headers['Content-Type'] = 'application/json';
    if (state.token) headers.Authorization = 'Bearer ' + state.token;
    let response;
    try {
      response = await fetch(path, {
        method, headers, body: body === undefined ? undefined : JSON.stringify(body),
      });
    } catch (e) {
      throw new Problem({
        title: 'The service cannot be reached',
        detail: 'Check that fm2cover is running and that this page was opened from it.',
      });
    }
    const text = await response.text();
    let data = null;
    try { data = text ? JSON.parse(text) : null; } catch (_) { data = null; }
    if (!response.ok) {
      if (data && (data.detail || data.title)) throw new Problem(data);
      throw new Problem({ title: `HTTP ${response.status}`, status: response.status, detail: text.slice(0, 300) });
    }
    return { data, response };
  }

  // ---------------------------------------------------------------- errors in plain words

  const FIELDS = [
    ['/params/band_spacing_m', 'Band spacing', 'f-band'],
    ['/params/flight_level_m', 'Flight level', 'f-level'],
    ['/params/p1', 'p1', 'f-p1'],
    ['/params/p2', 'p2', 'f-p2'],
    ['/params/corridor_radius_m', 'Corridor radius', 'f-corridor'],
    ['/params/w_max', 'w_max', 'f-wmax'],
    ['/params/de/population', 'DE population', 'f-pop'],
    ['/params/de/generations', 'DE generations', 'f-gen'],
    ['/params/de/f', 'DE weight F', 'f-f'],
    ['/params/de/cr', 'DE crossover CR', 'f-cr'],
    ['/params/de/seed', 'DE seed', 'f-seed'],
    ['/params/de', 'DE settings', 'f-pop'],
    ['/params/home', 'Home', 'f-home-x'],
    ['/params/transit_agl_m', 'Transit height', 'f-transit'],
    ['/params/camera', 'Camera', 'f-camera'],
    ['/params/gsd_cm', 'GSD', 'f-gsd'],
    ['/params/side_overlap', 'Side overlap', 'f-side'],
    ['/params/front_overlap', 'Front overlap', 'f-front'],
    ['/params/speed_mps', 'Speed', 'f-speed'],
    ['/params/max_mission_items', 'Mission items', null],
    ['/params/angle_range_deg', 'Angle range', null],
    ['/params/waypoint_tolerance_m', 'Waypoint tolerance', null],
    ['/params', 'Settings', null],
    ['/area/polygon', 'Area', 'area-text'],
    ['/area/coordinates', 'Area', 'area-text'],
    ['/area', 'Area', 'area-text'],
    ['/map/origin', 'Map origin', 'paste-text'],
    ['/map/obstacles', 'Obstacles', 'paste-text'],
    ['/map', 'Map', 'paste-text'],
    ['/points', 'Profile points', null],
  ];

  /** "Area, vertex 3" for /area/polygon/2; the field's name and its input. */
  function describe(pointer) {
    for (const [prefix, name, input] of FIELDS) {
      if (pointer === prefix || pointer.startsWith(prefix + '/')) {
        const rest = pointer.slice(prefix.length + 1);
        let label = name;
        if (rest && /^\d+$/.test(rest.split('/')[0]) && prefix.startsWith('/area')) {
          label += `, vertex ${Number(rest.split('/').pop()) + 1}`;
        } else if (rest) {
          label += ` (${rest.replace(/\//g, ' › ')})`;
        }
        return { label, input };
      }
    }
    return { label: pointer ? pointer.slice(1).replace(/\//g, ' › ') : 'The request', input: null };
  }

  const sentence = (s) => (s ? s.charAt(0).toUpperCase() + s.slice(1) : '');

  function showError(err, context) {
    const p = err instanceof Problem ? err.problem : { title: 'Something went wrong', detail: String(err && err.message || err) };
    const box = $('error');
    box.replaceChildren();
    const title = document.createElement('strong');
    title.textContent = context ? `${context}: ${p.title || 'failed'}` : (p.title || 'Failed');
    box.append(title);
    const errors = Array.isArray(p.errors) ? p.errors : [];
    if (errors.length) {
      const list = document.createElement('ul');
      for (const e of errors) {
        const d = describe(e.pointer || '');
        const li = document.createElement('li');
        const b = document.createElement('b');
        b.textContent = d.label + ': ';
        // Line and column point into the JSON this page sent, not into anything typed.
        li.append(b, sentence((e.message || '').replace(/ at line \d+ column \d+$/, '')));
        list.append(li);
        if (d.input && $(d.input)) $(d.input).setAttribute('aria-invalid', 'true');
      }
      box.append(list);
    } else if (p.detail) {
      const para = document.createElement('p');
      para.textContent = sentence(p.detail.replace(/ at line \d+ column \d+$/, ''));
      box.append(para);
    }
    if (p.status === 401) {
      $('token-box').open = true;
      const para = document.createElement('p');
      para.textContent = 'This service needs an access token: enter it under “Access token” below.';
      box.append(para);
    }
    box.hidden = false;
    box.scrollIntoView({ block: 'nearest' });
    setState('error', `${p.title || 'Failed'}: see the message under “Plan the mission”`);
  }

  function clearError() {
    $('error').hidden = true;
    $('error').replaceChildren();
    for (const el of document.querySelectorAll('[aria-invalid="true"]')) el.removeAttribute('aria-invalid');
  }

  function setState(name, text) {
    document.body.dataset.state = name;
    $('status').textContent = text;
  }

  // ---------------------------------------------------------------- loading a request

  async function loadExample() {
    clearError();
    setState('loading', 'Loading the example…');
    try {
      const { data } = await api('GET', '/v1/examples/paper');
      await useRequest(data, 'The built-in example: a paper-like 118 × 87 synthetic terrain of 10 m cells.');
    } catch (e) {
      showError(e, 'Loading the example');
    }
  }

  async function useRequest(request, note) {
    if (!request || typeof request !== 'object' || !request.map || typeof request.map !== 'object') {
      throw new Problem({ title: 'Not a plan request', detail: 'the request needs a "map" object (and an "area")' });
    }
    setState('loading', 'Loading the terrain…');
    const { data } = await api('POST', '/v1/terrain', { map: request.map });
    state.request = request;
    state.terrain = data;
    state.grad = gradients(data);
    state.area = areaOf(request);
    zones.load(request);
    state.areaSpecEdited = false;
    state.drawing = false;
    clearResult();
    fillForm(request.params || {});
    $('scenario-note').textContent = note || `A ${data.width} × ${data.height} grid of ${data.cell_size_m} m cells.`;
    syncAreaText();
    layout();
    setState('ready', 'Ready: draw or adjust the area, then plan.');
  }

  /** The request's area in metres (a GeoJSON area is converted approximately, for display). */
  function areaOf(request) {
    const a = request.area || {};
    if (Array.isArray(a.polygon)) return a.polygon.map((p) => [Number(p[0]), Number(p[1])]);
    const ring = a.coordinates && a.coordinates[0];
    const o = request.map.origin;
    if (Array.isArray(ring) && o) {
      // Local tangent plane; only for drawing: the request keeps the lon/lat ring.
      const r = 6378137, k = Math.PI / 180;
      const pts = ring.map(([lon, lat]) => [
        (lon - o.lon) * k * r * Math.cos(o.lat * k), (lat - o.lat) * k * r,
      ]);
      const [f, l] = [pts[0], pts[pts.length - 1]];
      if (pts.length > 1 && f[0] === l[0] && f[1] === l[1]) pts.pop();
      return pts;
    }
    return [];
  }

  // ---------------------------------------------------------------- the form

  const inputs = () => Array.from(document.querySelectorAll('#params input[data-key]'));

  function fillForm(params) {
    $('f-camera').value = typeof params.camera === 'string' ? params.camera : '';
    for (const input of inputs()) {
      const v = input.dataset.key.split('.').reduce((o, k) => (o == null ? undefined : o[k]), params);
      input.value = v == null ? '' : String(v);
    }
  }

  /** The request to submit: the loaded one with the drawn area and the form's settings. */
  function currentRequest() {
    const req = JSON.parse(JSON.stringify(state.request));
    if (state.areaSpecEdited) {
      req.area = { polygon: state.area.map((p) => [round(p[0]), round(p[1])]) };
    }
    req.params = req.params || {};
    const bad = [];
    for (const input of inputs()) {
      const keys = input.dataset.key.split('.');
      let holder = req.params;
      for (const k of keys.slice(0, -1)) holder = holder[k] = holder[k] || {};
      const last = keys[keys.length - 1];
      if (input.validity.badInput) {
        bad.push({ pointer: '/params/' + keys.join('/'), message: 'is not a number' });
      } else if (input.value.trim() === '') {
        delete holder[last];
      } else {
        holder[last] = Number(input.value);
      }
    }
    if (req.params.de && Object.keys(req.params.de).length === 0) delete req.params.de;
    // The home's two fields make [x, y]; a {lon, lat} home loaded with the request stays.
    const home = req.params.home;
    if (home && !('lon' in home)) {
      if (home[0] != null && home[1] != null) req.params.home = [home[0], home[1]];
      else if (home[0] != null || home[1] != null) bad.push({ pointer: '/params/home', message: 'needs both x and y' });
      else delete req.params.home;
    }
    // A camera gives the band spacing, and the GSD the flight level.
    const camera = $('f-camera').value;
    if (camera) {
      req.params.camera = camera;
      delete req.params.band_spacing_m;
      if (req.params.gsd_cm != null) delete req.params.flight_level_m;
    } else if (typeof req.params.camera === 'string') {
      delete req.params.camera;
    }
    if (bad.length) throw new Problem({ title: 'Check the settings', errors: bad });
    return zones.apply(req);
  }

  const round = (v) => Math.round(v * 100) / 100;

  // ---------------------------------------------------------------- planning

  async function plan() {
    clearError();
    if (!state.request) return loadExample();
    if (state.drawing) finishDrawing();
    let request;
    try {
      request = currentRequest();
    } catch (e) {
      return showError(e);
    }
    stopPolling();
    $('plan').disabled = true;
    setState('planning', 'Submitting…');
    progress(0, 'Submitting the job…');
    try {
      const { data } = await api('POST', '/v1/jobs', request);
      state.jobId = data.id;
      $('job-id').textContent = data.id;
      document.body.dataset.jobId = data.id;
      $('cancel').disabled = false;
      poll();
    } catch (e) {
      $('plan').disabled = false;
      progress(0, '');
      showError(e, 'The plan was not accepted');
    }
  }

  const STAGES = {
    validate: 'Checking the request',
    de: 'Differential Evolution over α',
    velocity: 'Corridor and velocity map W',
    arrival: 'Fast Marching arrival times',
    path: 'Gradient descent along the corridor',
    done: 'Done',
  };

  function progress(value, text) {
    $('progress').value = value;
    $('progress-text').textContent = text;
  }

  function stopPolling() {
    if (state.polling) clearTimeout(state.polling);
    state.polling = null;
  }

  async function poll() {
    const id = state.jobId;
    let job;
    try {
      ({ data: job } = await api('GET', `/v1/jobs/${id}`));
    } catch (e) {
      finishJob();
      return showError(e, 'Following the job');
    }
    if (id !== state.jobId) return;
    const p = job.progress || {};
    const stage = STAGES[p.stage] || p.stage || '';
    if (job.status === 'queued') {
      progress(0, 'Waiting for a free worker…');
      setState('planning', 'Queued');
    } else if (job.status === 'running') {
      progress(p.overall ?? 0, `${stage}: ${Math.round((p.fraction || 0) * 100)} %`);
      setState('planning', `Planning: ${stage}`);
    } else if (job.status === 'succeeded') {
      progress(1, 'Fetching the result…');
      return fetchResult(id);
    } else if (job.status === 'failed') {
      finishJob();
      progress(0, '');
      return showError(new Problem(job.error || { title: 'The plan failed' }), 'The plan failed');
    } else if (job.status === 'cancelled') {
      finishJob();
      progress(0, 'Cancelled.');
      return setState('ready', 'The plan was cancelled.');
    }
    state.polling = setTimeout(poll, 200);
  }

  function finishJob() {
    stopPolling();
    $('plan').disabled = false;
    $('cancel').disabled = true;
  }

  async function cancel() {
    if (!state.jobId) return;
    try {
      await api('DELETE', `/v1/jobs/${state.jobId}`);
    } catch (e) {
      showError(e, 'Cancelling');
    }
  }

  async function fetchResult(id) {
    try {
      const { data: result } = await api('GET', `/v1/jobs/${id}/result`);
      // The ground under every path point, as the planner measures it (Fig. 11).
      let ground;
      try {
        const { data } = await api('POST', '/v1/terrain', {
          map: state.request.map, points: result.path.map((p) => [p[0], p[1]]),
        });
        ground = data.ground_m;
      } catch (_) {
        ground = result.path.map((p) => groundAt(p[0], p[1]));
      }
      finishJob();
      state.result = result;
      state.ground = ground;
      state.stale = false;
      markStale();
      state.area = result.area.map((p) => [p[0], p[1]]);
      syncAreaText();
      showResult();
      progress(1, `Done in ${fmt(result.timings_ms.total, 0)} ms of planning.`);
      setState('done', `Plan ready: α* = ${fmt(result.alpha_deg, 2)}°, Ct = ${fmt(result.cost_m, 1)} m`);
    } catch (e) {
      finishJob();
      showError(e, 'Fetching the result');
    }
  }

  // ---------------------------------------------------------------- results panel

  const fmt = (v, digits) => (typeof v === 'number' && Number.isFinite(v) ? v.toFixed(digits) : '–');

  function clearResult() {
    $('survey-box').hidden = true;
    fleet.show(null);
    stopPolling();
    state.result = null;
    state.ground = null;
    state.jobId = null;
    state.marker = null;
    state.stale = false;
    markStale();
    delete document.body.dataset.jobId;
    $('job-id').textContent = '–';
    $('summary').replaceChildren(...pairs([['No plan yet', 'Press “Plan the mission”.']]));
    for (const td of document.querySelectorAll('#de-table td')) {
      td.textContent = '–';
      delete td.dataset.value;
    }
    $('de-note').textContent = '';
    setDownloads(null);
    progress(0, '');
    $('plan').disabled = false;
    $('cancel').disabled = true;
  }

  function pairs(rows) {
    const out = [];
    for (const [k, v] of rows) {
      const dt = document.createElement('dt');
      dt.textContent = k;
      const dd = document.createElement('dd');
      dd.textContent = v;
      out.push(dt, dd);
    }
    return out;
  }

  function showResult() {
    const r = state.result;
    clearReplan();
    const fl = r.flight_level;
    const wp = r.waypoints || {};
    $('summary').replaceChildren(...pairs([
      ['Band angle α*', `${fmt(r.alpha_deg, 2)}°`],
      ['Zigzag cost Ct', `${fmt(r.cost_m, 1)} m`],
      ['FM² path length', `${fmt(r.path_length_m, 1)} m`],
      ['Path points', String(r.path.length)],
      ['Waypoints (max dev.)', wp.points ? `${wp.points.length} (${fmt(wp.max_deviation_m, 2)} m)` : '–'],
      ['Flight level Lw', `${fmt(fl.target_m, 1)} m`],
      ['Mean |error|', `${fmt(fl.mean_abs_error_m, 2)} m`],
      ['Max |error|', `${fmt(fl.max_abs_error_m, 2)} m`],
      ['RMS error', `${fmt(fl.rms_error_m, 2)} m`],
      ['Min clearance', `${fmt(fl.min_clearance_m, 2)} m`],
      ['Area', `${fmt(r.coverage.area_m2 / 1e6, 3)} km²`],
      ['Covered', `${fmt(r.coverage.covered_fraction * 100, 1)} %`],
      ['Zigzag outside area', `${fmt(r.coverage.zigzag_outside_m, 0)} m`],
      ['Planning time', `${fmt(r.timings_ms.total, 0)} ms`],
    ].concat(r.transit ? [
      ['Transit out / back', `${fmt(r.transit.out_m, 1)} / ${fmt(r.transit.back_m, 1)} m`],
      ['Mission length', `${fmt(r.mission_length_m, 1)} m`],
    ] : []).concat(fleetRows(r.fleet), zones.rows(r.exclusions))));
    for (const row of document.querySelectorAll('#de-table tbody tr')) {
      const stat = r.de[row.dataset.row];
      for (const td of row.querySelectorAll('td')) {
        const v = stat[td.dataset.col];
        td.dataset.value = String(v);
        td.textContent = fmt(v, 2);
      }
    }
    showSurvey(r.survey);
    fleet.show(r);
    $('de-note').textContent = `${r.de.evaluations} evaluations: population ${r.de.population} × ${r.de.generations} generations, seed ${r.de.seed}.`
      + (r.transit ? ' With a home, the costs are of the whole mission: Ct plus both transit legs in the plane.' : '');
    setDownloads(r);
    draw();
  }

  /** A fleet's split in the summary: the bound, the closest approach, each vehicle's
   * bands, sorties and flight time. The map and the timeline are fleet.js's. */
  function fleetRows(f) {
    if (!f) return [];
    const rows = [
      ['Longest / bound', `${fmt(f.longest_estimate_s, 0)} / ${fmt(f.lower_bound_s, 0)} s`],
      ['Over the bound', `× ${fmt(f.bound_ratio, 3)}`],
    ];
    if (f.closest_approach) rows.push(['Closest approach', `${fmt(f.closest_approach.distance_m, 1)} m`]);
    // Each sortie's take-off and landing are on the fleet panel's timeline.
    f.vehicles.forEach((v, i) => {
      rows.push([`Vehicle ${i + 1}: bands`, `${v.bands[0]}–${v.bands[1]} (${v.sorties.length} sorties)`]);
    });
    return rows;
  }

  /** The survey's camera, GSD, overlaps and photos in the side panel. */
  function showSurvey(s) {
    $('survey-box').hidden = !s;
    const warn = $('survey-warnings');
    warn.hidden = true;
    if (!s) return;
    const c = s.settings;
    const spread = (v, scale, digits, unit) =>
      `${fmt(v.min * scale, digits)} / ${fmt(v.mean * scale, digits)} / ${fmt(v.max * scale, digits)}${unit}`;
    $('survey').replaceChildren(...pairs([
      ['Camera', c.camera.name],
      ['Height above ground', `${fmt(c.height_m, 1)} m`],
      ['GSD asked', `${fmt(c.gsd_cm, 2)} cm/px`],
      ['GSD min / mean / max', spread(s.gsd_cm, 1, 2, ' cm/px')],
      ['Band spacing', `${fmt(c.band_spacing_m, 1)} m`],
      ['Photo distance', `${fmt(c.trigger_distance_m, 1)} m`],
      ['Photos', String(s.photo_count)],
      ['Front overlap', spread(s.front_overlap, 100, 1, ' %')],
      ['Side overlap', spread(s.side_overlap, 100, 1, ' %')],
      ['Footprint coverage', `${fmt(s.footprint_covered_fraction * 100, 1)} %`],
    ]));
    if (s.warnings.length) {
      warn.textContent = s.warnings.join(' ');
      warn.hidden = false;
    }
  }

  async function loadCameras() {
    try {
      const { data: cameras } = await api('GET', '/v1/cameras');
      const select = $('f-camera');
      const chosen = select.value;
      for (const c of cameras) {
        const o = document.createElement('option');
        o.value = c.name;
        o.textContent = `${c.name} (${c.sensor_width_mm}×${c.sensor_height_mm} mm, ${c.image_width_px}×${c.image_height_px}, ${c.focal_length_mm} mm)`;
        select.append(o);
      }
      select.value = chosen;
    } catch (_) {
      // Without the list the picker offers no camera; planning works as before.
    }
  }

  const FILES = { geojson: 'GeoJSON', qgc: 'QGroundControl .plan', wpl: 'Mission Planner WPL', kml: 'KML' };

  function setDownloads(result) {
    const ok = !!(result && result.origin && state.jobId);
    for (const a of document.querySelectorAll('.downloads a')) {
      if (ok) {
        a.href = `/v1/jobs/${state.jobId}/result?format=${a.dataset.format}`;
        a.setAttribute('download', '');
        a.removeAttribute('aria-disabled');
        a.title = `Download the ${FILES[a.dataset.format]} file`;
      } else {
        a.removeAttribute('href');
        a.removeAttribute('download');
        a.setAttribute('aria-disabled', 'true');
      }
    }
    $('dl-note').textContent = !result
      ? 'Available once a plan has succeeded.'
      : ok ? 'Mission altitudes are absolute (AMSL, the map’s datum), for PX4.'
        : 'The map has no origin (map.origin): geographic files cannot be made.';
  }

  /** With a token, a plain link cannot send it: fetch the file and save it from memory. */
  async function download(event) {
    const a = event.currentTarget;
    if (a.getAttribute('aria-disabled') === 'true') return event.preventDefault();
    if (!state.token) return; // the browser follows the link
    event.preventDefault();
    try {
      const headers = { Authorization: 'Bearer ' + state.token };
      const response = await fetch(a.href, { headers });
      if (!response.ok) throw new Problem(await response.json().catch(() => ({ title: `HTTP ${response.status}` })));
      const disposition = response.headers.get('content-disposition') || '';
      const name = (/filename="?([^";]+)"?/.exec(disposition) || [])[1] || `plan.${a.dataset.format}`;
      const url = URL.createObjectURL(await response.blob());
      const save = document.createElement('a');
      save.href = url;
      save.download = name;
      save.click();
      setTimeout(() => URL.revokeObjectURL(url), 10000);
    } catch (e) {
      showError(e, 'Downloading');
    }
  }

  // ---------------------------------------------------------------- colours

  // Hypsometric tints, low to high.
  const ELEVATION = [
    [0.0, [62, 121, 74]], [0.2, [118, 158, 88]], [0.42, [196, 190, 122]],
    [0.62, [201, 158, 102]], [0.82, [150, 112, 84]], [1.0, [236, 233, 229]],
  ];
  // Height error, diverging: below the ideal path blue, on it pale, above it red.
  const ERROR = [
    [0.0, [44, 123, 182]], [0.25, [171, 217, 233]], [0.5, [255, 255, 191]],
    [0.75, [253, 174, 97]], [1.0, [215, 25, 28]],
  ];

  function ramp(stops, t) {
    t = Math.min(1, Math.max(0, t));
    for (let i = 1; i < stops.length; i++) {
      if (t <= stops[i][0]) {
        const [t0, a] = stops[i - 1];
        const [t1, b] = stops[i];
        const u = (t - t0) / (t1 - t0 || 1);
        return [a[0] + (b[0] - a[0]) * u, a[1] + (b[1] - a[1]) * u, a[2] + (b[2] - a[2]) * u];
      }
    }
    return stops[stops.length - 1][1];
  }

  const css = (c) => `rgb(${Math.round(c[0])}, ${Math.round(c[1])}, ${Math.round(c[2])})`;
  const gradientCss = (stops) => `linear-gradient(to right, ${stops.map(([t, c]) => `${css(c)} ${t * 100}%`).join(', ')})`;

  /** The half range of the error colours: the largest error, rounded up, at least 1 m. */
  function errorRange() {
    const fl = state.result && state.result.flight_level;
    return fl ? Math.max(1, Math.ceil(fl.max_abs_error_m)) : 5;
  }

  // ---------------------------------------------------------------- terrain sampling

  /** Ground at (x, y): bilinear between cell centres, constant beyond (as the planner). */
  function groundAt(x, y) {
    const t = state.terrain;
    return bilinear(t.elevation_m, t.width, t.height, x / t.cell_size_m - 0.5, y / t.cell_size_m - 0.5);
  }

  function bilinear(values, w, h, fx, fy) {
    fx = Math.min(Math.max(fx, 0), w - 1);
    fy = Math.min(Math.max(fy, 0), h - 1);
    const i0 = Math.min(Math.floor(fx), w - 2);
    const j0 = Math.min(Math.floor(fy), h - 2);
    const tx = fx - i0, ty = fy - j0;
    const k = i0 + w * j0;
    const s = values[k] * (1 - tx) + values[k + 1] * tx;
    const n = values[k + w] * (1 - tx) + values[k + w + 1] * tx;
    return s * (1 - ty) + n * ty;
  }

  /** Central-difference slopes at cell centres (interpolated, they shade smoothly). */
  function gradients(t) {
    const { width: w, height: h, elevation_m: e, cell_size_m: c } = t;
    const gx = new Float64Array(w * h), gy = new Float64Array(w * h);
    for (let j = 0; j < h; j++) {
      for (let i = 0; i < w; i++) {
        const il = Math.max(i - 1, 0), ir = Math.min(i + 1, w - 1);
        const jd = Math.max(j - 1, 0), ju = Math.min(j + 1, h - 1);
        gx[i + w * j] = (e[ir + w * j] - e[il + w * j]) / ((ir - il) * c);
        gy[i + w * j] = (e[i + w * ju] - e[i + w * jd]) / ((ju - jd) * c);
      }
    }
    return { gx, gy };
  }

  // ---------------------------------------------------------------- map drawing

  const layers = ['map-terrain', 'map-plan', 'map-path', 'map-transit', 'map-ui'];

  /** Size the map to the terrain's aspect and every canvas to its pixels. */
  function layout() {
    if (!state.terrain) return;
    const t = state.terrain;
    const ex = t.width * t.cell_size_m, ey = t.height * t.cell_size_m;
    const wrap = $('map-wrap');
    const width = wrap.clientWidth;
    const height = Math.round(Math.min(width * ey / ex, Math.max(320, window.innerHeight * 0.62)));
    wrap.style.height = `${height}px`;
    const dpr = window.devicePixelRatio || 1;
    const pad = 10;
    const s = Math.min((width - 2 * pad) / ex, (height - 2 * pad) / ey);
    state.view = { s, ox: (width - ex * s) / 2, oy: (height - ey * s) / 2, ex, ey, width, height, dpr };
    for (const id of layers) {
      const c = $(id);
      c.width = Math.round(width * dpr);
      c.height = Math.round(height * dpr);
    }
    drawTerrain();
    draw();
  }

  const toScreen = (p) => [state.view.ox + p[0] * state.view.s, state.view.oy + (state.view.ey - p[1]) * state.view.s];
  const toWorld = (sx, sy) => [(sx - state.view.ox) / state.view.s, state.view.ey - (sy - state.view.oy) / state.view.s];

  function context(id) {
    const c = $(id);
    const ctx = c.getContext('2d');
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.clearRect(0, 0, c.width, c.height);
    ctx.setTransform(state.view.dpr, 0, 0, state.view.dpr, 0, 0);
    return ctx;
  }

  /** Elevation tints under a hillshade (light from the north-west) with contour lines. */
  function drawTerrain() {
    const t = state.terrain, v = state.view, g = state.grad;
    const c = $('map-terrain');
    const ctx = c.getContext('2d');
    const W = c.width, H = c.height;
    const img = ctx.createImageData(W, H);
    const px = v.s * v.dpr; // backing pixels per metre
    const span = Math.max(t.max_m - t.min_m, 1e-9);
    const interval = niceStep(span, 12);
    const az = 315 * Math.PI / 180, alt = 45 * Math.PI / 180;
    const L = [Math.sin(az) * Math.cos(alt), Math.cos(az) * Math.cos(alt), Math.sin(alt)];
    const fx0 = (0 - v.ox * v.dpr) / px, fy0 = v.ey + (v.oy * v.dpr) / px; // world at pixel (0, 0)
    const cell = t.cell_size_m;
    for (let py = 0; py < H; py++) {
      const y = fy0 - (py + 0.5) / px;
      if (y < 0 || y > v.ey) continue;
      const gyf = y / cell - 0.5;
      for (let qx = 0; qx < W; qx++) {
        const x = fx0 + (qx + 0.5) / px;
        if (x < 0 || x > v.ex) continue;
        const gxf = x / cell - 0.5;
        const z = bilinear(t.elevation_m, t.width, t.height, gxf, gyf);
        const dx = bilinear(g.gx, t.width, t.height, gxf, gyf);
        const dy = bilinear(g.gy, t.width, t.height, gxf, gyf);
        const n = 1 / Math.sqrt(dx * dx + dy * dy + 1);
        const shade = Math.max(0, (-dx * L[0] - dy * L[1] + L[2]) * n);
        let col = ramp(ELEVATION, (z - t.min_m) / span);
        let k = 0.45 + 0.62 * shade;
        // A contour where the nearest multiple of the interval is within a pixel.
        const f = z / interval - Math.floor(z / interval);
        const slopePx = Math.sqrt(dx * dx + dy * dy) / px;
        if (Math.min(f, 1 - f) * interval < 0.7 * slopePx) {
          k *= Math.round(z / interval) % 5 === 0 ? 0.72 : 0.86;
        }
        const o = 4 * (qx + W * py);
        img.data[o] = Math.min(255, col[0] * k);
        img.data[o + 1] = Math.min(255, col[1] * k);
        img.data[o + 2] = Math.min(255, col[2] * k);
        img.data[o + 3] = 255;
      }
    }
    ctx.putImageData(img, 0, 0);
    $('elev-lo').textContent = `${fmt(t.min_m, 0)} m`;
    $('elev-hi').textContent = `${fmt(t.max_m, 0)} m`;
    $('elev-bar').style.background = gradientCss(ELEVATION);
  }

  function draw() {
    if (!state.view) return;
    drawPlan();
    drawPath();
    drawTransit();
    drawUi();
    drawProfile();
  }

  /** With a home: both transit legs dashed in magenta on a dark casing, home a diamond. */
  const TRANSIT = '#d63ad6';
  function drawTransit() {
    const ctx = context('map-transit');
    const r = state.result;
    if (r && !state.stale && r.fleet) fleet.drawMap(ctx, r.fleet);
    const t = r && !state.stale && r.transit;
    if (!t) return;
    ctx.lineJoin = 'round';
    ctx.lineCap = 'butt';
    for (const leg of [t.out, t.back]) {
      polyline(ctx, leg, false);
      ctx.setLineDash([]);
      ctx.strokeStyle = 'rgba(17, 17, 17, 0.6)';
      ctx.lineWidth = 4.5;
      ctx.stroke();
      ctx.setLineDash([8, 5]);
      ctx.strokeStyle = TRANSIT;
      ctx.lineWidth = 2.6;
      ctx.stroke();
    }
    ctx.setLineDash([]);
    const [hx, hy] = toScreen(t.home);
    ctx.fillStyle = TRANSIT; ctx.strokeStyle = '#111'; ctx.lineWidth = 2;
    ctx.beginPath();
    ctx.moveTo(hx, hy - 8); ctx.lineTo(hx + 8, hy); ctx.lineTo(hx, hy + 8); ctx.lineTo(hx - 8, hy); ctx.closePath();
    ctx.fill(); ctx.stroke();
  }

  function polyline(ctx, pts, close) {
    ctx.beginPath();
    pts.forEach((p, i) => {
      const [sx, sy] = toScreen(p);
      if (i === 0) ctx.moveTo(sx, sy); else ctx.lineTo(sx, sy);
    });
    if (close) ctx.closePath();
  }

  /** Obstacles, the area, the zigzag, a scale bar and the north arrow. */
  function drawPlan() {
    const ctx = context('map-plan');
    const obstacles = (state.request && state.request.map.obstacles) || [];
    for (const o of obstacles) {
      polyline(ctx, o.polygon, true);
      ctx.fillStyle = 'rgba(40, 40, 40, 0.55)';
      ctx.fill();
      ctx.strokeStyle = '#111';
      ctx.lineWidth = 1;
      ctx.stroke();
    }
    if (state.area.length) {
      const closed = !state.drawing && state.area.length >= 3;
      polyline(ctx, state.area, closed);
      if (closed) {
        ctx.fillStyle = 'rgba(255, 255, 255, 0.16)';
        ctx.fill();
      }
      ctx.lineJoin = 'round';
      ctx.strokeStyle = '#24384f';
      ctx.lineWidth = 4;
      ctx.stroke();
      ctx.strokeStyle = '#ffffff';
      ctx.lineWidth = 2;
      ctx.stroke();
    }
    zones.drawPlan(ctx);
    const r = state.result;
    if (r && !state.stale) {
      polyline(ctx, r.zigzag, false);
      ctx.setLineDash([5, 4]);
      ctx.strokeStyle = 'rgba(36, 56, 79, 0.85)';
      ctx.lineWidth = 1.3;
      ctx.stroke();
      ctx.setLineDash([]);
    }
    drawScale(ctx);
  }

  function drawScale(ctx) {
    const v = state.view;
    const metres = niceStep(v.ex / 5, 1);
    const len = metres * v.s;
    const x = v.ox + 12, y = v.oy + v.ey * v.s - 14;
    ctx.fillStyle = 'rgba(255, 255, 255, 0.8)';
    ctx.fillRect(x - 6, y - 16, len + 12, 24);
    ctx.strokeStyle = '#1f2933';
    ctx.lineWidth = 2;
    ctx.beginPath();
    ctx.moveTo(x, y - 4); ctx.lineTo(x, y); ctx.lineTo(x + len, y); ctx.lineTo(x + len, y - 4);
    ctx.stroke();
    ctx.fillStyle = '#1f2933';
    ctx.font = '11px system-ui, sans-serif';
    ctx.textAlign = 'center';
    ctx.fillText(`${metres} m`, x + len / 2, y - 5);
    // North arrow, top right.
    const nx = v.ox + v.ex * v.s - 18, ny = v.oy + 14;
    ctx.fillStyle = 'rgba(255, 255, 255, 0.8)';
    ctx.fillRect(nx - 10, ny - 6, 20, 34);
    ctx.fillStyle = '#1f2933';
    ctx.beginPath();
    ctx.moveTo(nx, ny); ctx.lineTo(nx + 6, ny + 14); ctx.lineTo(nx - 6, ny + 14); ctx.closePath();
    ctx.fill();
    ctx.fillText('N', nx, ny + 26);
  }

  /** The FM² path, each segment coloured by its height error, on a dark casing. */
  function drawPath() {
    const ctx = context('map-path');
    const r = state.result;
    // A fleet's top-level path joins every vehicle's survey: fleet.js draws each share instead.
    if (!r || state.stale || !state.ground || r.fleet) return;
    const level = r.flight_level.target_m;
    const range = errorRange();
    ctx.lineJoin = 'round';
    ctx.lineCap = 'round';
    polyline(ctx, r.path, false);
    ctx.strokeStyle = 'rgba(17, 17, 17, 0.75)';
    ctx.lineWidth = 5;
    ctx.stroke();
    ctx.lineWidth = 2.6;
    for (let i = 1; i < r.path.length; i++) {
      const a = r.path[i - 1], b = r.path[i];
      const err = ((a[2] - state.ground[i - 1]) + (b[2] - state.ground[i])) / 2 - level;
      ctx.strokeStyle = css(ramp(ERROR, 0.5 + err / (2 * range)));
      const [ax, ay] = toScreen(a), [bx, by] = toScreen(b);
      ctx.beginPath();
      ctx.moveTo(ax, ay);
      ctx.lineTo(bx, by);
      ctx.stroke();
    }
    if (r.survey) {
      ctx.fillStyle = '#ffffff';
      ctx.strokeStyle = '#1565c0';
      ctx.lineWidth = 1.2;
      for (const p of r.survey.photos) {
        const [x, y] = toScreen(p.position);
        ctx.beginPath();
        ctx.arc(x, y, 2.6, 0, 2 * Math.PI);
        ctx.fill();
        ctx.stroke();
      }
    }
    $('err-lo').textContent = `−${range} m`;
    $('err-hi').textContent = `+${range} m`;
    $('err-bar').style.background = gradientCss(ERROR);
  }

  /** Vertex handles, the drawing's rubber band, start and goal, the profile's marker. */
  function drawUi() {
    const ctx = context('map-ui');
    const pts = state.area;
    if (state.drawing && pts.length && state.hover) {
      const [ax, ay] = toScreen(pts[pts.length - 1]), [bx, by] = toScreen(state.hover);
      ctx.setLineDash([4, 4]);
      ctx.strokeStyle = '#ffffff';
      ctx.lineWidth = 1.5;
      ctx.beginPath(); ctx.moveTo(ax, ay); ctx.lineTo(bx, by); ctx.stroke();
      ctx.setLineDash([]);
    }
    for (const p of pts) {
      const [x, y] = toScreen(p);
      ctx.fillStyle = '#ffffff';
      ctx.strokeStyle = '#24384f';
      ctx.lineWidth = 1.5;
      ctx.beginPath(); ctx.arc(x, y, 4, 0, 2 * Math.PI); ctx.fill(); ctx.stroke();
    }
    zones.drawUi(ctx);
    const r = state.result;
    if (r && !state.stale && r.path.length && !r.fleet) {
      const [sx, sy] = toScreen(r.path[0]);
      ctx.fillStyle = '#2ca25f'; ctx.strokeStyle = '#111'; ctx.lineWidth = 2;
      ctx.beginPath(); ctx.arc(sx, sy, 6, 0, 2 * Math.PI); ctx.fill(); ctx.stroke();
      const [gx, gy] = toScreen(r.path[r.path.length - 1]);
      ctx.fillStyle = '#ffffff';
      ctx.fillRect(gx - 5, gy - 5, 10, 10); ctx.strokeRect(gx - 5, gy - 5, 10, 10);
    }
    drawReplan(ctx);
    if (state.marker != null && r) {
      const [mx, my] = toScreen(profiled().path[state.marker]);
      ctx.strokeStyle = '#111'; ctx.lineWidth = 2;
      ctx.beginPath(); ctx.arc(mx, my, 8, 0, 2 * Math.PI); ctx.stroke();
      ctx.strokeStyle = '#fff'; ctx.lineWidth = 1;
      ctx.beginPath(); ctx.arc(mx, my, 8, 0, 2 * Math.PI); ctx.stroke();
    }
  }

  // ---------------------------------------------------------------- profile (Fig. 11)

  const PROFILE = { path: '#c0392b', ideal: '#1a7f37', terrain: '#b69c74', edge: '#7a6344', error: '#3d4b5c' };

  function niceStep(range, count) {
    const raw = range / Math.max(count, 1);
    const p = 10 ** Math.floor(Math.log10(raw || 1));
    const f = raw / p;
    return (f < 1.5 ? 1 : f < 3 ? 2 : f < 7 ? 5 : 10) * p;
  }

  function ticks(lo, hi, count) {
    const s = niceStep(hi - lo, count);
    const out = [];
    for (let v = Math.ceil(lo / s) * s; v <= hi + s * 1e-9; v += s) out.push(Number(v.toFixed(9)));
    return out;
  }

  /** The path the profile shows: a fleet's picked sortie, or the result's path. */
  function profiled() {
    return fleet.profile() || { path: state.result.path, ground: state.ground };
  }

  function drawProfile() {
    const c = $('profile');
    const dpr = window.devicePixelRatio || 1;
    const W = c.clientWidth, H = c.clientHeight;
    c.width = Math.round(W * dpr);
    c.height = Math.round(H * dpr);
    const ctx = c.getContext('2d');
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.clearRect(0, 0, W, H);
    ctx.font = '11px system-ui, sans-serif';
    const r = state.result;
    if (!r || state.stale || !state.ground) {
      ctx.fillStyle = '#5f6b7a';
      ctx.textAlign = 'center';
      ctx.fillText(state.stale ? 'The settings changed: plan again to see the profile.'
        : 'The altitude profile appears once a plan has succeeded.', W / 2, H / 2);
      state.profile = null;
      return;
    }
    const { path: P, ground: G } = profiled();
    const level = r.flight_level.target_m;
    const dist = [0];
    for (let i = 1; i < P.length; i++) {
      const a = P[i - 1], b = P[i];
      dist.push(dist[i - 1] + Math.hypot(b[0] - a[0], b[1] - a[1], b[2] - a[2]));
    }
    const total = dist[dist.length - 1] || 1;
    let lo = Infinity, hi = -Infinity;
    P.forEach((p, i) => { lo = Math.min(lo, G[i]); hi = Math.max(hi, p[2], G[i] + level); });
    const m = Math.max((hi - lo) * 0.06, 1);
    lo -= m; hi += m;
    const L = 56, R = 12, T = 24, gap = 26, errH = 56, B = 30;
    const mainH = H - T - gap - errH - B;
    const X = (d) => L + (d / total) * (W - L - R);
    const Y = (z) => T + (hi - z) / (hi - lo) * mainH;
    const errT = T + mainH + gap;
    const errs = P.map((p, i) => p[2] - G[i] - level);
    const er = Math.max(0.5, ...errs.map(Math.abs)) * 1.1;
    const EY = (e) => errT + (er - e) / (2 * er) * errH;

    // Grid and axes.
    ctx.strokeStyle = '#e3e7eb';
    ctx.lineWidth = 1;
    ctx.fillStyle = '#5f6b7a';
    ctx.textAlign = 'right';
    ctx.textBaseline = 'middle';
    for (const z of ticks(lo, hi, 5)) {
      ctx.beginPath(); ctx.moveTo(L, Y(z)); ctx.lineTo(W - R, Y(z)); ctx.stroke();
      ctx.fillText(`${z}`, L - 6, Y(z));
    }
    for (const e of [-er / 1.1, 0, er / 1.1]) {
      ctx.beginPath(); ctx.moveTo(L, EY(e)); ctx.lineTo(W - R, EY(e)); ctx.stroke();
      ctx.fillText(e === 0 ? '0' : `${e > 0 ? '+' : '−'}${fmt(Math.abs(e), 1)}`, L - 6, EY(e));
    }
    ctx.textAlign = 'center';
    ctx.textBaseline = 'top';
    for (const d of ticks(0, total, 8)) {
      ctx.beginPath(); ctx.moveTo(X(d), T); ctx.lineTo(X(d), errT + errH); ctx.stroke();
      ctx.fillText(`${d}`, X(d), errT + errH + 4);
    }
    ctx.fillText('distance flown along the path (m)', L + (W - L - R) / 2, H - 12);
    ctx.save();
    ctx.translate(12, T + mainH / 2);
    ctx.rotate(-Math.PI / 2);
    ctx.fillText('altitude (m)', 0, -6);
    ctx.restore();

    // Terrain under the path, filled.
    ctx.beginPath();
    ctx.moveTo(X(0), Y(lo));
    P.forEach((_, i) => ctx.lineTo(X(dist[i]), Y(G[i])));
    ctx.lineTo(X(total), Y(lo));
    ctx.closePath();
    ctx.fillStyle = PROFILE.terrain;
    ctx.fill();
    ctx.beginPath();
    P.forEach((_, i) => (i ? ctx.lineTo(X(dist[i]), Y(G[i])) : ctx.moveTo(X(0), Y(G[0]))));
    ctx.strokeStyle = PROFILE.edge;
    ctx.lineWidth = 1;
    ctx.stroke();

    // The path, then the ideal path (dashed, on top: they nearly coincide).
    ctx.lineJoin = 'round';
    ctx.beginPath();
    P.forEach((p, i) => (i ? ctx.lineTo(X(dist[i]), Y(p[2])) : ctx.moveTo(X(0), Y(p[2]))));
    ctx.strokeStyle = PROFILE.path;
    ctx.lineWidth = 2;
    ctx.stroke();
    ctx.beginPath();
    P.forEach((_, i) => (i ? ctx.lineTo(X(dist[i]), Y(G[i] + level)) : ctx.moveTo(X(0), Y(G[0] + level))));
    ctx.setLineDash([6, 5]);
    ctx.strokeStyle = PROFILE.ideal;
    ctx.lineWidth = 1.4;
    ctx.stroke();
    ctx.setLineDash([]);

    // Height error strip.
    ctx.beginPath();
    errs.forEach((e, i) => (i ? ctx.lineTo(X(dist[i]), EY(e)) : ctx.moveTo(X(0), EY(e))));
    ctx.strokeStyle = PROFILE.error;
    ctx.lineWidth = 1.2;
    ctx.stroke();
    ctx.textAlign = 'left';
    ctx.textBaseline = 'bottom';
    ctx.fillStyle = '#5f6b7a';
    ctx.fillText('height error z − (ground + Lw) (m)', L + 4, errT - 3);

    // Legend.
    const items = [['FM² path', PROFILE.path, false], [`ideal: ground + ${level} m`, PROFILE.ideal, true], ['terrain', PROFILE.terrain, false]];
    let lx = L;
    ctx.textBaseline = 'middle';
    for (const [label, colour, dashed] of items) {
      ctx.strokeStyle = colour;
      ctx.lineWidth = label === 'terrain' ? 8 : 2;
      ctx.setLineDash(dashed ? [5, 3] : []);
      ctx.beginPath(); ctx.moveTo(lx, 11); ctx.lineTo(lx + 22, 11); ctx.stroke();
      ctx.setLineDash([]);
      ctx.fillStyle = '#1f2933';
      ctx.fillText(label, lx + 28, 11);
      lx += 40 + ctx.measureText(label).width;
    }
    state.profile = { X, dist, total, L, R, W, T, bottom: errT + errH };

    if (state.marker != null) {
      const i = state.marker;
      ctx.strokeStyle = 'rgba(31, 41, 51, 0.6)';
      ctx.lineWidth = 1;
      ctx.beginPath(); ctx.moveTo(X(dist[i]), T); ctx.lineTo(X(dist[i]), errT + errH); ctx.stroke();
      const text = `${fmt(dist[i], 0)} m: z ${fmt(P[i][2], 1)} m, ground ${fmt(G[i], 1)} m, error ${errs[i] >= 0 ? '+' : ''}${fmt(errs[i], 2)} m`;
      ctx.font = '12px system-ui, sans-serif';
      const tw = ctx.measureText(text).width;
      const tx = Math.min(Math.max(X(dist[i]) + 8, L), W - R - tw - 8);
      ctx.fillStyle = 'rgba(255, 255, 255, 0.92)';
      ctx.fillRect(tx - 4, T + 2, tw + 8, 18);
      ctx.fillStyle = '#1f2933';
      ctx.textAlign = 'left';
      ctx.fillText(text, tx, T + 11);
    }
  }

  function profileHover(event) {
    const p = state.profile;
    if (!p) return;
    const rect = $('profile').getBoundingClientRect();
    const x = event.clientX - rect.left;
    if (x < p.L || x > p.W - p.R) return profileLeave();
    const d = ((x - p.L) / (p.W - p.L - p.R)) * p.total;
    let lo = 0, hi = p.dist.length - 1;
    while (hi - lo > 1) {
      const mid = (lo + hi) >> 1;
      if (p.dist[mid] < d) lo = mid; else hi = mid;
    }
    state.marker = d - p.dist[lo] < p.dist[hi] - d ? lo : hi;
    $('profile').dataset.marker = String(state.marker);
    drawProfile();
    drawUi();
  }

  function profileLeave() {
    if (state.marker == null) return;
    state.marker = null;
    delete $('profile').dataset.marker;
    drawProfile();
    drawUi();
  }

  // ---------------------------------------------------------------- drawing the area

  function pointer(event) {
    const rect = $('map-wrap').getBoundingClientRect();
    return [event.clientX - rect.left, event.clientY - rect.top];
  }

  function clampToMap(p) {
    return [Math.min(Math.max(p[0], 0), state.view.ex), Math.min(Math.max(p[1], 0), state.view.ey)];
  }

  function nearestVertex(sx, sy) {
    let best = -1, bestD = 8;
    state.area.forEach((p, i) => {
      const [x, y] = toScreen(p);
      const d = Math.hypot(x - sx, y - sy);
      if (d < bestD) { best = i; bestD = d; }
    });
    return best;
  }

  function areaChanged() {
    state.areaSpecEdited = true;
    invalidate();
    syncAreaText();
  }

  /** The inputs changed: the shown result no longer belongs to them. */
  function invalidate() {
    if (state.result && !state.stale) {
      state.stale = true;
      state.marker = null;
      markStale();
      setState('ready', 'Changed since the last plan: plan again.');
    }
    replanButtons();
    draw();
  }

  /** The shown result belongs to other inputs: dim it and withhold its files. */
  function markStale() {
    document.querySelector('.results').classList.toggle('stale', state.stale);
    $('fleet-panel').classList.toggle('stale', state.stale);
    if (state.stale) {
      setDownloads(null);
      $('dl-note').textContent = 'The area or the settings changed: plan again to download.';
    }
  }

  function startDrawing() {
    if (!state.view) return;
    if (state.zoneDrawing) zones.finish(true);
    state.drawing = !state.drawing;
    if (state.drawing) {
      state.area = [];
      areaChanged();
    } else {
      finishDrawing();
    }
    $('draw-area').setAttribute('aria-pressed', String(state.drawing));
    $('map-wrap').classList.toggle('drawing', state.drawing);
    $('area-note').textContent = state.drawing
      ? 'Drawing: click to add vertices; double-click or Enter to finish, Backspace to undo.'
      : 'Click “Draw a new area”, or drag a vertex to move it.';
    draw();
  }

  function finishDrawing() {
    state.drawing = false;
    state.hover = null;
    $('draw-area').setAttribute('aria-pressed', 'false');
    $('map-wrap').classList.remove('drawing');
    $('area-note').textContent = state.area.length >= 3
      ? 'Drag a vertex to move it, or draw a new area.'
      : 'An area needs at least 3 vertices: draw again.';
    draw();
  }

  function onMapDown(event) {
    if (!state.view || event.button !== 0) return;
    if (state.drawObstacle) return obstacleDown(event);
    if (state.zoneDrawing) return zones.down(event);
    const [sx, sy] = pointer(event);
    if (state.drawing) {
      const p = clampToMap(toWorld(sx, sy));
      const last = state.area[state.area.length - 1];
      // The second click of a double-click lands on the vertex just added.
      if (last) {
        const [lx, ly] = toScreen(last);
        if (Math.hypot(lx - sx, ly - sy) < 5) return;
      }
      state.area.push(p);
      areaChanged();
      return;
    }
    const i = nearestVertex(sx, sy);
    if (i >= 0) {
      state.drag = i;
      $('map-wrap').classList.add('dragging');
      event.preventDefault();
    }
  }

  function onMapMove(event) {
    if (!state.view) return;
    const [sx, sy] = pointer(event);
    const w = toWorld(sx, sy);
    const inside = w[0] >= 0 && w[1] >= 0 && w[0] <= state.view.ex && w[1] <= state.view.ey;
    $('cursor').textContent = inside && state.terrain
      ? `x ${fmt(w[0], 0)} m, y ${fmt(w[1], 0)} m, ground ${fmt(groundAt(w[0], w[1]), 1)} m`
      : '';
    if (state.box) {
      state.box[1] = clampToMap(w);
      drawUi();
    } else if (state.drag >= 0) {
      state.area[state.drag] = clampToMap(w);
      areaChanged();
    } else if (state.drawing || state.zoneDrawing) {
      state.hover = clampToMap(w);
      drawUi();
    }
  }

  function onMapUp() {
    if (state.box) obstacleUp();
    if (state.drag >= 0) {
      state.drag = -1;
      $('map-wrap').classList.remove('dragging');
    }
  }

  function undoVertex() {
    if (!state.area.length) return;
    state.area.pop();
    areaChanged();
  }

  function syncAreaText() {
    $('area-text').value = state.area.map((p) => `${fmt(p[0], 1)} ${fmt(p[1], 1)}`).join('\n');
  }

  function applyAreaText() {
    clearError();
    const text = $('area-text').value.trim();
    let pts = [];
    try {
      if (text.startsWith('[')) {
        pts = JSON.parse(text);
      } else {
        pts = text.split('\n').filter((l) => l.trim()).map((line, n) => {
          const nums = line.trim().split(/[\s,;]+/).map(Number);
          if (nums.length !== 2 || nums.some((v) => !Number.isFinite(v))) {
            throw new Error(`line ${n + 1} should hold two numbers, x and y: “${line.trim()}”`);
          }
          return nums;
        });
      }
      if (!Array.isArray(pts) || pts.some((p) => !Array.isArray(p) || p.length !== 2 || !p.every(Number.isFinite))) {
        throw new Error('give the vertices as [[x, y], …] or one “x y” pair a line');
      }
    } catch (e) {
      $('area-text').setAttribute('aria-invalid', 'true');
      return showError(new Problem({ title: 'The coordinates cannot be read', detail: e.message }));
    }
    state.drawing = false;
    state.area = pts.map((p) => [Number(p[0]), Number(p[1])]);
    areaChanged();
    finishDrawing();
    setState('ready', 'Area updated.');
  }

  // ---------------------------------------------------------------- replanning

  /** The new obstacles (no-fly columns, [[x, y]] boxes) and the last replan's answer. */
  state.obstacles = [];
  state.replanned = null;
  const NO_FLY_TOP_M = 100000;

  function replanButtons() {
    // A fleet's top-level path is every vehicle's survey joined: no one UAV flies it.
    const ok = !!(state.result && !state.stale && state.result.path.length && !state.result.fleet);
    $('draw-obstacle').disabled = !ok;
    $('replan').disabled = !ok || !state.obstacles.length;
    $('clear-obstacles').disabled = !state.obstacles.length;
  }

  function clearReplan() {
    state.obstacles = [];
    state.replanned = null;
    state.box = null;
    setObstacleDrawing(false);
    $('replan-summary').hidden = true;
    replanButtons();
  }

  function setObstacleDrawing(on) {
    state.drawObstacle = on;
    $('draw-obstacle').setAttribute('aria-pressed', String(on));
    $('map-wrap').classList.toggle('obstacle', on);
  }

  function obstacleDown(event) {
    const [sx, sy] = pointer(event);
    const p = clampToMap(toWorld(sx, sy));
    state.box = [p, p];
    event.preventDefault();
  }

  function obstacleUp() {
    const [a, b] = state.box;
    state.box = null;
    const lo = [Math.min(a[0], b[0]), Math.min(a[1], b[1])], hi = [Math.max(a[0], b[0]), Math.max(a[1], b[1])];
    if (hi[0] - lo[0] >= 1 && hi[1] - lo[1] >= 1) {
      state.obstacles.push([lo, [hi[0], lo[1]], hi, [lo[0], hi[1]]].map((p) => [round(p[0]), round(p[1])]));
      state.replanned = null;
    }
    setObstacleDrawing(false);
    replanButtons();
    drawUi();
  }

  /** The path's point about 300 m before the first new obstacle, where the UAV replans. */
  function replanFrom(path) {
    const o = state.obstacles[0];
    const c = [(o[0][0] + o[2][0]) / 2, (o[0][1] + o[2][1]) / 2];
    let near = 0, best = Infinity;
    path.forEach((p, i) => {
      const d = Math.hypot(p[0] - c[0], p[1] - c[1]);
      if (d < best) { best = d; near = i; }
    });
    let k = near, run = 0;
    while (k > 0 && run < 300) {
      run += Math.hypot(path[k][0] - path[k - 1][0], path[k][1] - path[k - 1][1]);
      k -= 1;
    }
    // The replan measures the UAV against the zigzag, which the path leaves at turns
    // and on the connections between cells round a no-fly zone: go back to where
    // the path flies a band, 30 m or more from its ends.
    const bands = state.result.bands || [];
    const onBand = (p) => bands.some((b) => toSegment(p, b.start, b.end) < 5
      && Math.hypot(p[0] - b.start[0], p[1] - b.start[1]) > 30 && Math.hypot(p[0] - b.end[0], p[1] - b.end[1]) > 30);
    let j = k;
    while (j > 0 && !onBand(path[j])) j -= 1;
    return onBand(path[j]) ? j : k;
  }

  function toSegment(p, a, b) {
    const dx = b[0] - a[0], dy = b[1] - a[1];
    const t = Math.max(0, Math.min(1, ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / (dx * dx + dy * dy || 1)));
    return Math.hypot(p[0] - a[0] - t * dx, p[1] - a[1] - t * dy);
  }

  async function replan() {
    clearError();
    const r = state.result;
    if (!r || !state.obstacles.length) return;
    // The plan's own fields that a replan takes (not a fleet's, say).
    const { map, area, params, no_fly: noFly } = currentRequest();
    const body = { map, area, params };
    if (noFly) body.no_fly = noFly;
    body.alpha_deg = r.alpha_deg;
    body.position = r.path[replanFrom(r.path)];
    body.obstacles = state.obstacles.map((polygon) => ({ polygon, top_m: NO_FLY_TOP_M }));
    body.old_path = r.path;
    try {
      setState('planning', 'Replanning…');
      const { data: answer } = await api('POST', '/v1/replan', body);
      state.replanned = answer;
      showReplan(answer);
      setState('done', 'Replanned around the new obstacles.');
    } catch (e) {
      state.replanned = null;
      $('replan-summary').hidden = true;
      showError(e, 'The replan');
    }
    drawUi();
  }

  function showReplan(a) {
    const d = a.detour;
    const rows = [
      ['Added length', `${fmt(a.changes.added_length_m, 1)} m`],
      ['Replan time', `${fmt(a.timings_ms.total, 1)} ms`],
    ];
    if (d) {
      rows.push(['Ways', d.stretches.map((s) => s.way).join(', ')]);
      rows.push(['Left uncovered', `${fmt(d.uncovered_m2, 0)} m²`]);
      const w = d.stretches.map((s) => s.window).find(Boolean);
      if (w) rows.push(['Detour window', `${w.columns[0]} × ${w.columns[1]} cells`]);
    }
    $('replan-summary').replaceChildren(...pairs(rows));
    $('replan-summary').hidden = false;
    $('replan-summary').dataset.ways = d ? d.stretches.map((s) => s.way).join(',') : 'corridor';
  }

  const OBSTACLE = '#d62728', DETOUR = '#ff9f1c';
  function drawReplan(ctx) {
    const boxes = state.obstacles.slice();
    if (state.box) {
      const [a, b] = state.box;
      boxes.push([a, [b[0], a[1]], b, [a[0], b[1]]]);
    }
    for (const o of boxes) {
      ctx.fillStyle = 'rgba(214, 39, 40, 0.35)';
      ctx.strokeStyle = OBSTACLE; ctx.lineWidth = 2;
      polyline(ctx, o, true);
      ctx.fill(); ctx.stroke();
    }
    const a = state.replanned;
    if (!a) return;
    ctx.strokeStyle = DETOUR; ctx.lineWidth = 3;
    polyline(ctx, a.path.map((p) => [p[0], p[1]]), false);
    ctx.stroke();
    const [ux, uy] = toScreen(a.path[0]);
    ctx.fillStyle = DETOUR; ctx.strokeStyle = '#111'; ctx.lineWidth = 2;
    ctx.beginPath(); ctx.arc(ux, uy, 6, 0, 2 * Math.PI); ctx.fill(); ctx.stroke();
  }

  // ---------------------------------------------------------------- DEM files

  /** Base64 of bytes, in slices small enough for String.fromCharCode. */
  function base64(bytes) {
    let text = '';
    for (let i = 0; i < bytes.length; i += 0x8000) {
      text += String.fromCharCode.apply(null, bytes.subarray(i, i + 0x8000));
    }
    return btoa(text);
  }

  /**
   * A dropped or opened GeoTIFF or .hgt becomes the map: the service resamples it
   * whole into a frame at its south-west corner, and the request keeps that origin so
   * the area drawn in metres is planned in the same frame.
   */
  async function useDemFile(file) {
    clearError();
    try {
      setState('loading', `Reading ${file.name}…`);
      const bytes = new Uint8Array(await file.arrayBuffer());
      const tiff = bytes.length > 1 && ((bytes[0] === 0x49 && bytes[1] === 0x49) || (bytes[0] === 0x4d && bytes[1] === 0x4d));
      const map = tiff ? { geotiff: base64(bytes) } : { hgt: { data: base64(bytes), name: file.name } };
      await useRequest({ map, area: { polygon: [] }, params: {} },
        `${file.name}: draw the area to cover, then plan.`);
      if (state.terrain.origin) state.request.map.origin = state.terrain.origin;
      const d = state.terrain;
      $('scenario-note').textContent = `${file.name}: a ${d.width} × ${d.height} grid of ${round(d.cell_size_m)} m cells, `
        + `${round(d.min_m)}–${round(d.max_m)} m. Draw the area to cover, then plan.`;
      startDrawing();
    } catch (e) {
      showError(e, file.name);
    }
  }

  // ---------------------------------------------------------------- pasting

  async function applyPaste() {
    clearError();
    let request;
    try {
      request = JSON.parse($('paste-text').value);
    } catch (e) {
      $('paste-text').setAttribute('aria-invalid', 'true');
      return showError(new Problem({ title: 'The pasted text is not valid JSON', detail: e.message }));
    }
    try {
      await useRequest(request, 'A pasted request.');
      $('paste-box').hidden = true;
      $('toggle-paste').setAttribute('aria-expanded', 'false');
    } catch (e) {
      showError(e, 'The pasted request');
    }
  }

  function showRequest() {
    if (!state.request) return;
    try {
      $('paste-text').value = JSON.stringify(currentRequest());
    } catch (e) {
      showError(e);
    }
  }

  // ---------------------------------------------------------------- wiring

  function init() {
    const shared = {
      state, $, toScreen, toWorld, pointer, clampToMap, polyline, invalidate, draw, drawUi,
      finishDrawing, fmt, round, pairs, niceStep, download, api, drawProfile,
    };
    zones = window.Fm2coverZones(shared);
    fleet = window.Fm2coverFleet(shared);
    zones.init();
    $('token').value = state.token;
    $('token').addEventListener('change', () => {
      state.token = $('token').value.trim();
      sessionStorage.setItem('fm2cover-token', state.token);
    });
    $('token-form').addEventListener('submit', (e) => { e.preventDefault(); $('token').dispatchEvent(new Event('change')); });
    $('load-example').addEventListener('click', loadExample);
    $('toggle-paste').addEventListener('click', () => {
      const box = $('paste-box');
      box.hidden = !box.hidden;
      $('toggle-paste').setAttribute('aria-expanded', String(!box.hidden));
      if (!box.hidden) $('paste-text').focus();
    });
    $('paste-apply').addEventListener('click', applyPaste);
    $('open-dem').addEventListener('click', () => $('dem-file').click());
    $('dem-file').addEventListener('change', () => {
      const f = $('dem-file').files[0];
      if (f) useDemFile(f);
      $('dem-file').value = '';
    });
    document.addEventListener('dragover', (e) => { e.preventDefault(); });
    document.addEventListener('drop', (e) => {
      e.preventDefault();
      const f = e.dataTransfer && e.dataTransfer.files[0];
      if (f) useDemFile(f);
    });
    $('show-request').addEventListener('click', showRequest);
    $('draw-area').addEventListener('click', startDrawing);
    $('undo-vertex').addEventListener('click', undoVertex);
    $('clear-area').addEventListener('click', () => { state.area = []; areaChanged(); });
    $('area-apply').addEventListener('click', applyAreaText);
    $('plan').addEventListener('click', plan);
    $('draw-obstacle').addEventListener('click', () => setObstacleDrawing(!state.drawObstacle));
    $('replan').addEventListener('click', replan);
    $('clear-obstacles').addEventListener('click', () => { clearReplan(); drawUi(); });
    $('cancel').addEventListener('click', cancel);
    for (const input of inputs()) {
      input.addEventListener('input', () => { input.removeAttribute('aria-invalid'); invalidate(); });
    }
    $('params').addEventListener('submit', (e) => { e.preventDefault(); plan(); });
    $('f-camera').addEventListener('change', invalidate);
    for (const a of document.querySelectorAll('.downloads a')) a.addEventListener('click', download);

    const wrap = $('map-wrap');
    wrap.addEventListener('mousedown', onMapDown);
    wrap.addEventListener('mousemove', onMapMove);
    wrap.addEventListener('mouseleave', () => { $('cursor').textContent = ''; state.hover = null; if (state.view) drawUi(); });
    window.addEventListener('mouseup', onMapUp);
    wrap.addEventListener('dblclick', (e) => {
      if (state.drawing) { e.preventDefault(); finishDrawing(); }
      if (state.zoneDrawing) { e.preventDefault(); zones.finish(); }
    });
    document.addEventListener('keydown', (e) => {
      if (state.zoneDrawing && !e.target.closest('input, textarea')) return zones.key(e);
      if (!state.drawing || e.target.closest('input, textarea')) return;
      if (e.key === 'Enter' || e.key === 'Escape') finishDrawing();
      if (e.key === 'Backspace') { e.preventDefault(); undoVertex(); }
    });
    $('profile').addEventListener('mousemove', profileHover);
    $('profile').addEventListener('mouseleave', profileLeave);
    let pending = null;
    window.addEventListener('resize', () => {
      clearTimeout(pending);
      pending = setTimeout(layout, 120);
    });
    drawProfile();
    loadCameras();
    loadExample();
  }

  if (document.readyState === 'loading') document.addEventListener('DOMContentLoaded', init);
  else init();
})();
