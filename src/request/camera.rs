//! The survey camera: a built-in table of common survey cameras, a camera given by
//! its figures, and what follows from a camera, a height and the overlaps — the
//! ground sampling distance (GSD), the band spacing and the distance between photos
//! (SURVEY.md §c1, QGroundControl's `CameraCalc`).
//!
//! With square pixels (QGroundControl's assumption too) one sensor pitch Sw/Iw serves
//! both image axes:
//! - GSD (cm/px) = H · Sw · 100 / (Iw · f), and H = Iw · GSD · f / (Sw · 100);
//! - landscape (the image's long edge across the track): footprint across = Iw ·
//!   GSD / 100, along = Ih · GSD / 100; portrait swaps them;
//! - band spacing = across · (1 − side overlap), trigger distance = along · (1 −
//!   front overlap).

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// A camera's published figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Camera {
    /// The table's name, or "Custom Camera" for one given by its figures.
    pub name: String,
    /// Sensor width (mm), along the image's width.
    pub sensor_width_mm: f64,
    /// Sensor height (mm), along the image's height.
    pub sensor_height_mm: f64,
    /// Image width (px).
    pub image_width_px: f64,
    /// Image height (px).
    pub image_height_px: f64,
    /// Focal length (mm).
    pub focal_length_mm: f64,
    /// The image's width across the track (landscape) or along it (portrait).
    pub landscape: bool,
    /// Shortest time between two photos (s); 0 when not known.
    pub min_trigger_interval_s: f64,
}

/// One row of the built-in table: name, sensor w × h (mm), image w × h (px), focal
/// length (mm), shortest trigger interval (s, 0 when not published).
type Row = (&'static str, f64, f64, f64, f64, f64, f64);

/// The built-in cameras, all landscape. Each row's source is on its line.
const TABLE: &[Row] = &[
    // Sony ILCE-6000 specifications (APS-C 23.5 × 15.6 mm, 6000 × 4000) with the SEL16F28;
    // QGroundControl's CameraMetaData.json "Sony a6000 16mm" (interval 1.0 s).
    ("Sony a6000 16mm", 23.5, 15.6, 6000.0, 4000.0, 16.0, 1.0),
    // Sony ILCE-7RM4 specifications (35.7 × 23.8 mm, 9504 × 6336); QGroundControl's
    // CameraMetaData.json "Sony a7r IV 35mm" (interval 1.0 s).
    ("Sony a7r IV 35mm", 35.7, 23.8, 9504.0, 6336.0, 35.0, 1.0),
    // DJI Zenmuse P1 specifications (full frame 35.9 × 24 mm, 8192 × 5460, DL 35mm
    // F2.8 LS ASPH lens, minimum photo interval 0.7 s).
    ("DJI Zenmuse P1 35mm", 35.9, 24.0, 8192.0, 5460.0, 35.0, 0.7),
    // DJI Mavic 3 Enterprise specifications (4/3 CMOS 17.3 × 13 mm, 5280 × 3956, 24 mm
    // equivalent = 12.29 mm, minimum photo interval 0.7 s).
    ("DJI Mavic 3E", 17.3, 13.0, 5280.0, 3956.0, 12.29, 0.7),
    // DJI Phantom 4 RTK specifications (1" CMOS 13.2 × 8.8 mm, 5472 × 3648, 8.8 mm /
    // 24 mm equivalent, interval shooting from 2 s).
    ("DJI Phantom 4 RTK", 13.2, 8.8, 5472.0, 3648.0, 8.8, 2.0),
    // Ricoh GR II specifications (APS-C 23.7 × 15.7 mm, 4928 × 3264, 18.3 mm);
    // QGroundControl's CameraMetaData.json "Ricoh GR II".
    ("Ricoh GR II", 23.7, 15.7, 4928.0, 3264.0, 18.3, 0.0),
    // Parrot Sequoia RGB camera (6.17 × 4.63 mm, 4608 × 3456, 4.9 mm, 1 s):
    // QGroundControl's CameraMetaData.json "Parrot Sequioa RGB".
    ("Parrot Sequoia RGB", 6.17, 4.63, 4608.0, 3456.0, 4.9, 1.0),
    // MicaSense RedEdge (4.8 × 3.6 mm, 1280 × 960, 5.5 mm): QGroundControl's
    // CameraMetaData.json "RedEdge"; MicaSense gives 1 capture per second.
    ("MicaSense RedEdge", 4.8, 3.6, 1280.0, 960.0, 5.5, 1.0),
    // Sentera 65R (29.9 × 22.4 mm, 9344 × 7000, 27.4 mm, 0.3 s): QGroundControl's
    // CameraMetaData.json "Sentera 65R Sensor".
    ("Sentera 65R", 29.9, 22.4, 9344.0, 7000.0, 27.4, 0.3),
    // Sony RX100 II specifications (1" 13.2 × 8.8 mm, 5472 × 3648, 10.4 mm at 28 mm
    // equivalent): QGroundControl's CameraMetaData.json "Sony RX100 II 28mm".
    ("Sony RX100 II 28mm", 13.2, 8.8, 5472.0, 3648.0, 10.4, 0.0),
];

/// Every built-in camera.
pub fn builtin() -> Vec<Camera> {
    TABLE
        .iter()
        .map(|&(name, sw, sh, iw, ih, f, t)| Camera {
            name: name.into(),
            sensor_width_mm: sw,
            sensor_height_mm: sh,
            image_width_px: iw,
            image_height_px: ih,
            focal_length_mm: f,
            landscape: true,
            min_trigger_interval_s: t,
        })
        .collect()
}

/// The built-in camera called `name` (case and surrounding spaces ignored).
pub fn by_name(name: &str) -> Option<Camera> {
    let name = name.trim();
    builtin()
        .into_iter()
        .find(|c| c.name.eq_ignore_ascii_case(name))
}

/// The built-in cameras' names, for an error that lists them.
pub fn names() -> Vec<&'static str> {
    TABLE.iter().map(|r| r.0).collect()
}

