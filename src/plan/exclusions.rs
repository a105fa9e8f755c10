//! Planning around the area's holes and the no-fly zones (`area.holes`, `no_fly`).
//!
//! The zones, grown by their margin and one planning cell, block every layer of the
//! map, so FM² (survey path and transit legs) never enters them. Band lines stop at
//! the first blocked column they meet (a hair inside the last free one), so that
//! band ends lie in free columns as close to the zones as the grid allows; they reach
//! over holes as far as their strip has something to cover. Bands are grouped into
//! cells ([`cells`]), and the cells visited greedily by the shortest connection
//! through the free columns (a Dijkstra search on the map's grid, 8-neighbour); a
//! turn whose straight line would cross a blocked column takes such a path too. The
//! angle search minimises the whole mission (bands, turns, straight-line
//! connections). The final mission — the path, its waypoints and the transit legs —
//! is then checked segment by segment against every zone and its margin.

use std::collections::BinaryHeap;

use geo::{Area, BooleanOps, Buffer, LineString, MultiPolygon};
use serde::Serialize;
use utoipa::ToSchema;

use crate::control::{elapsed_ms, Control};
use crate::coverage::cells::{self, geo_polygon, rings_of, Region};
use crate::coverage::Band;
use crate::request::{FieldError, InvalidRequest, Mission};
use crate::terrain::{Map, Obstacle};

use super::{CoverageReport, PlanError, Timings, ZigzagResult};

/// Distance from the blocked columns to the band ends, in map cells: enough for the
/// end's column (found by flooring) to be the free one.
const BAND_INSET_CELLS: f64 = 0.01;

/// What a plan with holes or no-fly zones reports about them.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize, ToSchema)]
pub struct ExclusionReport {
    /// Holes of the area.
    pub holes: usize,
    /// Holes narrower than a band (no disc of diameter D fits), flown over.
    pub holes_overflown: usize,
    /// No-fly zones.
    pub no_fly_zones: usize,
    /// Area to cover (m²): the area − holes − no-fly zones with their margins.
    pub area_to_cover_m2: f64,
    /// Part of it inside the camera footprint (D wide) of the path (m²).
    pub covered_m2: f64,
    /// The rest (m²).
    pub uncovered_m2: f64,
    /// The uncovered parts, rings [x, y] in metres (even-odd), pieces under 1 m² left out.
    #[schema(value_type = Vec<Vec<Vec<f64>>>)]
    pub uncovered: Vec<Vec<[f64; 2]>>,
    /// Cells of the decomposition flown.
    pub cells: usize,
    /// Cells no connection reaches (shut in by zones), not flown.
    pub cells_unreachable: usize,
    /// The connections between cells, in flight order, [x, y] in metres.
    #[schema(value_type = Vec<Vec<Vec<f64>>>)]
    pub connections: Vec<Vec<[f64; 2]>>,
    /// Their length in the plane (m).
    pub connection_length_m: f64,
    /// Ct of the outer ring alone at the chosen angle (m).
    pub outer_cost_m: f64,
    /// The angle search's objective at the chosen angle: bands, turns and straight
    /// connections (and legs to and from home) (m).
    pub mission_estimate_m: f64,
    /// The mission (path, waypoints, transit legs) was checked clear of every zone
    /// and its margin, segment by segment.
    pub clear_of_no_fly: bool,
    /// The holes' rings [x, y] in metres, as the request gives them.
    #[serde(default)]
    #[schema(value_type = Vec<Vec<Vec<f64>>>)]
    pub hole_rings: Vec<Vec<[f64; 2]>>,
    /// The no-fly zones, in the request's order.
    #[serde(default)]
    pub zones: Vec<ZoneOutline>,
}

/// A no-fly zone as the exports draw it.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize, ToSchema)]
pub struct ZoneOutline {
    /// The zone's ring [x, y] in metres.
    #[schema(value_type = Vec<Vec<f64>>)]
    pub polygon: Vec<[f64; 2]>,
    /// The distance kept from it (m).
    pub margin_m: f64,
    /// The zone grown by its margin: rings [x, y] in metres holding every point
    /// within the margin (edges swept, vertices by circumscribing 16-gons), the
    /// exclusion geofence of the mission files.
    #[schema(value_type = Vec<Vec<Vec<f64>>>)]
    pub outline: Vec<Vec<[f64; 2]>>,
}

