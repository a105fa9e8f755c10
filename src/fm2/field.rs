//! One FM² arrival field towards a point, over a whole box of the map: every path to
//! that point from anywhere in the box is a descent on the same field. A fleet's
//! vehicle flies all its transit legs from and back to one home, so one field serves
//! them all instead of one FM² solve per leg.

use std::time::Instant;

use crate::control::{elapsed_ms, Control};
use crate::fmm::{self, DescentSettings, Shape};
use crate::terrain::Map;

use super::planner::{follow_terrain, within_cells};
use super::{flight_level_speeds, velocity_2d, Fm2Error, Fm2Path, Fm2Settings, Fm2Timings, Window};

/// Arrival times towards `goal` over a box of columns, at `s.flight_level_m`.
#[derive(Debug, Clone)]
pub struct ArrivalField {
    window: Window,
    times: Vec<f64>,
    goal: [f64; 3],
    settings: Fm2Settings,
    timings: Fm2Timings,
}

impl ArrivalField {
    /// The field towards `goal` (a free point) over the box around `points` widened
    /// by `reach` (m): every column of the box is in the corridor.
    pub fn new(
        map: &Map,
        points: &[[f64; 2]],
        reach: f64,
        s: &Fm2Settings,
        goal: [f64; 3],
        control: &Control,
    ) -> Result<Self, Fm2Error> {
        let c = map.cell_size();
        let t = Instant::now();
        let columns = Window::around(map, points, reach + c);
        let (wx, wy) = (columns.shape.nx, columns.shape.ny);
        let mask = vec![true; wx * wy];
        let window = columns.with_layers_for(map, &mask, s.flight_level_m);
        let cells = window.shape.len() as u64;
        within_cells(cells, s, c)?;
        control.checkpoint()?;
        let w2 = velocity_2d(&mask, wx, wy, c, s.w_max, &|| control.is_cancelled())?;
        let velocity = elapsed_ms(t);
        let t = Instant::now();
        let speed = flight_level_speeds(
            map,
            &window,
            &w2,
            s.flight_level_m,
            s.p1,
            s.p2,
            s.speed_floor,
        );
        let flight_level = elapsed_ms(t);
        control.checkpoint()?;
        let t = Instant::now();
        let g = window.to_grid(map, goal);
        let shape = window.shape;
        let sources = fmm::point_source(shape, c, &speed, [g[0] * c, g[1] * c, g[2] * c]);
        let cancelled = || control.is_cancelled();
        let times = fmm::arrival_times_cancellable(shape, c, &speed, &sources, None, &cancelled)?;
        Ok(ArrivalField {
            window,
            times,
            goal,
            settings: *s,
            timings: Fm2Timings {
                velocity,
                flight_level,
                arrival: elapsed_ms(t),
                descent: 0.0,
            },
        })
    }

    /// Cells the field was solved on.
    pub fn cells(&self) -> usize {
        self.window.shape.len()
    }

    /// Whether the field reaches the free point `p`.
    pub fn reaches(&self, map: &Map, p: [f64; 3]) -> bool {
        map.cell_of(p)
            .and_then(|cell| self.window.index(cell))
            .is_some_and(|n| self.times[n].is_finite())
    }

    /// The path from the free point `start` to the field's goal, at the field's
    /// flight level over the ground; both ends keep their heights.
    pub fn path_from(&self, map: &Map, start: [f64; 3]) -> Result<Fm2Path, Fm2Error> {
        if !self.reaches(map, start) {
            return Err(Fm2Error::CorridorCut {
                x: start[0],
                y: start[1],
            });
        }
        let t = Instant::now();
        let Shape { nx, ny, nz } = self.window.shape;
        let settings = DescentSettings {
            max_steps: 40 * (nx + ny + nz) + 20 * nx * ny,
            ..DescentSettings::default()
        };
        let g = self.window.to_grid(map, self.goal);
        let a = self.window.to_grid(map, start);
        let path = fmm::descend(self.window.shape, &self.times, a, g, &settings)?;
        let mut points: Vec<[f64; 3]> = path
            .into_iter()
            .map(|q| self.window.to_metres(map, q))
            .collect();
        if let Some(p) = points.first_mut() {
            *p = start;
        }
        if let Some(p) = points.last_mut() {
            *p = self.goal;
        }
        let s = &self.settings;
        follow_terrain(map, &mut points, s.flight_level_m, s.max_climb_deg, true);
        Ok(Fm2Path {
            start,
            goal: self.goal,
            points,
            corridor_columns: nx * ny,
            window_cells: self.cells(),
            cell_m: map.cell_size(),
            planning: None,
            timings: Fm2Timings {
                descent: elapsed_ms(t),
                ..self.timings
            },
        })
    }
}
