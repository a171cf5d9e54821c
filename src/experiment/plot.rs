//! The report's figures, drawn with plotters into a bitmap and written as PNG: grouped
//! bars with ±1 std error bars (several panels side by side), curves, histograms, and
//! paths over a river seen from above.

use std::path::Path;

use crate::policy::ControllerKind;
use plotters::prelude::*;
use plotters::style::FontStyle;

/// Figure size, pixels.
const PANEL_W: u32 = 520;
const HEIGHT: u32 = 420;

static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// A plot that could not be drawn or written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// plotters failed (its errors are generic over the backend, so kept as text).
    #[error("{}: cannot draw the figure: {reason}", path.display())]
    Draw {
        /// The figure file.
        path: std::path::PathBuf,
        /// What plotters said.
        reason: String,
    },
    /// The picture could not be encoded.
    #[error("{}: cannot encode the figure as PNG", path.display())]
    Encode {
        /// The figure file.
        path: std::path::PathBuf,
        /// What the encoder said.
        #[source]
        source: image::ImageError,
    },
    /// The file could not be written.
    #[error(transparent)]
    Write(#[from] crate::files::FileError),
}

/// One series of bars: a name for the legend, a colour, and per category a mean and a
/// standard deviation (none: no bar).
#[derive(Debug, Clone)]
pub struct Bars {
    /// Legend entry.
    pub name: String,
    /// Colour.
    pub colour: RGBColor,
    /// `(mean, std)` per category.
    pub values: Vec<Option<(f64, f64)>>,
}

/// One panel of grouped bars.
#[derive(Debug, Clone)]
pub struct Panel {
    /// Panel title.
    pub title: String,
    /// Category labels along x.
    pub categories: Vec<String>,
    /// The series, drawn side by side within each category.
    pub series: Vec<Bars>,
}

/// A histogram series.
#[derive(Debug, Clone)]
pub struct Histogram {
    /// Legend entry.
    pub name: String,
    /// Colour.
    pub colour: RGBColor,
    /// The values.
    pub values: Vec<f64>,
}

/// A path seen from above.
#[derive(Debug, Clone)]
pub struct Track {
    /// Legend entry.
    pub name: String,
    /// Colour.
    pub colour: RGBColor,
    /// `[x, y]` points, m.
    pub points: Vec<[f32; 2]>,
    /// Drawn as separate dots (places) instead of a line (a path).
    pub dots: bool,
}

/// A curve: a name for the legend, a colour, and its `(x, y)` points.
#[derive(Debug, Clone)]
pub struct Line {
    /// Legend entry.
    pub name: String,
    /// Colour.
    pub colour: RGBColor,
    /// The points, in order of x.
    pub points: Vec<(f64, f64)>,
}

/// One panel of curves, on its own y range.
#[derive(Debug, Clone)]
pub struct LinePanel {
    /// Panel title.
    pub title: String,
    /// What y is.
    pub y_label: String,
    /// The curves.
    pub lines: Vec<Line>,
}

/// The colour of each controller type in every figure.
pub fn controller_colour(name: &str) -> RGBColor {
    let [r, g, b] = ControllerKind::parse(name).map_or([110, 110, 110], |k| k.info().colour);
    RGBColor(r, g, b)
}

fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

fn err(path: &Path) -> impl Fn(String) -> PlotError + '_ {
    move |reason| PlotError::Draw {
        path: path.to_path_buf(),
        reason,
    }
}