/// The map with zones blocked and the region bands cover.
pub struct Exclusions {
    /// The mission's map with every zone blocked on all layers.
    pub blocked: Map,
    region: Region,
}

/// The zones and holes of `mission` prepared, `None` when it has neither.
pub fn prepare(mission: &Mission) -> Option<Exclusions> {
    if mission.holes.is_empty() && mission.no_fly.is_empty() {
        return None;
    }
    let map = &mission.map;
    let p = &mission.params;
    let plan_cell = map.cell_size() / p.refine.max(1) as f64;
    let mut blocked = map.clone();
    for z in &mission.no_fly {
        for ring in z.grown(plan_cell) {
            blocked.add_obstacle(Obstacle {
                polygon: ring,
                top_m: map.ceiling() + map.cell_size(),
            });
        }
    }
    let zones: Vec<Vec<[f64; 2]>> = mission.no_fly.iter().flat_map(|z| z.grown(0.0)).collect();
    let holes: Vec<&[[f64; 2]]> = mission.holes.iter().map(|h| h.vertices()).collect();
    let d = p.band_spacing_m;
    let cut = if mission.no_fly.is_empty() {
        Vec::new()
    } else {
        blocked_rings(&blocked, mission.area.vertices(), d)
    };
    let region = Region::new(
        mission.area.vertices(),
        &holes,
        &zones,
        cut,
        BAND_INSET_CELLS * map.cell_size(),
        d,
    );
    Some(Exclusions { blocked, region })
}

/// Whether a column of `map` is free on some layer.
fn free_column(map: &Map, i: usize, j: usize) -> bool {
    map.blocked_layers(i, j) < map.layers()
}

/// Rings (even-odd) of the union of `map`'s columns blocked on every layer within
/// `reach` of the bounding box of `area`: the squares of each row's runs, unioned.
fn blocked_rings(map: &Map, area: &[[f64; 2]], reach: f64) -> Vec<Vec<[f64; 2]>> {
    let c = map.cell_size();
    let (lo, hi) = crate::terrain::map::bbox(area);
    let span = |a: f64, b: f64, n: usize| {
        let i0 = ((a - reach) / c).floor().max(0.0) as usize;
        let i1 = (((b + reach) / c).ceil().max(0.0) as usize).min(n);
        i0..i1
    };
    let (is, js) = (
        span(lo[0], hi[0], map.width()),
        span(lo[1], hi[1], map.height()),
    );
    let mut runs = Vec::new();
    for j in js {
        let mut i = is.start;
        while i < is.end {
            if free_column(map, i, j) {
                i += 1;
                continue;
            }
            let start = i;
            while i < is.end && !free_column(map, i, j) {
                i += 1;
            }
            let (x0, x1, y0, y1) = (
                start as f64 * c,
                i as f64 * c,
                j as f64 * c,
                (j + 1) as f64 * c,
            );
            runs.push(geo_polygon(&[[x0, y0], [x1, y0], [x1, y1], [x0, y1]]));
        }
    }
    if runs.is_empty() {
        return Vec::new();
    }
    rings_of(&geo::unary_union(&runs))
}

/// Whether the segment a–b passes over a column of `map` blocked on every layer
/// (sampled every eighth of a cell).
fn crosses_blocked(map: &Map, a: [f64; 2], b: [f64; 2]) -> bool {
    let c = map.cell_size();
    let n = (crate::geometry::dist2(a, b) / (c / 8.0)).ceil().max(1.0) as usize;
    (0..=n).any(|k| {
        let t = k as f64 / n as f64;
        let (x, y) = (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]));
        let (i, j) = ((x / c).floor(), (y / c).floor());
        i >= 0.0
            && j >= 0.0
            && (i as usize) < map.width()
            && (j as usize) < map.height()
            && !free_column(map, i as usize, j as usize)
    })
}

/// A cell's band ends in flight order with each turn whose straight line crosses a
/// blocked column replaced by the shortest path through the free ones.
fn detoured(map: &Map, line: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut out = Vec::with_capacity(line.len());
    for (k, &p) in line.iter().enumerate() {
        if k % 2 == 0 && k > 0 && crosses_blocked(map, line[k - 1], p) {
            if let Some(f) = Field::new(map, line[k - 1]) {
                if f.distance(p).is_some() {
                    let path = f.path(line[k - 1], p);
                    out.extend_from_slice(&path[1..path.len() - 1]);
                }
            }
        }
        out.push(p);
    }
    out
}

