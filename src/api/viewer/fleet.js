// fm2cover viewer: a fleet plan. Each vehicle's share is drawn on the map in its
// colour, and the fleet panel shows one timeline row per vehicle, its sorties as bars
// over time (legs from and back to home lighter than the survey, the battery used
// written in the bar). A vehicle or a sortie is picked on the timeline: the map
// brings it forward, the panel gives its figures and its mission files.
'use strict';

window.Fm2coverFleet = (v) => {
  const { state, $ } = v;
  state.fleetPick = null; // { vehicle, sortie } (0-based; sortie null for the whole vehicle)
  let grounds = new Map(); // 'vehicle/sortie' → the ground under the sortie's survey path
  const FIG = "(the paper's Fig. 11)";

  const COLOURS = ['#1f77b4', '#d62728', '#2ca02c', '#ff7f0e', '#9467bd', '#8c564b', '#e377c2', '#17becf'];
  const colour = (i) => COLOURS[i % COLOURS.length];

  const el = (tag, cls, text) => {
    const e = document.createElement(tag);
    if (cls) e.className = cls;
    if (text != null) e.textContent = text;
    return e;
  };

  /** The fleet's end: the last landing of any vehicle (s after the fleet's start). */
  function span(f) {
    let end = 0;
    for (const veh of f.vehicles) for (const s of veh.sorties) end = Math.max(end, s.start_s + s.time_s);
    return end || 1;
  }

  /** The time axis: round ticks in seconds, or in minutes past 20 minutes. */
  function axis(total) {
    const row = el('div', 'tl-row tl-axis');
    row.append(el('span', 'tl-label', 'time'));
    const track = el('div', 'tl-track');
    const minutes = total >= 1200;
    const unit = minutes ? 60 : 1;
    const step = v.niceStep(total / unit, 6) * unit;
    for (let t = 0; t <= total + 1e-9; t += step) {
      const tick = el('span', 'tl-tick', minutes ? `${Math.round(t / 60)} min` : `${Math.round(t)} s`);
      tick.style.left = `${(t / total) * 100}%`;
      track.append(tick);
    }
    row.append(track);
    return row;
  }

  /** The vehicles' closest approach (with the take-off offsets): a line across the rows. */
  function approach(a, total) {
    const m = el('span', 'tl-approach');
    // The tracks start after the label column and its gap (see viewer.css).
    m.style.left = `calc(198px + (100% - 198px) * ${a.time_s / total})`;
    m.dataset.timeS = String(a.time_s);
    m.title = `Closest approach: vehicles ${a.vehicles[0]} and ${a.vehicles[1]}, ${v.fmt(a.distance_m, 1)} m apart at ${v.fmt(a.time_s, 0)} s`;
    m.append(el('span', null, `${v.fmt(a.distance_m, 1)} m`));
    return m;
  }

  /** One sortie's bar: leg out, survey, leg back, in proportion to their lengths. */
  function bar(veh, i, s, j, total) {
    const b = el('button', 'tl-bar');
    b.type = 'button';
    Object.assign(b.dataset, {
      vehicle: String(i + 1), sortie: String(j + 1), startS: String(s.start_s), timeS: String(s.time_s), colour: colour(i),
    });
    b.style.left = `${(s.start_s / total) * 100}%`;
    b.style.width = `${(s.time_s / total) * 100}%`;
    b.style.setProperty('--colour', colour(i));
    const t = s.transit, len = s.length_m || 1;
    const battery = veh.usable_m ? `${v.fmt((100 * s.length_m) / veh.usable_m, 0)} %` : '';
    const parts = [['tl-leg', t.out_m], ['tl-survey', s.path_length_m], ['tl-leg', t.back_m]];
    for (const [cls, m] of parts) {
      const p = el('span', cls);
      p.style.width = `${(100 * m) / len}%`;
      b.append(p);
    }
    b.append(el('span', 'tl-text', battery));
    b.title = `Vehicle ${i + 1}, sortie ${j + 1}: take-off ${v.fmt(s.start_s, 0)} s, `
      + `landing ${v.fmt(s.start_s + s.time_s, 0)} s; ${v.fmt(s.length_m, 0)} m`
      + (veh.usable_m ? ` of ${v.fmt(veh.usable_m, 0)} m usable (${battery} of the battery less its reserve)` : '')
      + `; legs ${v.fmt(t.out_m, 0)} m out, ${v.fmt(t.back_m, 0)} m back`;
    b.setAttribute('aria-label', b.title);
    b.addEventListener('click', () => pick(i, j));
    return b;
  }

  /** Build the panel for a result; hidden without a fleet. */
  function show(r) {
    const f = r && r.fleet;
    state.fleetPick = null;
    grounds = new Map();
    if (!f) $('profile-of').textContent = FIG;
    // The map's lines are the vehicles' colours, not the height error.
    $('err-bar').parentElement.hidden = !!f;
    $('fleet-panel').hidden = !f;
    const tl = $('fleet-timeline');
    tl.replaceChildren();
    if (!f) return;
    const total = span(f);
    tl.dataset.totalS = String(total);
    tl.append(axis(total));
    f.vehicles.forEach((veh, i) => {
      const row = el('div', 'tl-row');
      Object.assign(row.dataset, { vehicle: String(i + 1), colour: colour(i) });
      row.style.setProperty('--colour', colour(i));
      const label = el('button', 'tl-label');
      label.type = 'button';
      label.append(el('i', 'swatch'), el('b', null, `Vehicle ${i + 1}`),
        el('small', null, ` bands ${veh.bands[0]}–${veh.bands[1]}, ${v.fmt(veh.mission_s, 0)} s`));
      label.addEventListener('click', () => pick(i, null));
      const track = el('div', 'tl-track');
      veh.sorties.forEach((s, j) => track.append(bar(veh, i, s, j, total)));
      row.append(label, track);
      tl.append(row);
    });
    if (f.closest_approach) tl.append(approach(f.closest_approach, total));
    detail();
  }

  function pick(i, j) {
    const p = state.fleetPick;
    state.fleetPick = p && p.vehicle === i && p.sortie === j ? null : { vehicle: i, sortie: j };
    state.marker = null;
    detail();
    v.draw();
    if (state.fleetPick && j !== null) groundOf(i, j);
  }

  /** The ground under a sortie's survey path, as the planner measures it, for the profile. */
  async function groundOf(i, j) {
    const key = `${i}/${j}`, r = state.result;
    if (grounds.has(key)) return;
    const path = r.fleet.vehicles[i].sorties[j].path;
    try {
      const { data } = await v.api('POST', '/v1/terrain', { map: state.request.map, points: path.map((p) => [p[0], p[1]]) });
      if (state.result !== r) return;
      grounds.set(key, data.ground_m);
      v.drawProfile();
    } catch (_) {
      // Without the ground the profile keeps the joined path.
    }
  }

  /** The picked sortie's survey path and the ground under it, once fetched. */
  function profile() {
    const p = state.fleetPick, r = state.result;
    if (!r || !r.fleet) return null;
    const ground = p && p.sortie !== null && grounds.get(`${p.vehicle}/${p.sortie}`);
    $('profile-of').textContent = ground ? `(vehicle ${p.vehicle + 1}, sortie ${p.sortie + 1}: its survey path)`
      : "(every vehicle's survey joined; pick a sortie for its own)";
    return ground ? { path: r.fleet.vehicles[p.vehicle].sorties[p.sortie].path, ground } : null;
  }

  /** The picked vehicle's or sortie's figures, and its mission files. */
  function detail() {
    const f = state.result && state.result.fleet, p = state.fleetPick;
    for (const b of document.querySelectorAll('#fleet-timeline .tl-bar, #fleet-timeline .tl-label')) {
      const row = b.closest('.tl-row');
      const on = !!p && Number((b.dataset.vehicle || row.dataset.vehicle)) === p.vehicle + 1
        && (b.classList.contains('tl-label') ? p.sortie === null : (p.sortie === null || Number(b.dataset.sortie) === p.sortie + 1));
      b.setAttribute('aria-pressed', String(on));
    }
    const box = $('fleet-detail'), files = $('fleet-files');
    $('fleet-timeline').dataset.pick = p ? `${p.vehicle + 1}${p.sortie === null ? '' : `/${p.sortie + 1}`}` : '';
    box.hidden = !f || !p;
    files.hidden = box.hidden;
    if (box.hidden) {
      files.replaceChildren();
      return box.replaceChildren();
    }
    const veh = f.vehicles[p.vehicle];
    let rows;
    if (p.sortie === null) {
      rows = [
        [`Vehicle ${p.vehicle + 1}`, `bands ${veh.bands[0]}–${veh.bands[1]}, ${veh.sorties.length} sorties`],
        ['Mission', `${v.fmt(veh.mission_m, 0)} m, ${v.fmt(veh.mission_s, 0)} s at ${v.fmt(veh.speed_mps, 1)} m/s`],
        ['Take-off offset', `${v.fmt(veh.start_offset_s, 1)} s`],
        ['Battery (usable)', veh.max_flight_m ? `${v.fmt(veh.max_flight_m, 0)} m (${v.fmt(veh.usable_m, 0)} m)` : 'unbounded'],
      ];
    } else {
      const s = veh.sorties[p.sortie], t = s.transit;
      rows = [
        [`Vehicle ${p.vehicle + 1}, sortie ${p.sortie + 1}`, `bands ${s.bands[0]}–${s.bands[1]}`],
        ['Take-off – landing', `${v.fmt(s.start_s, 0)} – ${v.fmt(s.start_s + s.time_s, 0)} s`],
        ['Length', veh.usable_m ? `${v.fmt(s.length_m, 0)} of ${v.fmt(veh.usable_m, 0)} m usable` : `${v.fmt(s.length_m, 0)} m`],
        ['Out / survey / back', `${v.fmt(t.out_m, 0)} / ${v.fmt(s.path_length_m, 0)} / ${v.fmt(t.back_m, 0)} m`],
        ['Resumes at', s.resume_at ? `x ${v.fmt(s.resume_at[0], 0)}, y ${v.fmt(s.resume_at[1], 0)} m` : 'a band end'],
      ];
      if (s.photos != null) rows.push(['Photos', String(s.photos)]);
    }
    box.replaceChildren(...v.pairs(rows));
    files.replaceChildren();
    if (state.jobId && state.result.origin && !state.stale) {
      const base = `/v1/jobs/${state.jobId}/result?`;
      const sortie = p.sortie === null ? 1 : p.sortie + 1;
      const links = [['qgc', '.plan'], ['wpl', 'WPL'], ['kml', 'KML']].map(([format, name]) =>
        [`${base}format=${format}&vehicle=${p.vehicle + 1}&sortie=${sortie}`, `${name} of sortie ${sortie}`]);
      links.push([`${base}format=zip`, 'All sorties (zip)']);
      for (const [href, name] of links) {
        const a = el('a', 'button', name);
        a.href = href;
        a.setAttribute('download', '');
        a.addEventListener('click', v.download);
        files.append(a);
      }
    }
  }

  /** Every sortie, legs dashed, in its vehicle's colour; the pick drawn over the others. */
  function drawMap(ctx, f) {
    const p = state.fleetPick;
    const picked = (i, j) => !p || (p.vehicle === i && (p.sortie === null || p.sortie === j));
    const order = [];
    f.vehicles.forEach((veh, i) => veh.sorties.forEach((s, j) => order.push([i, j, picked(i, j)])));
    order.sort((a, b) => a[2] - b[2]);
    ctx.lineJoin = 'round';
    ctx.lineCap = 'round';
    for (const [i, j, on] of order) {
      const s = f.vehicles[i].sorties[j];
      ctx.globalAlpha = on ? 1 : 0.25;
      for (const leg of [s.transit.out, s.transit.back]) {
        v.polyline(ctx, leg, false);
        ctx.setLineDash([7, 5]);
        ctx.strokeStyle = colour(i);
        ctx.lineWidth = 1.6;
        ctx.stroke();
      }
      ctx.setLineDash([]);
      v.polyline(ctx, s.path, false);
      ctx.strokeStyle = 'rgba(17, 17, 17, 0.7)';
      ctx.lineWidth = p && on ? 6 : 4.4;
      ctx.stroke();
      ctx.strokeStyle = colour(i);
      ctx.lineWidth = p && on ? 3.6 : 2.4;
      ctx.stroke();
      if (on && s.resume_at) {
        const [rx, ry] = v.toScreen(s.resume_at);
        ctx.fillStyle = '#ffffff'; ctx.strokeStyle = colour(i); ctx.lineWidth = 2;
        ctx.beginPath(); ctx.arc(rx, ry, 4.5, 0, 2 * Math.PI); ctx.fill(); ctx.stroke();
      }
    }
    ctx.globalAlpha = 1;
    f.vehicles.forEach((veh, i) => {
      const [hx, hy] = v.toScreen(veh.home);
      ctx.fillStyle = colour(i); ctx.strokeStyle = '#111'; ctx.lineWidth = 2;
      ctx.beginPath(); ctx.arc(hx, hy, 6 - (i % 3), 0, 2 * Math.PI); ctx.fill(); ctx.stroke();
    });
  }

  return { colour, show, drawMap, detail, profile };
};