/// Draws `panels` of grouped bars side by side under one title into `path` (PNG).
pub fn grouped_bars(
    path: &Path,
    title: &str,
    y_label: &str,
    panels: &[Panel],
) -> Result<(), PlotError> {
    register_font();
    let e = err(path);
    // Wide enough for the title and about 70 px per category.
    let categories: usize = panels.iter().map(|p| p.categories.len()).sum();
    let width = (PANEL_W * panels.len().max(1) as u32)
        .max(70 * categories as u32 + 120)
        .max(11 * title.len() as u32 + 40);
    let mut buf = vec![255u8; (width * HEIGHT * 3) as usize];
    {
        let root = titled_root(&mut buf, width, title, &e)?;
        let areas = root.split_evenly((1, panels.len().max(1)));
        let y_max = panels
            .iter()
            .flat_map(|p| p.series.iter().flat_map(|s| s.values.iter().flatten()))
            .map(|(m, s)| m + s)
            .fold(0.0_f64, f64::max)
            .max(1e-9)
            * 1.15;
        for (area, panel) in areas.iter().zip(panels) {
            let n = panel.categories.len().max(1);
            // Within a category, the bars of the series that have a value share its width.
            let present = |i: usize| {
                panel
                    .series
                    .iter()
                    .filter(|s| s.values.get(i).is_some_and(Option::is_some))
                    .count()
                    .max(1)
            };
            let rank = |i: usize, j: usize| {
                panel.series[..j]
                    .iter()
                    .filter(|s| s.values.get(i).is_some_and(Option::is_some))
                    .count()
            };
            let mut chart = ChartBuilder::on(area)
                .caption(&panel.title, ("sans-serif", 16))
                .margin(8)
                .x_label_area_size(36)
                .y_label_area_size(56)
                .build_cartesian_2d(0.0..n as f64, 0.0..y_max)
                .map_err(|x| e(x.to_string()))?;
            let cats = panel.categories.clone();
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(n * 2 + 1)
                .x_label_formatter(&|x| {
                    let i = x.floor() as usize;
                    if (x - i as f64 - 0.5).abs() < 1e-6 {
                        cats.get(i).cloned().unwrap_or_default()
                    } else {
                        String::new()
                    }
                })
                .y_desc(y_label)
                .label_style(("sans-serif", 13))
                .draw()
                .map_err(|x| e(x.to_string()))?;
            for (j, s) in panel.series.iter().enumerate() {
                let colour = s.colour;
                let bars = s.values.iter().enumerate().filter_map(|(i, v)| {
                    let (m, _) = (*v)?;
                    let slot = 0.8 / present(i) as f64;
                    let x0 = i as f64 + 0.1 + slot * rank(i, j) as f64;
                    Some(Rectangle::new(
                        [(x0, 0.0), (x0 + slot * 0.9, m)],
                        colour.filled(),
                    ))
                });
                chart
                    .draw_series(bars)
                    .map_err(|x| e(x.to_string()))?
                    .label(s.name.clone())
                    .legend(move |(x, y)| {
                        Rectangle::new([(x, y - 5), (x + 12, y + 5)], colour.filled())
                    });
                let whiskers = s.values.iter().enumerate().filter_map(|(i, v)| {
                    let (m, sd) = (*v)?;
                    let slot = 0.8 / present(i) as f64;
                    let x = i as f64 + 0.1 + slot * (rank(i, j) as f64 + 0.45);
                    Some(PathElement::new(
                        vec![(x, (m - sd).max(0.0)), (x, m + sd)],
                        BLACK.stroke_width(2),
                    ))
                });
                chart.draw_series(whiskers).map_err(|x| e(x.to_string()))?;
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 13))
                .position(SeriesLabelPosition::UpperRight)
                .draw()
                .map_err(|x| e(x.to_string()))?;
        }
        root.present().map_err(|x| e(x.to_string()))?;
    }
    write_png(path, &buf, width, HEIGHT)
}

/// Draws `panels` of curves side by side under one title into `path` (PNG), each panel
/// on the range of its own values.
pub fn line_panels(
    path: &Path,
    title: &str,
    x_label: &str,
    panels: &[LinePanel],
) -> Result<(), PlotError> {
    register_font();
    let e = err(path);
    let width = PANEL_W * panels.len().max(1) as u32;
    let mut buf = vec![255u8; (width * HEIGHT * 3) as usize];
    {
        let root = titled_root(&mut buf, width, title, &e)?;
        let areas = root.split_evenly((1, panels.len().max(1)));
        for (area, panel) in areas.iter().zip(panels) {
            // Points that are not numbers are left out; one point gets a range around it.
            let finite = |l: &Line| -> Vec<(f64, f64)> {
                let ok = |p: &&(f64, f64)| p.0.is_finite() && p.1.is_finite();
                l.points.iter().filter(ok).copied().collect()
            };
            let all: Vec<(f64, f64)> = panel.lines.iter().flat_map(finite).collect();
            let span = |v: &mut dyn Iterator<Item = f64>| {
                let (lo, hi) = v.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
                    (lo.min(x), hi.max(x))
                });
                match (lo.is_finite(), lo < hi) {
                    (false, _) => (0.0, 1.0),
                    (true, false) => (lo - 0.5, hi + 0.5),
                    (true, true) => (lo - 0.05 * (hi - lo), hi + 0.05 * (hi - lo)),
                }
            };
            let (x0, x1) = span(&mut all.iter().map(|p| p.0));
            let (y0, y1) = span(&mut all.iter().map(|p| p.1));
            let mut chart = ChartBuilder::on(area)
                .caption(&panel.title, ("sans-serif", 16))
                .margin(8)
                .x_label_area_size(36)
                .y_label_area_size(64)
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(|x| e(x.to_string()))?;
            chart
                .configure_mesh()
                .x_desc(x_label)
                .x_label_formatter(&|x| format!("{x}"))
                .y_desc(&panel.y_label)
                .label_style(("sans-serif", 13))
                .draw()
                .map_err(|x| e(x.to_string()))?;
            for line in &panel.lines {
                let colour = line.colour;
                chart
                    .draw_series(
                        LineSeries::new(finite(line), colour.stroke_width(2)).point_size(3),
                    )
                    .map_err(|x| e(x.to_string()))?
                    .label(line.name.clone())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 14, y)], colour.stroke_width(2))
                    });
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 13))
                .draw()
                .map_err(|x| e(x.to_string()))?;
        }
        root.present().map_err(|x| e(x.to_string()))?;
    }
    write_png(path, &buf, width, HEIGHT)
}