/// Shortest 8-neighbour paths over the map's free columns (a column is free when
/// some layer of it is), from one point.
struct Field {
    w: usize,
    h: usize,
    c: f64,
    dist: Vec<f64>,
    parent: Vec<u32>,
}

impl Field {
    fn new(map: &Map, from: [f64; 2]) -> Option<Self> {
        let (w, h, c) = (map.width(), map.height(), map.cell_size());
        let free = |i: usize, j: usize| free_column(map, i, j);
        let cell = |p: [f64; 2]| {
            let (i, j) = ((p[0] / c).floor(), (p[1] / c).floor());
            (i >= 0.0 && j >= 0.0 && (i as usize) < w && (j as usize) < h)
                .then_some((i as usize, j as usize))
        };
        let (si, sj) = cell(from).filter(|&(i, j)| free(i, j))?;
        let mut dist = vec![f64::INFINITY; w * h];
        let mut parent = vec![u32::MAX; w * h];
        let mut heap = BinaryHeap::new();
        dist[si + w * sj] = 0.0;
        heap.push((std::cmp::Reverse(Key(0.0)), si + w * sj));
        while let Some((std::cmp::Reverse(Key(d)), k)) = heap.pop() {
            if d > dist[k] {
                continue;
            }
            let (i, j) = ((k % w) as i64, (k / w) as i64);
            for (di, dj) in [
                (1, 0),
                (-1, 0),
                (0, 1),
                (0, -1),
                (1, 1),
                (1, -1),
                (-1, 1),
                (-1, -1),
            ] {
                let (ni, nj) = (i + di, j + dj);
                if ni < 0 || nj < 0 || ni >= w as i64 || nj >= h as i64 {
                    continue;
                }
                let (ni, nj) = (ni as usize, nj as usize);
                if !free(ni, nj) {
                    continue;
                }
                // No corner cutting between two blocked columns.
                if di != 0 && dj != 0 && !(free(ni, j as usize) && free(i as usize, nj)) {
                    continue;
                }
                let step = if di != 0 && dj != 0 {
                    c * std::f64::consts::SQRT_2
                } else {
                    c
                };
                let nk = ni + w * nj;
                if d + step < dist[nk] {
                    dist[nk] = d + step;
                    parent[nk] = k as u32;
                    heap.push((std::cmp::Reverse(Key(d + step)), nk));
                }
            }
        }
        Some(Self {
            w,
            h,
            c,
            dist,
            parent,
        })
    }

    fn index(&self, p: [f64; 2]) -> Option<usize> {
        let (i, j) = ((p[0] / self.c).floor(), (p[1] / self.c).floor());
        (i >= 0.0 && j >= 0.0 && (i as usize) < self.w && (j as usize) < self.h)
            .then_some(i as usize + self.w * j as usize)
    }

    fn distance(&self, to: [f64; 2]) -> Option<f64> {
        self.index(to)
            .map(|k| self.dist[k])
            .filter(|d| d.is_finite())
    }

    /// The path from the source to `to` through column centres, ends exact.
    fn path(&self, from: [f64; 2], to: [f64; 2]) -> Vec<[f64; 2]> {
        let mut out = vec![to];
        let Some(mut k) = self.index(to) else {
            return vec![from, to];
        };
        while self.parent[k] != u32::MAX {
            k = self.parent[k] as usize;
            let (i, j) = (k % self.w, k / self.w);
            out.push([(i as f64 + 0.5) * self.c, (j as f64 + 0.5) * self.c]);
        }
        out.pop(); // the source's own centre
        out.push(from);
        out.reverse();
        out
    }
}

/// A total order on finite distances for the heap.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Key(f64);
impl Eq for Key {}
impl PartialOrd for Key {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Key {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&o.0)
    }
}

