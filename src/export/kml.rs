//! KML 2.2 (OGC 07-147r2) for a look in Google Earth: the area (Polygon on the
//! ground), the zigzag (LineString clamped to the ground) and the FM² path
//! (LineString, `altitudeMode` absolute: heights above mean sea level, the map's
//! datum taken as MSL, see [`super::mission`]), each with a name and a style; with a
//! home, the home and the transit legs as placemarks of their own.
//!
//! Written by hand: the document is small and fixed, and every text goes through
//! [`escape`].

use std::fmt::Write;

use super::ExportError;
use crate::control::Control;
use crate::plan::PlanResult;
use crate::terrain::GeoOrigin;

/// The KML document of `result`. Fails with [`ExportError::NoOrigin`] without a
/// georeference, and with [`ExportError::Cancelled`] once `control` is (polled every
/// [`super::POLL_EVERY`] points).
pub fn kml(result: &PlanResult, control: &Control) -> Result<String, ExportError> {
    let origin = result.origin.as_ref().ok_or(ExportError::NoOrigin)?;
    let mut ring = result.area.clone();
    if let Some(&first) = ring.first() {
        ring.push(first);
    }
    let flat = |pts: &[[f64; 2]]| {
        coordinates(
            origin,
            pts.iter().map(|p| [p[0], p[1], 0.0]),
            /* with_altitude */ false,
            control,
        )
    };
    let mut summary = format!(
        "α = {:.2}°, Ct(α) = {:.1} m, band spacing {:.1} m, path {:.1} m, flight level {:.1} m \
         (mean |error| {:.2} m, max {:.2} m), coverage {:.1} %",
        result.alpha_deg,
        result.cost_m,
        result.band_spacing_m,
        result.path_length_m,
        result.flight_level.target_m,
        result.flight_level.mean_abs_error_m,
        result.flight_level.max_abs_error_m,
        100.0 * result.coverage.covered_fraction,
    );
    if let Some(dem) = &result.grid.dem {
        summary = format!("{summary}. {}", super::mission::dem_note(dem));
    }

    let mut out = String::new();
    out.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    out.push_str("<kml xmlns=\"http://www.opengis.net/kml/2.2\">\n<Document>\n");
    tag(&mut out, 1, "name", "fm2cover coverage mission");
    tag(&mut out, 1, "description", &summary);
    style(&mut out, "area", "ff00a5ff", 2.0, Some("4000a5ff"));
    style(&mut out, "zigzag", "ffffffff", 1.5, None);
    style(&mut out, "path", "ff0000ff", 3.0, None);
    if result.transit.is_some() {
        style(&mut out, "transit", "ffff00ff", 2.0, None);
    }
    if result.exclusions.is_some() {
        style(&mut out, "hole", "ff808080", 1.5, Some("40808080"));
        style(&mut out, "no_fly", "ff0000ff", 2.0, Some("600000ff"));
        style(&mut out, "no_fly_margin", "ff0000ff", 1.0, Some("200000ff"));
        style(&mut out, "uncovered", "ff00ffff", 1.0, Some("6000ffff"));
    }

    placemark_open(&mut out, "Area", "area", "The area to cover.");
    out.push_str("    <Polygon>\n      <tessellate>1</tessellate>\n");
    out.push_str("      <altitudeMode>clampToGround</altitudeMode>\n");
    out.push_str("      <outerBoundaryIs><LinearRing><coordinates>");
    out.push_str(&flat(&ring)?);
    out.push_str("</coordinates></LinearRing></outerBoundaryIs>\n    </Polygon>\n");
    out.push_str("  </Placemark>\n");

    placemark_open(
        &mut out,
        "Zigzag",
        "zigzag",
        &format!(
            "The zigzag at α = {:.2}°: {:.1} m of bands and arcs.",
            result.alpha_deg, result.cost_m
        ),
    );
    line_string(&mut out, "clampToGround", true, &flat(&result.zigzag)?);
    out.push_str("  </Placemark>\n");

    placemark_open(
        &mut out,
        "FM² path",
        "path",
        &format!(
            "The 3D path, {:.1} m long, {:.1} m above the ground; altitudes above mean sea level.",
            result.path_length_m, result.flight_level.target_m
        ),
    );
    line_string(
        &mut out,
        "absolute",
        false,
        &coordinates(origin, result.path.iter().copied(), true, control)?,
    );
    out.push_str("  </Placemark>\n");
    if let Some(t) = &result.transit {
        transit_placemarks(&mut out, origin, t, control)?;
    }
    if let Some(survey) = &result.survey {
        photos(&mut out, origin, survey, control)?;
    }
    exclusion_placemarks(&mut out, origin, result, control)?;
    out.push_str("</Document>\n</kml>\n");
    Ok(out)
}

