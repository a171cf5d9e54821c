//! Crash hot-spots: failures gathered from many flight recordings, counted per cause
//! (the tags each flight recorded at failure time, `Failure::tags`), per controller and
//! per map, and clustered into hot-spots per map. `write` turns the result into one
//! recording: a heat map over each top-down map, bar charts of the causes, and the camera
//! frames (with their attention overlay) of the last 2 s before each hot-spot's failures.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rerun::{
    BarChart, EncodedImage, Image, LineStrips2D, Points2D, RecordingStream, TextDocument, TextLog,
    Transform3D,
};
use serde::Serialize;

use super::read::{ReadError, Recording};
use crate::errors::error_chain;
use crate::failure::{Failure, TAG_COLOURS, TAGS};
use crate::record::{RecordError, map_xy, schema};
use crate::world::World;

/// Failures closer than this to a hot-spot's centre belong to it, m.
pub const HOTSPOT_RADIUS_M: f32 = 8.0;
/// How far before a failure its frames are shown, s.
pub const LEAD_UP_S: f64 = 2.0;
/// Hot-spots given frames, at most.
const HOTSPOTS_WITH_FRAMES: usize = 6;
/// Failures per hot-spot given frames, at most.
const FAILURES_WITH_FRAMES: usize = 4;

/// One failure found in a recording.
#[derive(Debug, Clone, Serialize)]
pub struct FoundFailure {
    /// The recording.
    pub file: PathBuf,
    /// The flight's id in it.
    pub flight: String,
    /// Who flew: the controller, else the pilot.
    pub flown_by: String,
    /// The map (catalogue name or spec).
    pub map: String,
    /// What the flight recorded.
    pub failure: Failure,
    /// Its tags.
    pub tags: Vec<&'static str>,
}

/// A cluster of failures on one map.
#[derive(Debug, Clone, Serialize)]
pub struct Hotspot {
    /// The map.
    pub map: String,
    /// Mean position of its failures, world frame, m.
    pub centre: [f32; 2],
    /// Indices into `HotspotReport::failures`.
    pub failures: Vec<usize>,
    /// Failures per tag.
    pub tags: BTreeMap<String, usize>,
}

/// Failures over many flights.
#[derive(Debug, Clone, Serialize)]
pub struct HotspotReport {
    /// Recordings read.
    pub files: usize,
    /// Flights with a stored outcome.
    pub flights: usize,
    /// Flights left out (no stored outcome: a recording cut short), as `file: flight`.
    pub skipped: Vec<String>,
    /// Files left out because they could not be read (not a rivernav recording, damaged
    /// from the start), as `file: why`.
    pub unreadable: Vec<String>,
    /// Every failure.
    pub failures: Vec<FoundFailure>,
    /// Failures per tag.
    pub by_tag: BTreeMap<String, usize>,
    /// Failures per tag, per controller (or pilot).
    pub by_flown_by: BTreeMap<String, BTreeMap<String, usize>>,
    /// Failures per tag, per map.
    pub by_map: BTreeMap<String, BTreeMap<String, usize>>,
    /// Hot-spots, most failures first.
    pub hotspots: Vec<Hotspot>,
    /// Each map's spec, for its bounds.
    #[serde(skip)]
    specs: BTreeMap<String, crate::world::MapSpec>,
}