/// Draws one histogram panel per entry of `panels` (title, series) into `path` (PNG),
/// over `range` in `bins` bins, as lines of the share of values per bin.
pub fn histograms(
    path: &Path,
    title: &str,
    x_label: &str,
    range: (f64, f64),
    bins: usize,
    panels: &[(String, Vec<Histogram>)],
) -> Result<(), PlotError> {
    register_font();
    let e = err(path);
    let width = PANEL_W * panels.len().max(1) as u32;
    let mut buf = vec![255u8; (width * HEIGHT * 3) as usize];
    let width_bin = (range.1 - range.0) / bins as f64;
    let shares = |v: &[f64]| -> Vec<(f64, f64)> {
        let mut counts = vec![0usize; bins];
        for &x in v {
            let i = ((x - range.0) / width_bin)
                .floor()
                .clamp(0.0, bins as f64 - 1.0) as usize;
            counts[i] += 1;
        }
        let n = v.len().max(1) as f64;
        counts
            .iter()
            .enumerate()
            .map(|(i, &c)| (range.0 + (i as f64 + 0.5) * width_bin, c as f64 / n))
            .collect()
    };
    {
        let root = titled_root(&mut buf, width, title, &e)?;
        let areas = root.split_evenly((1, panels.len().max(1)));
        let y_max = panels
            .iter()
            .flat_map(|(_, s)| s.iter().flat_map(|h| shares(&h.values)))
            .map(|(_, y)| y)
            .fold(0.0_f64, f64::max)
            .max(1e-9)
            * 1.15;
        for (area, (panel_title, series)) in areas.iter().zip(panels) {
            let mut chart = ChartBuilder::on(area)
                .caption(panel_title, ("sans-serif", 16))
                .margin(8)
                .x_label_area_size(36)
                .y_label_area_size(56)
                .build_cartesian_2d(range.0..range.1, 0.0..y_max)
                .map_err(|x| e(x.to_string()))?;
            chart
                .configure_mesh()
                .x_desc(x_label)
                .y_desc("share of steps")
                .label_style(("sans-serif", 13))
                .draw()
                .map_err(|x| e(x.to_string()))?;
            for h in series {
                let colour = h.colour;
                chart
                    .draw_series(LineSeries::new(shares(&h.values), colour.stroke_width(2)))
                    .map_err(|x| e(x.to_string()))?
                    .label(format!("{} (n = {})", h.name, h.values.len()))
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 14, y)], colour.stroke_width(2))
                    });
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 13))
                .draw()
                .map_err(|x| e(x.to_string()))?;
        }
        root.present().map_err(|x| e(x.to_string()))?;
    }
    write_png(path, &buf, width, HEIGHT)
}

/// Draws `tracks` over the river between `banks` (left and right bank polylines, m) seen
/// from above, at equal scale on both axes, into `path` (PNG).
pub fn trajectories(
    path: &Path,
    title: &str,
    banks: &[Vec<[f32; 2]>; 2],
    tracks: &[Track],
) -> Result<(), PlotError> {
    register_font();
    let e = err(path);
    let all = banks
        .iter()
        .flatten()
        .chain(tracks.iter().flat_map(|t| &t.points));
    let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
    for p in all {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    if !(lo[0].is_finite() && lo[1].is_finite()) {
        (lo, hi) = ([0.0; 2], [1.0; 2]);
    }
    // Equal scale on both axes: the canvas takes the area's shape.
    let pad = 0.05 * (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1.0);
    let (x0, x1) = (f64::from(lo[0] - pad), f64::from(hi[0] + pad));
    let (y0, y1) = (f64::from(lo[1] - pad), f64::from(hi[1] + pad));
    let width: u32 = 1100;
    let plot_w = f64::from(width - 56 - 24);
    let height = ((plot_w * (y1 - y0) / (x1 - x0)) as u32 + 36 + 36 + 24).clamp(400, 1100);
    let mut buf = vec![255u8; (width * height * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
        let root = root
            .titled(title, ("sans-serif", 20))
            .map_err(|x| e(x.to_string()))?;
        let mut chart = ChartBuilder::on(&root)
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(56)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|x| e(x.to_string()))?;
        chart
            .configure_mesh()
            .max_light_lines(0)
            .x_desc("x (m)")
            .y_desc("y (m)")
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(|x| e(x.to_string()))?;
        let water = RGBColor(150, 190, 225);
        let shore: Vec<(f64, f64)> = banks[0]
            .iter()
            .chain(banks[1].iter().rev())
            .map(|p| (f64::from(p[0]), f64::from(p[1])))
            .collect();
        chart
            .draw_series(std::iter::once(Polygon::new(shore, water.filled())))
            .map_err(|x| e(x.to_string()))?;
        for t in tracks {
            let colour = t.colour;
            let xy = t.points.iter().map(|p| (f64::from(p[0]), f64::from(p[1])));
            if t.dots {
                chart
                    .draw_series(xy.map(|p| Circle::new(p, 4, colour.filled())))
                    .map_err(|x| e(x.to_string()))?
                    .label(t.name.clone())
                    .legend(move |(x, y)| Circle::new((x + 7, y), 4, colour.filled()));
                continue;
            }
            chart
                .draw_series(LineSeries::new(xy, colour.stroke_width(2)))
                .map_err(|x| e(x.to_string()))?
                .label(t.name.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 14, y)], colour.stroke_width(2))
                });
            if let Some(end) = t.points.last() {
                chart
                    .draw_series(std::iter::once(Cross::new(
                        (f64::from(end[0]), f64::from(end[1])),
                        6,
                        colour.stroke_width(2),
                    )))
                    .map_err(|x| e(x.to_string()))?;
            }
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 13))
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(|x| e(x.to_string()))?;
        root.present().map_err(|x| e(x.to_string()))?;
    }
    write_png(path, &buf, width, height)
}