/// With a home: the home (Point on the ground) and each transit leg (LineString,
/// altitudes above mean sea level), named "Home", "Transit out", "Transit back" and
/// styled `transit`, their role in `ExtendedData`.
fn transit_placemarks(
    out: &mut String,
    origin: &GeoOrigin,
    t: &crate::plan::TransitReport,
    control: &Control,
) -> Result<(), ExportError> {
    placemark_open(out, "Home", "transit", "Take-off and landing.");
    role(out, "home");
    let home = coordinates(origin, std::iter::once(t.home), true, control)?;
    let _ = writeln!(
        out,
        "    <Point>\n      <altitudeMode>absolute</altitudeMode>\n      <coordinates>{home}</coordinates>\n    </Point>"
    );
    out.push_str("  </Placemark>\n");
    for (name, leg, points, length) in [
        ("Transit out", "out", &t.out, t.out_m),
        ("Transit back", "back", &t.back, t.back_m),
    ] {
        placemark_open(
            out,
            name,
            "transit",
            &format!(
                "Transit leg {leg}, {length:.1} m long, {:.1} m above the ground; altitudes above mean sea level.",
                t.agl_m
            ),
        );
        role(out, &format!("transit_{leg}"));
        line_string(
            out,
            "absolute",
            false,
            &coordinates(origin, points.iter().copied(), true, control)?,
        );
        out.push_str("  </Placemark>\n");
    }
    Ok(())
}

/// With holes or no-fly zones: each hole, zone, zone grown by its margin and
/// uncovered part as a Polygon on the ground, its role in `ExtendedData`.
fn exclusion_placemarks(
    out: &mut String,
    origin: &GeoOrigin,
    result: &PlanResult,
    control: &Control,
) -> Result<(), ExportError> {
    let Some(e) = &result.exclusions else {
        return Ok(());
    };
    let mut polygon = |name: String, kind: &str, text: String, rings: &[Vec<[f64; 2]>]| {
        placemark_open(out, &name, kind, &text);
        role(out, kind);
        out.push_str("    <Polygon>\n      <tessellate>1</tessellate>\n");
        out.push_str("      <altitudeMode>clampToGround</altitudeMode>\n");
        for (k, ring) in rings.iter().enumerate() {
            let boundary = if k == 0 {
                "outerBoundaryIs"
            } else {
                "innerBoundaryIs"
            };
            let closed = ring.iter().chain(ring.first()).map(|p| [p[0], p[1], 0.0]);
            let _ = writeln!(
                out,
                "      <{boundary}><LinearRing><coordinates>{}</coordinates></LinearRing></{boundary}>",
                coordinates(origin, closed, false, control)?
            );
        }
        out.push_str("    </Polygon>\n  </Placemark>\n");
        Ok::<(), ExportError>(())
    };
    for (n, h) in e.hole_rings.iter().enumerate() {
        let text = "A part of the area not to cover (may be flown over).".to_string();
        polygon(
            format!("Hole {}", n + 1),
            "hole",
            text,
            std::slice::from_ref(h),
        )?;
    }
    for (n, z) in e.zones.iter().enumerate() {
        let text = format!("Never entered, at any height; margin {:.1} m.", z.margin_m);
        polygon(
            format!("No-fly zone {}", n + 1),
            "no_fly",
            text,
            std::slice::from_ref(&z.polygon),
        )?;
        for o in &z.outline {
            let text = format!(
                "No-fly zone {} grown by its margin of {:.1} m.",
                n + 1,
                z.margin_m
            );
            let name = format!("No-fly zone {} with margin", n + 1);
            polygon(name, "no_fly_margin", text, std::slice::from_ref(o))?;
        }
    }
    for (n, rings) in super::fences::uncovered_polygons(result).iter().enumerate() {
        let text = "A part of what may be flown left uncovered.".to_string();
        polygon(format!("Uncovered {}", n + 1), "uncovered", text, rings)?;
    }
    Ok(())
}