/// Why hot-spots could not be made.
#[derive(Debug, thiserror::Error)]
pub enum HotspotError {
    /// A path given does not exist.
    #[error("'{}' does not exist", .0.display())]
    Missing(PathBuf),
    /// No recordings were found.
    #[error(
        "no flight recordings (.rrd) found in {0}: pass .rrd files or folders that hold them (e.g. a `rivernav dagger --record` run)"
    )]
    NoFlights(String),
    /// A recording read before could not be read again (to draw its frames).
    #[error(transparent)]
    Read(#[from] ReadError),
    /// None of the recordings could be read.
    #[error("none of the {} recordings could be read; the first: {}", .0.len(), .0.first().map_or("", String::as_str))]
    NoneReadable(Vec<String>),
    /// A folder could not be listed.
    #[error("cannot list '{}'", path.display())]
    List {
        /// The folder.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// Writing the recording failed.
    #[error(transparent)]
    Record(#[from] RecordError),
}

impl From<rerun::RecordingStreamError> for HotspotError {
    fn from(e: rerun::RecordingStreamError) -> Self {
        HotspotError::Record(e.into())
    }
}

/// The `.rrd` files among `paths`: files as given, folders searched recursively (each
/// folder once, so that a symlink loop ends).
pub fn find_recordings(paths: &[PathBuf]) -> Result<Vec<PathBuf>, HotspotError> {
    fn walk(
        dir: &Path,
        seen: &mut std::collections::HashSet<PathBuf>,
        out: &mut Vec<PathBuf>,
    ) -> Result<(), HotspotError> {
        if !seen.insert(std::fs::canonicalize(dir).unwrap_or_else(|_| dir.to_path_buf())) {
            return Ok(());
        }
        let list = |source: std::io::Error| HotspotError::List {
            path: dir.to_path_buf(),
            source,
        };
        let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
            .map_err(list)?
            .map(|e| e.map(|e| e.path()))
            .collect::<Result<_, _>>()
            .map_err(list)?;
        entries.sort();
        for p in entries {
            if p.is_dir() {
                walk(&p, seen, out)?;
            } else if p.extension().is_some_and(|e| e == "rrd") {
                out.push(p);
            }
        }
        Ok(())
    }
    let (mut out, mut seen) = (Vec::new(), std::collections::HashSet::new());
    for p in paths {
        if p.is_dir() {
            walk(p, &mut seen, &mut out)?;
        } else if p.exists() {
            out.push(p.clone());
        } else {
            return Err(HotspotError::Missing(p.clone()));
        }
    }
    Ok(out)
}

/// Reads the failures of every flight in `files` and clusters them; `on_file` is called
/// after each file is read.
pub fn analyse(
    files: &[PathBuf],
    on_file: &mut dyn FnMut(&Path),
) -> Result<HotspotReport, HotspotError> {
    let mut report = HotspotReport {
        files: files.len(),
        flights: 0,
        skipped: Vec::new(),
        unreadable: Vec::new(),
        failures: Vec::new(),
        by_tag: BTreeMap::new(),
        by_flown_by: BTreeMap::new(),
        by_map: BTreeMap::new(),
        hotspots: Vec::new(),
        specs: BTreeMap::new(),
    };
    for file in files {
        let rec = match Recording::read(file) {
            Ok(rec) => rec,
            Err(e) => {
                report.unreadable.push(error_chain(&e));
                on_file(file);
                continue;
            }
        };
        for id in rec.flight_ids() {
            let (Some(summary), Some(meta)) = (rec.summary(&id), rec.flight_meta(&id)) else {
                report.skipped.push(format!("{}: {id}", file.display()));
                continue;
            };
            report.flights += 1;
            report
                .specs
                .entry(meta.map.clone())
                .or_insert(meta.map_spec.clone());
            let flown_by = meta
                .controller
                .clone()
                .or_else(|| meta.pilot.as_ref().map(|p| p.name.clone()))
                .unwrap_or_else(|| id.clone());
            for failure in summary.failures {
                let tags = failure.tags();
                for t in &tags {
                    *report.by_tag.entry(t.to_string()).or_default() += 1;
                    *report
                        .by_flown_by
                        .entry(flown_by.clone())
                        .or_default()
                        .entry(t.to_string())
                        .or_default() += 1;
                    *report
                        .by_map
                        .entry(meta.map.clone())
                        .or_default()
                        .entry(t.to_string())
                        .or_default() += 1;
                }
                report.failures.push(FoundFailure {
                    file: file.clone(),
                    flight: id.clone(),
                    flown_by: flown_by.clone(),
                    map: meta.map.clone(),
                    failure,
                    tags,
                });
            }
        }
        on_file(file);
    }
    if report.flights == 0 && !report.unreadable.is_empty() {
        return Err(HotspotError::NoneReadable(report.unreadable));
    }
    if report.flights == 0 {
        let names: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
        return Err(HotspotError::NoFlights(if names.is_empty() {
            "the paths given".into()
        } else {
            names.join(", ")
        }));
    }
    report.hotspots = cluster(&report.failures);
    Ok(report)
}

/// Greedy clustering per map: the failure with the most neighbours within the radius
/// seeds a hot-spot that takes all of them; repeat with the rest.
fn cluster(failures: &[FoundFailure]) -> Vec<Hotspot> {
    let xy = |i: usize| {
        [
            failures[i].failure.position.x,
            failures[i].failure.position.y,
        ]
    };
    let near = |a: [f32; 2], b: [f32; 2]| (a[0] - b[0]).hypot(a[1] - b[1]) <= HOTSPOT_RADIUS_M;
    let mut left: Vec<usize> = (0..failures.len()).collect();
    let mut out = Vec::new();
    while !left.is_empty() {
        let neighbours = |i: usize| -> Vec<usize> {
            left.iter()
                .copied()
                .filter(|&j| failures[j].map == failures[i].map && near(xy(i), xy(j)))
                .collect()
        };
        let seed = *left
            .iter()
            .max_by_key(|&&i| (neighbours(i).len(), std::cmp::Reverse(i)))
            .expect("not empty");
        let members = neighbours(seed);
        left.retain(|i| !members.contains(i));
        let n = members.len() as f32;
        let centre = members.iter().fold([0.0, 0.0], |c, &i| {
            [c[0] + xy(i)[0] / n, c[1] + xy(i)[1] / n]
        });
        let mut tags = BTreeMap::new();
        for &i in &members {
            for t in &failures[i].tags {
                *tags.entry(t.to_string()).or_default() += 1;
            }
        }
        out.push(Hotspot {
            map: failures[seed].map.clone(),
            centre,
            failures: members,
            tags,
        });
    }
    out
}

/// A map name as an entity path part.
pub fn map_entity(map: &str) -> String {
    map.chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect()
}

impl HotspotReport {
    /// The maps with failures or flights, sorted.
    pub fn maps(&self) -> Vec<String> {
        self.specs.keys().cloned().collect()
    }

    /// The hot-spots that get frames.
    pub fn with_frames(&self) -> usize {
        self.hotspots.len().min(HOTSPOTS_WITH_FRAMES)
    }

    /// Writes the report into `rec` (whose layout is `record::hotspots_blueprint`).
    pub fn write(&self, rec: &RecordingStream) -> Result<(), HotspotError> {
        for map in self.maps() {
            self.write_map(rec, &map)?;
        }
        // One single-bar series per cause, named after it (a bar chart's own bars are
        // only numbered).
        let chart = |root: String, m: &BTreeMap<String, usize>| -> Result<(), HotspotError> {
            for (k, (tag, colour)) in TAGS.iter().zip(TAG_COLOURS).enumerate() {
                rec.log_static(
                    format!("{root}/{tag}"),
                    &BarChart::new(vec![*m.get(*tag).unwrap_or(&0) as f64])
                        .with_abscissa(vec![k as f64])
                        .with_color(colour),
                )?;
            }
            Ok(())
        };
        chart("causes/all".into(), &self.by_tag)?;
        if self.by_flown_by.len() > 1 {
            for (who, m) in &self.by_flown_by {
                chart(format!("causes/by_controller/{}", map_entity(who)), m)?;
            }
        }
        if self.by_map.len() > 1 {
            for (map, m) in &self.by_map {
                chart(format!("causes/by_map/{}", map_entity(map)), m)?;
            }
        }
        rec.log_static(
            schema::HOTSPOTS_SUMMARY,
            &TextDocument::new(self.markdown()).with_media_type(rerun::MediaType::markdown()),
        )?;
        for (k, h) in self.hotspots.iter().take(HOTSPOTS_WITH_FRAMES).enumerate() {
            self.write_frames(rec, k, h)?;
        }
        Ok(())
    }

    /// The map, the heat map, the failure markers and the hot-spot circles of one map.
    fn write_map(&self, rec: &RecordingStream, map: &str) -> Result<(), HotspotError> {
        let root = format!("maps/{}", map_entity(map));
        let world = World::generate(&self.specs[map]);
        let here: Vec<&FoundFailure> = self.failures.iter().filter(|f| f.map == map).collect();
        let (lo, hi) = world.bounds;
        let cell = 1.0_f32;
        let (w, h) = (
            ((hi.x - lo.x) / cell).ceil() as u32,
            ((hi.y - lo.y) / cell).ceil() as u32,
        );
        let heat = heat_image(&here, lo, hi, w, h, cell);
        // The map itself, from the first recording flown on it; its top-down view gets the
        // heat map painted in (the viewer draws an image's transparent pixels black over
        // another image, so the two cannot be layered).
        let mut painted = false;
        if let Some(f) = self
            .failures
            .iter()
            .find(|f| f.map == map)
            .or(self.failures.first())
        {
            for chunk in Recording::read(&f.file)?.chunks {
                let path = chunk.entity_path().to_string();
                let path = path.trim_start_matches('/');
                let Some(rest) = path.strip_prefix(schema::MAP) else {
                    continue;
                };
                let target = format!("{root}/map{rest}");
                let blob = (path == schema::MAP_TOPDOWN)
                    .then(|| {
                        chunk
                            .iter_component::<rerun::components::Blob>(
                                EncodedImage::descriptor_blob().component,
                            )
                            .flat_map(|b| b.to_vec())
                            .next()
                    })
                    .flatten();
                match blob.and_then(|b| paint_heat(&b.0, &heat, [w, h])) {
                    Some(jpeg) => {
                        rec.log_static(
                            target,
                            &EncodedImage::from_file_contents(jpeg).with_draw_order(-10.0),
                        )?;
                        painted = true;
                    }
                    None => {
                        rec.send_chunk(chunk.clone_with_new_entity_path(target.as_str().into()))
                    }
                }
            }
        }
        if !painted {
            rec.log_static(
                format!("{root}/heat"),
                &Transform3D::from_translation_scale(
                    {
                        let c = map_xy(lo.x, hi.y);
                        [c[0], c[1], 0.0]
                    },
                    [cell, cell, 1.0],
                ),
            )?;
            rec.log_static(
                format!("{root}/heat"),
                &Image::from_rgba32(heat, [w, h]).with_draw_order(-5.0),
            )?;
        }
        rec.log_static(
            format!("{root}/failures"),
            &Points2D::new(
                here.iter()
                    .map(|f| map_xy(f.failure.position.x, f.failure.position.y)),
            )
            .with_radii([0.8])
            // Unlabelled: every failure lies in a hot-spot, whose label names who failed
            // and why (a label of their own stood on top of it).
            .with_colors(here.iter().map(|f| f.failure.cause.colour()))
            .with_draw_order(20.0),
        )?;
        let spots: Vec<(usize, &Hotspot)> = self
            .hotspots
            .iter()
            .enumerate()
            .filter(|(_, h)| h.map == map)
            .collect();
        rec.log_static(
            format!("{root}/hotspots"),
            &LineStrips2D::new(spots.iter().map(|(_, h)| {
                (0..=48)
                    .map(|i| {
                        let a = i as f32 / 48.0 * std::f32::consts::TAU;
                        map_xy(
                            h.centre[0] + HOTSPOT_RADIUS_M * a.cos(),
                            h.centre[1] + HOTSPOT_RADIUS_M * a.sin(),
                        )
                    })
                    .collect::<Vec<_>>()
            }))
            .with_colors([[255, 255, 255]])
            .with_radii([0.3])
            .with_labels(spots.iter().map(|(k, h)| {
                let mut who = BTreeMap::new();
                for &i in &h.failures {
                    *who.entry(self.failures[i].flown_by.clone()).or_default() += 1;
                }
                let n = h.failures.len();
                let plural = if n == 1 { "" } else { "s" };
                format!(
                    "#{}: {n} failure{plural}, {} ({})",
                    k + 1,
                    top_tags(&who),
                    top_tags(&h.tags)
                )
            }))
            .with_draw_order(25.0),
        )?;
        Ok(())
    }

    /// The last seconds of camera frames before each of a hot-spot's failures, on the
    /// `hotspot_frame` timeline.
    fn write_frames(
        &self,
        rec: &RecordingStream,
        k: usize,
        h: &Hotspot,
    ) -> Result<(), HotspotError> {
        let root = schema::hotspot(k);
        let mut seq = 0_i64;
        for (n, &i) in h.failures.iter().take(FAILURES_WITH_FRAMES).enumerate() {
            let f = &self.failures[i];
            let source = Recording::read(&f.file)?;
            let t_fail = f64::from(f.failure.t_s);
            let window = |t: f64| t <= t_fail && t >= t_fail - LEAD_UP_S;
            let frames =
                source.encoded_images(&schema::flight_entity(&f.flight, schema::CAMERA_FRAME));
            let attention =
                source.encoded_images(&schema::flight_entity(&f.flight, schema::CAMERA_ATTENTION));
            rec.set_time_sequence(schema::TIMELINE_HOTSPOT, seq);
            rec.log(
                format!("{root}/info"),
                &TextLog::new(format!(
                    "hot-spot #{}, failure {}/{}: {} on {} at t = {:.1} s: {}",
                    k + 1,
                    n + 1,
                    h.failures.len().min(FAILURES_WITH_FRAMES),
                    f.flown_by,
                    f.map,
                    f.failure.t_s,
                    f.tags.join(", ")
                )),
            )?;
            for (stamp, jpeg) in frames.into_iter().filter(|(s, _)| window(s.t_s)) {
                rec.set_time_sequence(schema::TIMELINE_HOTSPOT, seq);
                seq += 1;
                rec.log(
                    format!("{root}/camera/frame"),
                    &EncodedImage::from_file_contents(jpeg.clone()).with_draw_order(0.0),
                )?;
                if let Some((_, png)) = attention.iter().find(|(s, _)| s.step == stamp.step) {
                    if let (Ok(a), Ok(fr)) =
                        (image::load_from_memory(png), image::load_from_memory(&jpeg))
                    {
                        rec.log(
                            format!("{root}/camera/attention"),
                            &Transform3D::from_scale([
                                fr.width() as f32 / a.width() as f32,
                                fr.height() as f32 / a.height() as f32,
                                1.0,
                            ]),
                        )?;
                    }
                    rec.log(
                        format!("{root}/camera/attention"),
                        &EncodedImage::from_file_contents(png.clone())
                            .with_opacity(0.45)
                            .with_draw_order(1.0),
                    )?;
                }
            }
        }
        Ok(())
    }

    /// The counts and hot-spots as a Markdown document.
    pub fn markdown(&self) -> String {
        let mut s = format!(
            "# Crash hot-spots\n\n{} failures in {} flights from {} recordings",
            self.failures.len(),
            self.flights,
            self.files
        );
        if !self.skipped.is_empty() {
            s.push_str(&format!(
                " ({} flights without a stored outcome left out)",
                self.skipped.len()
            ));
        }
        if !self.unreadable.is_empty() {
            s.push_str(&format!(
                " ({} unreadable files left out)",
                self.unreadable.len()
            ));
        }
        s.push_str(".\n\n| cause | all |");
        let whos: Vec<&String> = self.by_flown_by.keys().collect();
        for w in &whos {
            s.push_str(&format!(" {w} |"));
        }
        s.push_str("\n|---|---|");
        s.push_str(&"---|".repeat(whos.len()));
        s.push('\n');
        for t in TAGS {
            s.push_str(&format!("| {t} | {} |", self.by_tag.get(t).unwrap_or(&0)));
            for w in &whos {
                s.push_str(&format!(" {} |", self.by_flown_by[*w].get(t).unwrap_or(&0)));
            }
            s.push('\n');
        }
        s.push_str(
            "\n## Hot-spots\n\n| # | map | x, y (m) | failures | causes |\n|---|---|---|---|---|\n",
        );
        for (k, h) in self.hotspots.iter().enumerate().take(20) {
            s.push_str(&format!(
                "| {} | {} | {:.0}, {:.0} | {} | {} |\n",
                k + 1,
                h.map,
                h.centre[0],
                h.centre[1],
                h.failures.len(),
                top_tags(&h.tags)
            ));
        }
        s
    }
}

/// Tags by count, as `branch 3, in_shadow 2`.
fn top_tags(tags: &BTreeMap<String, usize>) -> String {
    let mut v: Vec<(&String, &usize)> = tags.iter().collect();
    v.sort_by(|a, b| b.1.cmp(a.1).then(a.0.cmp(b.0)));
    v.iter()
        .map(|(t, n)| format!("{t} {n}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The top-down JPEG `jpeg` with the heat map `heat` (RGBA, `size` cells covering the same
/// area) blended in, as JPEG; none if the JPEG cannot be read.
fn paint_heat(jpeg: &[u8], heat: &[u8], size: [u32; 2]) -> Option<Vec<u8>> {
    let mut img = image::load_from_memory(jpeg).ok()?.to_rgb8();
    let (iw, ih) = img.dimensions();
    let [w, h] = size;
    for (x, y, px) in img.enumerate_pixels_mut() {
        let c = (u64::from(x) * u64::from(w) / u64::from(iw)).min(u64::from(w) - 1);
        let r = (u64::from(y) * u64::from(h) / u64::from(ih)).min(u64::from(h) - 1);
        let i = ((r * u64::from(w) + c) * 4) as usize;
        let a = f32::from(heat[i + 3]) / 255.0;
        for k in 0..3 {
            px.0[k] = (f32::from(px.0[k]) * (1.0 - a) + f32::from(heat[i + k]) * a) as u8;
        }
    }
    crate::record::jpeg(&crate::observation::Frame {
        width: iw,
        height: ih,
        rgb: img.into_raw(),
    })
    .ok()
}

/// A Gaussian density of the failures (σ = 3 m) over the map, yellow to red, transparent
/// where there are none; row 0 is the north edge.
fn heat_image(
    failures: &[&FoundFailure],
    lo: nalgebra::Vector2<f32>,
    hi: nalgebra::Vector2<f32>,
    w: u32,
    h: u32,
    cell: f32,
) -> Vec<u8> {
    let sigma = 3.0_f32;
    let mut density = vec![0.0_f32; (w * h) as usize];
    for f in failures {
        let (fx, fy) = (f.failure.position.x, f.failure.position.y);
        let reach = (3.0 * sigma / cell).ceil() as i64;
        let cx = ((fx - lo.x) / cell) as i64;
        let cy = ((hi.y - fy) / cell) as i64;
        for r in (cy - reach).max(0)..(cy + reach + 1).min(i64::from(h)) {
            for c in (cx - reach).max(0)..(cx + reach + 1).min(i64::from(w)) {
                let x = lo.x + (c as f32 + 0.5) * cell;
                let y = hi.y - (r as f32 + 0.5) * cell;
                let d2 = (x - fx).powi(2) + (y - fy).powi(2);
                density[(r as u32 * w + c as u32) as usize] += (-d2 / (2.0 * sigma * sigma)).exp();
            }
        }
    }
    let max = density.iter().fold(0.0_f32, |m, &d| m.max(d)).max(1e-6);
    density
        .iter()
        .flat_map(|&d| {
            let v = d / max;
            if v < 0.03 {
                [0, 0, 0, 0]
            } else {
                [
                    255,
                    (230.0 * (1.0 - v)) as u8,
                    0,
                    (60.0 + 170.0 * v.sqrt()) as u8,
                ]
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::failure::FailureCause;
    use nalgebra::Vector3;

    fn found(map: &str, x: f32, y: f32, cause: FailureCause) -> FoundFailure {
        let failure = Failure {
            t_s: 1.0,
            position: Vector3::new(x, y, 5.0),
            progress_m: x,
            cause,
            obstacle: None,
            in_shadow: false,
            water_in_view: Some(0.3),
        };
        FoundFailure {
            file: PathBuf::from("a.rrd"),
            flight: "vae".into(),
            flown_by: "vae".into(),
            map: map.into(),
            tags: failure.tags(),
            failure,
        }
    }

    #[test]
    fn clusters_keep_maps_apart_and_put_the_densest_first() {
        let f = vec![
            found("map1", 10.0, 0.0, FailureCause::Branch),
            found("map1", 12.0, 1.0, FailureCause::Branch),
            found("map1", 14.0, -1.0, FailureCause::Bank),
            found("map1", 80.0, 0.0, FailureCause::Trunk),
            found("map2", 11.0, 0.0, FailureCause::Bank),
        ];
        let h = cluster(&f);
        assert_eq!(h.len(), 3);
        assert_eq!(h[0].failures, vec![0, 1, 2]);
        assert_eq!(h[0].tags["branch"], 2);
        assert!((h[0].centre[0] - 12.0).abs() < 1e-5);
        assert!(
            h.iter()
                .all(|s| s.failures.iter().all(|&i| f[i].map == s.map))
        );
        assert_eq!(h.iter().map(|s| s.failures.len()).sum::<usize>(), 5);
    }

    #[test]
    fn the_heat_map_peaks_at_the_failures() {
        let f = found("map1", 10.5, 5.5, FailureCause::Bank);
        let lo = nalgebra::Vector2::new(0.0, 0.0);
        let hi = nalgebra::Vector2::new(20.0, 10.0);
        let img = heat_image(&[&f], lo, hi, 20, 10, 1.0);
        let alpha = |c: usize, r: usize| img[(r * 20 + c) * 4 + 3];
        // Row 4 from the north edge at y = 10 holds y = 5.5.
        assert!(alpha(10, 4) > alpha(3, 4));
        assert_eq!(alpha(0, 9), 0);
    }
}
