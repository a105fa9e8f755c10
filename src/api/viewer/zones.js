// fm2cover viewer: the area's holes and the no-fly zones. They are drawn on the map
// by clicks, sent as `area.holes` (or a GeoJSON area's interior rings) and top-level
// `no_fly`, and the result's uncovered part is drawn over them. viewer.js calls it
// with the helpers it shares (the map transform, the redraws).
'use strict';

window.Fm2coverZones = (v) => {
  const { state, $ } = v;
  state.holes = []; // each { ring: [[x, y]] in metres, lonlat: the request's ring or null }
  state.noFly = []; // each { ring, margin_m (null: the planner's default), spec: the request's or null }
  state.zoneDrawing = null; // 'hole' or 'no_fly' while one is drawn
  state.zoneDraft = [];

  const HOLE = '#24384f', NO_FLY = '#8e0e3c', UNCOVERED = 'rgba(255, 200, 0, 0.3)';
  const R = 6378137, K = Math.PI / 180;
  const NOTE = $('zones-note').textContent;

  /** Lon/lat to metres in the map's frame, for drawing (the request keeps lon/lat). */
  function local(ring, o) {
    const pts = ring.map(([lon, lat]) => [(lon - o.lon) * K * R * Math.cos(o.lat * K), (lat - o.lat) * K * R]);
    const [f, l] = [pts[0], pts[pts.length - 1]];
    if (pts.length > 1 && f[0] === l[0] && f[1] === l[1]) pts.pop();
    return pts;
  }

  /** The inverse of `local`, closed: a hole drawn on a GeoJSON area becomes an interior ring. */
  function lonlat(ring, o) {
    const pts = ring.map(([x, y]) => [
      o.lon + x / (K * R * Math.cos(o.lat * K)), o.lat + y / (K * R),
    ].map((c) => Math.round(c * 1e8) / 1e8));
    return pts.concat([pts[0]]);
  }

  /** The request's holes and zones, for drawing; the request's own rings are kept to send back. */
  function load(request) {
    const a = request.area || {}, o = request.map && request.map.origin;
    state.holes = [];
    state.noFly = [];
    if (Array.isArray(a.holes)) {
      state.holes = a.holes.map((r) => ({ ring: r.map((p) => [Number(p[0]), Number(p[1])]), lonlat: null }));
    } else if (Array.isArray(a.coordinates) && o) {
      state.holes = a.coordinates.slice(1).map((r) => ({ ring: local(r, o), lonlat: r }));
    }
    for (const z of Array.isArray(request.no_fly) ? request.no_fly : []) {
      let ring = [];
      if (Array.isArray(z.polygon)) ring = z.polygon.map((p) => [Number(p[0]), Number(p[1])]);
      else if (Array.isArray(z.coordinates) && o) ring = local(z.coordinates[0] || [], o);
      state.noFly.push({ ring, margin_m: z.margin_m == null ? null : Number(z.margin_m), spec: z });
    }
    state.zoneDrawing = null;
    state.zoneDraft = [];
    $('zones-note').textContent = NOTE;
    buttons();
  }

  /** Put the drawn holes and zones into the request about to be sent. */
  function apply(req) {
    const a = req.area || (req.area = {});
    delete a.holes;
    if (Array.isArray(a.coordinates)) {
      const o = req.map.origin;
      a.coordinates = [a.coordinates[0]].concat(state.holes.map((h) => h.lonlat || lonlat(h.ring, o)));
    } else if (state.holes.length) {
      a.holes = state.holes.map((h) => h.ring.map((p) => [v.round(p[0]), v.round(p[1])]));
    }
    delete req.no_fly;
    if (state.noFly.length) {
      req.no_fly = state.noFly.map((z) => {
        if (z.spec) return z.spec;
        const out = { polygon: z.ring.map((p) => [v.round(p[0]), v.round(p[1])]) };
        if (z.margin_m != null) out.margin_m = z.margin_m;
        return out;
      });
    }
    return req;
  }

  // ---------------------------------------------------------------- drawing by clicks

  function buttons() {
    $('draw-hole').setAttribute('aria-pressed', String(state.zoneDrawing === 'hole'));
    $('draw-no-fly').setAttribute('aria-pressed', String(state.zoneDrawing === 'no_fly'));
    $('clear-zones').disabled = !state.holes.length && !state.noFly.length && !state.zoneDrawing;
    $('map-wrap').classList.toggle('drawing', !!state.zoneDrawing || state.drawing);
    // What the page holds, for tests and for reading: metres, as drawn.
    $('zones-box').dataset.holes = JSON.stringify(state.holes.map((h) => h.ring));
    $('zones-box').dataset.noFly = JSON.stringify(state.noFly.map((z) => ({ polygon: z.ring, margin_m: z.margin_m })));
  }

  function start(kind) {
    if (!state.view) return;
    if (state.drawing) v.finishDrawing();
    const was = state.zoneDrawing;
    if (was) finish();
    if (was === kind) return;
    state.zoneDrawing = kind;
    state.zoneDraft = [];
    $('zones-note').textContent = `Drawing a ${kind === 'hole' ? 'hole' : 'no-fly zone'}: click to add vertices; double-click or Enter to finish, Backspace to undo, Escape to drop it.`;
    buttons();
  }

  /** End the drawing; a ring of three or more vertices is kept. */
  function finish(drop) {
    const kind = state.zoneDrawing, ring = state.zoneDraft;
    state.zoneDrawing = null;
    state.zoneDraft = [];
    state.hover = null;
    if (!drop && ring.length >= 3) {
      if (kind === 'hole') state.holes.push({ ring, lonlat: null });
      else state.noFly.push({ ring, margin_m: margin(), spec: null });
      v.invalidate();
    }
    $('zones-note').textContent = !drop && ring.length < 3 && ring.length > 0
      ? 'A ring needs at least 3 vertices: draw again.'
      : `${state.holes.length} hole${state.holes.length === 1 ? '' : 's'}, ${state.noFly.length} no-fly zone${state.noFly.length === 1 ? '' : 's'}.`;
    buttons();
    v.draw();
  }

  function margin() {
    const text = $('f-margin').value.trim();
    const m = Number(text);
    return text === '' || !Number.isFinite(m) ? null : m;
  }

  function down(event) {
    const [sx, sy] = v.pointer(event);
    const p = v.clampToMap(v.toWorld(sx, sy));
    const last = state.zoneDraft[state.zoneDraft.length - 1];
    // The second click of a double-click lands on the vertex just added.
    if (last) {
      const [lx, ly] = v.toScreen(last);
      if (Math.hypot(lx - sx, ly - sy) < 5) return;
    }
    state.zoneDraft.push([v.round(p[0]), v.round(p[1])]);
    v.drawUi();
  }

  function key(e) {
    if (e.key === 'Enter') finish();
    if (e.key === 'Escape') finish(true);
    if (e.key === 'Backspace') { e.preventDefault(); state.zoneDraft.pop(); v.drawUi(); }
  }

  function clear() {
    state.holes = [];
    state.noFly = [];
    state.zoneDrawing = null;
    state.zoneDraft = [];
    v.invalidate();
    buttons();
    v.draw();
  }

  // ---------------------------------------------------------------- map

  /** The margin a zone keeps (m): its own, or the planner's default of one cell. */
  const marginOf = (z) => (z.margin_m != null ? z.margin_m : (state.terrain ? state.terrain.cell_size_m : 0));

  /** Diagonal stripes over the uncovered fill: apart from the path's pale yellow. */
  let tile = null;
  function stripes(ctx) {
    if (!tile) {
      tile = document.createElement('canvas');
      tile.width = tile.height = 8;
      const t = tile.getContext('2d');
      t.strokeStyle = 'rgba(255, 200, 0, 0.95)';
      t.lineWidth = 2.5;
      t.beginPath();
      for (const o of [-8, 0, 8]) { t.moveTo(o, 8); t.lineTo(o + 8, 0); }
      t.stroke();
    }
    return ctx.createPattern(tile, 'repeat');
  }

  /** Under the path: the uncovered part (from the result), the holes, the zones with their margins. */
  function drawPlan(ctx) {
    const r = state.result, ex = r && !state.stale && r.exclusions;
    let drawn = 0;
    if (ex && ex.uncovered.length) {
      ctx.beginPath();
      for (const ring of ex.uncovered) {
        ring.forEach((p, i) => {
          const [sx, sy] = v.toScreen(p);
          if (i === 0) ctx.moveTo(sx, sy); else ctx.lineTo(sx, sy);
        });
        ctx.closePath();
        drawn++;
      }
      ctx.fillStyle = UNCOVERED;
      ctx.fill('evenodd');
      ctx.fillStyle = stripes(ctx);
      ctx.fill('evenodd');
    }
    $('map-plan').dataset.uncovered = String(drawn);
    for (const h of state.holes) {
      v.polyline(ctx, h.ring, true);
      ctx.fillStyle = 'rgba(36, 56, 79, 0.28)';
      ctx.fill();
      ctx.setLineDash([6, 4]);
      ctx.strokeStyle = HOLE; ctx.lineWidth = 2;
      ctx.stroke();
      ctx.setLineDash([]);
    }
    const s = state.view.s;
    for (const z of state.noFly) {
      // The margin: the ring stroked 2·margin wide with round joins is the zone grown by it.
      v.polyline(ctx, z.ring, true);
      ctx.lineJoin = 'round';
      ctx.strokeStyle = 'rgba(142, 14, 60, 0.22)';
      ctx.lineWidth = Math.max(2 * marginOf(z) * s, 1);
      ctx.stroke();
      ctx.fillStyle = 'rgba(142, 14, 60, 0.5)';
      ctx.fill();
      ctx.strokeStyle = NO_FLY; ctx.lineWidth = 2;
      ctx.stroke();
    }
  }

  /** The ring being drawn, its vertices and the rubber band to the pointer. */
  function drawUi(ctx) {
    const pts = state.zoneDraft;
    if (!state.zoneDrawing || !pts.length) return;
    const colour = state.zoneDrawing === 'hole' ? HOLE : NO_FLY;
    v.polyline(ctx, state.hover ? pts.concat([state.hover]) : pts, false);
    ctx.setLineDash([4, 4]);
    ctx.strokeStyle = colour; ctx.lineWidth = 2;
    ctx.stroke();
    ctx.setLineDash([]);
    for (const p of pts) {
      const [x, y] = v.toScreen(p);
      ctx.fillStyle = '#ffffff'; ctx.strokeStyle = colour; ctx.lineWidth = 1.5;
      ctx.beginPath(); ctx.arc(x, y, 4, 0, 2 * Math.PI); ctx.fill(); ctx.stroke();
    }
  }

  /** The result's figures on the holes and zones, for the Plan panel. */
  function rows(ex) {
    if (!ex) return [];
    const out = [
      ['Area to cover', `${v.fmt(ex.area_to_cover_m2 / 1e4, 2)} ha`],
      ['Covered / uncovered', `${v.fmt(ex.covered_m2 / 1e4, 2)} / ${v.fmt(ex.uncovered_m2 / 1e4, 2)} ha`],
      ['Holes (flown over)', `${ex.holes} (${ex.holes_overflown})`],
      ['No-fly zones', `${ex.no_fly_zones}, ${ex.clear_of_no_fly ? 'path clear' : 'PATH NOT CLEAR'}`],
      ['Cells (unreachable)', `${ex.cells} (${ex.cells_unreachable})`],
      ['Connections', `${ex.connections.length}, ${v.fmt(ex.connection_length_m, 0)} m`],
    ];
    return out;
  }

  function init() {
    $('draw-hole').addEventListener('click', () => start('hole'));
    $('draw-no-fly').addEventListener('click', () => start('no_fly'));
    $('clear-zones').addEventListener('click', clear);
    buttons();
  }

  return { load, apply, down, key, finish, drawPlan, drawUi, rows, init };
};