/// Draws pictures in rows (each scaled to 320×240) with a caption under each and `title`
/// above, into `path` (PNG).
pub fn picture_grid(
    path: &Path,
    title: &str,
    rows: &[Vec<(String, image::RgbImage)>],
) -> Result<(), PlotError> {
    register_font();
    let e = err(path);
    const CELL: (u32, u32) = (320, 240);
    const CAPTION: u32 = 24;
    const TOP: u32 = 36;
    let cols = rows.iter().map(Vec::len).max().unwrap_or(1).max(1) as u32;
    let width = (cols * (CELL.0 + 8) + 8).max(11 * title.len() as u32 + 40);
    let height = TOP + rows.len().max(1) as u32 * (CELL.1 + CAPTION + 8);
    let mut canvas = image::RgbImage::from_pixel(width, height, image::Rgb([255, 255, 255]));
    for (r, row) in rows.iter().enumerate() {
        for (c, (_, img)) in row.iter().enumerate() {
            let cell = image::imageops::resize(img, CELL.0, CELL.1, image::imageops::Triangle);
            let x = 8 + c as i64 * i64::from(CELL.0 + 8);
            let y = i64::from(TOP) + r as i64 * i64::from(CELL.1 + CAPTION + 8);
            image::imageops::overlay(&mut canvas, &cell, x, y);
        }
    }
    let mut buf = canvas.into_raw();
    {
        let root = BitMapBackend::with_buffer(&mut buf, (width, height)).into_drawing_area();
        let text = |size| ("sans-serif", size).into_font().color(&BLACK);
        root.draw_text(title, &text(20), (8, 8))
            .map_err(|x| e(x.to_string()))?;
        for (r, row) in rows.iter().enumerate() {
            for (c, (caption, _)) in row.iter().enumerate() {
                let x = 8 + c as i32 * (CELL.0 + 8) as i32;
                let y = (TOP + r as u32 * (CELL.1 + CAPTION + 8) + CELL.1 + 4) as i32;
                root.draw_text(caption, &text(14), (x, y))
                    .map_err(|x| e(x.to_string()))?;
            }
        }
        root.present().map_err(|x| e(x.to_string()))?;
    }
    write_png(path, &buf, width, height)
}

/// A white drawing area of `width × HEIGHT` over `buf`, under `title`.
fn titled_root<'b>(
    buf: &'b mut [u8],
    width: u32,
    title: &str,
    e: &impl Fn(String) -> PlotError,
) -> Result<DrawingArea<BitMapBackend<'b>, plotters::coord::Shift>, PlotError> {
    let root = BitMapBackend::with_buffer(buf, (width, HEIGHT)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
    root.titled(title, ("sans-serif", 20))
        .map_err(|x| e(x.to_string()))
}

fn write_png(path: &Path, rgb: &[u8], w: u32, h: u32) -> Result<(), PlotError> {
    let mut png = Vec::new();
    image::ImageEncoder::write_image(
        image::codecs::png::PngEncoder::new(&mut png),
        rgb,
        w,
        h,
        image::ExtendedColorType::Rgb8,
    )
    .map_err(|source| PlotError::Encode {
        path: path.to_path_buf(),
        source,
    })?;
    crate::files::write_atomically(path, &png)?;
    Ok(())
}