impl Camera {
    /// Ground sampling distance (cm/px) at `height_m` above the ground.
    pub fn gsd_cm(&self, height_m: f64) -> f64 {
        height_m * self.sensor_width_mm * 100.0 / (self.image_width_px * self.focal_length_mm)
    }

    /// The height above the ground (m) that gives `gsd_cm`.
    pub fn height_for_gsd(&self, gsd_cm: f64) -> f64 {
        self.image_width_px * gsd_cm * self.focal_length_mm / (self.sensor_width_mm * 100.0)
    }

    /// The footprint on flat ground at `height_m`: (across the track, along it) in m.
    pub fn footprint_m(&self, height_m: f64) -> (f64, f64) {
        let gsd_m = self.gsd_cm(height_m) / 100.0;
        let (w, h) = (self.image_width_px * gsd_m, self.image_height_px * gsd_m);
        if self.landscape {
            (w, h)
        } else {
            (h, w)
        }
    }
}

/// A camera with its height and overlaps: the survey's derived distances.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Survey {
    /// The camera.
    pub camera: Camera,
    /// Height above the ground (m): the flight level.
    pub height_m: f64,
    /// GSD at that height (cm/px).
    pub gsd_cm: f64,
    /// Side overlap between neighbouring bands' photos (fraction).
    pub side_overlap: f64,
    /// Front overlap between consecutive photos (fraction).
    pub front_overlap: f64,
    /// Footprint across the track (m).
    pub footprint_side_m: f64,
    /// Footprint along the track (m).
    pub footprint_front_m: f64,
    /// Band spacing: the footprint across less the side overlap (m).
    pub band_spacing_m: f64,
    /// Distance between photos: the footprint along less the front overlap (m).
    pub trigger_distance_m: f64,
    /// Keep triggering through the turns between bands.
    pub trigger_in_turns: bool,
    /// Stop at each photo and capture (MAV_CMD_IMAGE_START_CAPTURE) instead of
    /// triggering by distance in flight.
    pub hover_and_capture: bool,
}

impl Survey {
    /// The distances of `camera` at `height_m` with these overlaps.
    pub fn new(camera: Camera, height_m: f64, side_overlap: f64, front_overlap: f64) -> Self {
        let (side, front) = camera.footprint_m(height_m);
        Self {
            gsd_cm: camera.gsd_cm(height_m),
            camera,
            height_m,
            side_overlap,
            front_overlap,
            footprint_side_m: side,
            footprint_front_m: front,
            band_spacing_m: side * (1.0 - side_overlap),
            trigger_distance_m: front * (1.0 - front_overlap),
            trigger_in_turns: false,
            hover_and_capture: false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// SURVEY.md §c1's worked example: Sony a6000 16 mm at 100 m.
    #[test]
    fn the_a6000_at_100_m_gives_survey_mds_figures() {
        let s = Survey::new(by_name("sony A6000 16mm ").unwrap(), 100.0, 0.7, 0.7);
        assert!((s.gsd_cm - 2.448).abs() < 1e-3, "{}", s.gsd_cm);
        assert!((s.footprint_side_m - 146.875).abs() < 1e-9);
        assert!((s.footprint_front_m - 97.917).abs() < 1e-3);
        assert!((s.band_spacing_m - 44.06).abs() < 0.01);
        assert!((s.trigger_distance_m - 29.37).abs() < 0.01);
    }

    /// For every built-in camera, at two heights and two overlap pairs, the
    /// distances equal SURVEY.md's formulas written out here from the table's row.
    #[test]
    fn every_builtin_camera_follows_the_formulas() {
        assert!(TABLE.len() >= 8);
        for &(name, sw, _sh, iw, ih, f, _) in TABLE {
            let camera = by_name(name).unwrap();
            for (h, side, front) in [(100.0, 0.7, 0.7), (37.5, 0.6, 0.8)] {
                let s = Survey::new(camera.clone(), h, side, front);
                let gsd = h * sw * 100.0 / (iw * f);
                let tol = 1e-9 * gsd.max(1.0);
                assert!((s.gsd_cm - gsd).abs() < tol, "{name}");
                let spacing = iw * gsd / 100.0 * (1.0 - side);
                let trigger = ih * gsd / 100.0 * (1.0 - front);
                assert!(
                    (s.band_spacing_m - spacing).abs() < 1e-9 * spacing,
                    "{name}"
                );
                assert!(
                    (s.trigger_distance_m - trigger).abs() < 1e-9 * trigger,
                    "{name}"
                );
                assert!((camera.height_for_gsd(gsd) - h).abs() < 1e-9 * h, "{name}");
            }
        }
    }

    #[test]
    fn portrait_swaps_the_footprint() {
        let mut c = by_name("DJI Mavic 3E").unwrap();
        let (a, b) = c.footprint_m(80.0);
        c.landscape = false;
        assert_eq!(c.footprint_m(80.0), (b, a));
        assert!(a > b);
    }

    #[test]
    fn names_are_unique_and_unknown_names_are_none() {
        let names = names();
        for (k, n) in names.iter().enumerate() {
            assert!(
                !names[k + 1..].iter().any(|m| m.eq_ignore_ascii_case(n)),
                "{n}"
            );
        }
        assert!(by_name("Hasselblad").is_none());
    }
}