/// What [`best_zigzag`] found beyond the zigzag itself.
pub struct CellPlan {
    /// The zigzag in pieces, in flight order: a cell's bands and turns, then the
    /// connection to the next cell, and so on; FM² plans each on its own, so that
    /// the wave never short-cuts from one cell's corridor to another's.
    pub pieces: Vec<Vec<[f64; 2]>>,
    cells: usize,
    unreachable: usize,
    connections: Vec<Vec<[f64; 2]>>,
    outer_cost_m: f64,
    mission_estimate_m: f64,
}

/// The angle minimising the whole mission, its cells in a greedy order, and the
/// zigzag through them (bands, straight turns, connections through free columns).
pub fn best_zigzag(
    mission: &Mission,
    ex: &Exclusions,
    control: &Control,
) -> Result<(ZigzagResult, CellPlan), PlanError> {
    let p = &mission.params;
    let d = p.band_spacing_m;
    let home = p.home;
    let ct = |a: f64| cells::mission_estimate(&ex.region, a, d, home);
    let vertices = mission.area.vertices().len()
        + mission
            .holes
            .iter()
            .map(|h| h.vertices().len())
            .sum::<usize>()
        + mission.no_fly.iter().map(|z| z.ring().len()).sum::<usize>();
    let budget = super::angle::scan_budget(vertices).min(2_000);
    let found = super::angle::search_with(ct, &[], budget, p, control)?;
    let t = std::time::Instant::now();
    let alpha = found.alpha_deg;
    let all = cells::cells(&ex.region, alpha, d);
    if all.is_empty() {
        return Err(nothing_to_cover());
    }
    let mut memo: Option<([f64; 2], Option<Field>)> = None;
    let (ordered, unreachable) = cells::order(&all, home, |a, b| {
        if memo.as_ref().is_none_or(|m| m.0 != a) {
            memo = Some((a, Field::new(&ex.blocked, a)));
        }
        memo.as_ref()
            .and_then(|m| m.1.as_ref())
            .and_then(|f| f.distance(b))
    });
    control.checkpoint()?;
    if ordered.is_empty() {
        return Err(nothing_to_cover());
    }
    let (mut zigzag, mut bands, mut connections) = (Vec::new(), Vec::new(), Vec::new());
    let mut pieces = Vec::new();
    for (_, line) in &ordered {
        if let Some(&last) = zigzag.last() {
            let link = Field::new(&ex.blocked, last)
                .map_or(vec![last, line[0]], |f| f.path(last, line[0]));
            zigzag.extend_from_slice(&link[1..]);
            pieces.push(link.clone());
            connections.push(link);
        } else {
            zigzag.push(line[0]);
        }
        let flown = detoured(&ex.blocked, line);
        zigzag.extend_from_slice(&flown[1..]);
        pieces.push(flown);
        bands.extend(line.chunks_exact(2).map(|w| Band {
            start: w[0],
            end: w[1],
        }));
    }
    let outer_cost_m = crate::coverage::cost(mission.area.vertices(), alpha, d);
    let mission_estimate_m = ct(alpha);
    let mut optimum = found.optimum;
    optimum.cost_m = mission_estimate_m;
    let zz = ZigzagResult {
        alpha_deg: alpha,
        cost_m: outer_cost_m,
        zigzag,
        bands,
        band_spacing_m: d,
        de: found.de,
        optimum,
        coverage: CoverageReport {
            area_m2: ex.region.area_m2,
            covered_fraction: 0.0,
            zigzag_outside_m: 0.0,
        },
        area: mission.area.vertices().to_vec(),
        origin: mission.map.origin().copied(),
        flight_order: home.map(|_| crate::coverage::FlightOrder::default()),
        mission_estimate_m: home.map(|_| mission_estimate_m),
        timings_ms: Timings {
            de: found.de_ms,
            optimum: found.optimum_ms,
            metrics: elapsed_ms(t),
            ..Timings::default()
        },
    };
    let plan = CellPlan {
        pieces,
        cells: ordered.len(),
        unreachable: unreachable.len(),
        connections,
        outer_cost_m,
        mission_estimate_m,
    };
    Ok((zz, plan))
}

fn nothing_to_cover() -> PlanError {
    PlanError::Invalid(InvalidRequest(vec![FieldError::new(
        "/no_fly",
        "nothing of the area can be covered: the holes and the no-fly zones with their margins leave no band that can be flown",
    )]))
}