fn role(out: &mut String, role: &str) {
    let _ = writeln!(
        out,
        "    <ExtendedData><Data name=\"role\"><value>{}</value></Data></ExtendedData>",
        escape(role)
    );
}

/// A survey's photo positions: a Folder of Points at their absolute altitudes.
fn photos(
    out: &mut String,
    origin: &GeoOrigin,
    survey: &crate::plan::survey::SurveyReport,
    control: &Control,
) -> Result<(), ExportError> {
    out.push_str("  <Folder>\n");
    tag(out, 2, "name", &format!("Photos ({})", survey.photo_count));
    for (k, p) in survey.photos.iter().enumerate() {
        if k % super::POLL_EVERY == 0 {
            control.checkpoint().map_err(|_| ExportError::Cancelled)?;
        }
        let [lon, lat] = origin.to_lon_lat(p.position[0], p.position[1]);
        let _ = writeln!(
            out,
            "    <Placemark><name>Photo {}</name><description>GSD {:.2} cm/px, {:.1} m above the ground</description><Point><altitudeMode>absolute</altitudeMode><coordinates>{lon:.8},{lat:.8},{:.3}</coordinates></Point></Placemark>",
            k + 1,
            p.gsd_cm,
            p.position[2] - p.ground_m,
            p.position[2],
        );
    }
    out.push_str("  </Folder>\n");
    Ok(())
}

/// Escape text for XML content and attribute values.
pub fn escape(text: &str) -> String {
    let mut s = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => s.push_str("&amp;"),
            '<' => s.push_str("&lt;"),
            '>' => s.push_str("&gt;"),
            '"' => s.push_str("&quot;"),
            '\'' => s.push_str("&apos;"),
            c => s.push(c),
        }
    }
    s
}

fn tag(out: &mut String, indent: usize, name: &str, text: &str) {
    let _ = writeln!(
        out,
        "{:w$}<{name}>{}</{name}>",
        "",
        escape(text),
        w = 2 * indent
    );
}

/// A shared style: ABGR colours as KML wants them (`aabbggrr`).
fn style(out: &mut String, id: &str, line_abgr: &str, width: f64, fill_abgr: Option<&str>) {
    let _ = writeln!(out, "  <Style id=\"{}\">", escape(id));
    let _ = writeln!(
        out,
        "    <LineStyle><color>{line_abgr}</color><width>{width}</width></LineStyle>"
    );
    if let Some(fill) = fill_abgr {
        let _ = writeln!(out, "    <PolyStyle><color>{fill}</color></PolyStyle>");
    }
    out.push_str("  </Style>\n");
}

fn placemark_open(out: &mut String, name: &str, style: &str, description: &str) {
    out.push_str("  <Placemark>\n");
    tag(out, 2, "name", name);
    tag(out, 2, "description", description);
    tag(out, 2, "styleUrl", &format!("#{style}"));
}

fn line_string(out: &mut String, altitude_mode: &str, tessellate: bool, coordinates: &str) {
    out.push_str("    <LineString>\n");
    if tessellate {
        out.push_str("      <tessellate>1</tessellate>\n");
    }
    tag(out, 3, "altitudeMode", altitude_mode);
    let _ = writeln!(out, "      <coordinates>{coordinates}</coordinates>");
    out.push_str("    </LineString>\n");
}

/// `lon,lat[,alt]` tuples separated by spaces (8 decimals of a degree: ~1 mm).
fn coordinates(
    origin: &GeoOrigin,
    points: impl Iterator<Item = [f64; 3]>,
    with_altitude: bool,
    control: &Control,
) -> Result<String, ExportError> {
    let mut s = String::new();
    for (k, p) in points.enumerate() {
        if k % super::POLL_EVERY == 0 {
            control.checkpoint().map_err(|_| ExportError::Cancelled)?;
        }
        let [lon, lat] = origin.to_lon_lat(p[0], p[1]);
        if k > 0 {
            s.push(' ');
        }
        let _ = if with_altitude {
            write!(s, "{lon:.8},{lat:.8},{:.3}", p[2])
        } else {
            write!(s, "{lon:.8},{lat:.8}")
        };
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::escape;

    #[test]
    fn escape_replaces_the_five_xml_specials() {
        assert_eq!(
            escape(r#"a < b & "c" > 'd' α"#),
            "a &lt; b &amp; &quot;c&quot; &gt; &apos;d&apos; α"
        );
        assert_eq!(escape("plain"), "plain");
    }
}