/// Covered and uncovered parts, and the check of every flown line (`lines`: the
/// path, its waypoints, transit legs) against every zone.
pub fn report(
    mission: &Mission,
    ex: &Exclusions,
    plan: CellPlan,
    lines: &[Vec<[f64; 2]>],
) -> Result<ExclusionReport, PlanError> {
    for (n, z) in mission.no_fly.iter().enumerate() {
        for line in lines {
            if let Some(k) = z.polyline_enters(line) {
                let q = line[k];
                return Err(PlanError::Invalid(InvalidRequest(vec![FieldError::new(
                    format!("/no_fly/{n}"),
                    format!(
                        "no mission clear of this zone was found: the planned flight enters it or its margin near ({:.1}, {:.1}); a larger waypoint tolerance or a tighter mission-item limit can cause this",
                        q[0], q[1]
                    ),
                )])));
            }
        }
    }
    let d = mission.params.band_spacing_m;
    let mut parts: Vec<geo::Polygon> = mission
        .holes
        .iter()
        .map(|h| geo_polygon(h.vertices()))
        .collect();
    for z in &mission.no_fly {
        parts.extend(z.grown(0.0).iter().map(|r| geo_polygon(r)));
    }
    let out: MultiPolygon = geo::unary_union(&parts);
    let target = MultiPolygon::new(vec![geo_polygon(mission.area.vertices())]).difference(&out);
    // The dense path simplified by 5 cm first: its buffer costs time in its points,
    // and 5 cm moves the footprint's area by well under a square metre per 10 m.
    let path = lines.first().cloned().unwrap_or_default();
    let path = LineString::from(path.iter().map(|p| (p[0], p[1])).collect::<Vec<_>>());
    let footprint: MultiPolygon = geo::Simplify::simplify(&path, 0.05).buffer(d / 2.0);
    let covered = target.intersection(&footprint);
    let mut uncovered = target.difference(&footprint);
    uncovered.0.retain(|p| p.unsigned_area() >= 1.0);
    let area_to_cover_m2 = target.unsigned_area();
    let covered_m2 = covered.unsigned_area();
    let connection_length_m = plan.connections.iter().map(|c| cells::length(c)).sum();
    Ok(ExclusionReport {
        holes: mission.holes.len(),
        holes_overflown: ex.region.overflown_holes,
        no_fly_zones: mission.no_fly.len(),
        area_to_cover_m2,
        covered_m2,
        uncovered_m2: (area_to_cover_m2 - covered_m2).max(0.0),
        uncovered: rings_of(&uncovered),
        cells: plan.cells,
        cells_unreachable: plan.unreachable,
        connections: plan.connections,
        connection_length_m,
        outer_cost_m: plan.outer_cost_m,
        mission_estimate_m: plan.mission_estimate_m,
        clear_of_no_fly: true,
        hole_rings: mission
            .holes
            .iter()
            .map(|h| h.vertices().to_vec())
            .collect(),
        zones: mission
            .no_fly
            .iter()
            .map(|z| ZoneOutline {
                polygon: z.ring().to_vec(),
                margin_m: z.margin_m(),
                outline: z.grown(0.0),
            })
            .collect(),
    })
}

/// FM² along each piece of `plan` in turn, the paths joined end to end: one path
/// as [`fm2::plan_path`] gives, on the map's cells (a finer planning grid is per
/// piece, so the joined path reports none).
pub fn plan_path(
    map: &Map,
    plan: &CellPlan,
    settings: &crate::fm2::Fm2Settings,
    control: &Control,
) -> Result<crate::fm2::Fm2Path, PlanError> {
    let mut joined: Option<crate::fm2::Fm2Path> = None;
    for piece in &plan.pieces {
        // Points come back in the map's frame; the planning grid goes with the piece.
        let mut part = crate::fm2::plan_path(map, piece, settings, control)?;
        part.planning = None;
        match &mut joined {
            None => joined = Some(part),
            Some(j) => {
                j.points.extend(part.points);
                j.goal = part.goal;
                j.corridor_columns += part.corridor_columns;
                j.window_cells = j.window_cells.max(part.window_cells);
                j.timings.velocity += part.timings.velocity;
                j.timings.flight_level += part.timings.flight_level;
                j.timings.arrival += part.timings.arrival;
                j.timings.descent += part.timings.descent;
            }
        }
    }
    joined.ok_or_else(nothing_to_cover)
}
