//! The report's figures as PNG.

use std::collections::BTreeMap;
use std::path::Path;

use super::numbers::{Numbers, by_group};
use super::{DIFFICULTIES, ReportError, VAE};
use crate::experiment::pictures::Picture;
use crate::experiment::plot::{
    Bars, Histogram, Panel, Track, controller_colour, grouped_bars, histograms, picture_grid,
    trajectories,
};
use crate::experiment::units::PilotResult;
use crate::failure::tag_colour;
use crate::policy::ControllerKind;
use crate::world::resolve;

pub(super) fn draw(dir: &Path, n: &Numbers, pilots: &[&PilotResult]) -> Result<(), ReportError> {
    let iterations: Vec<String> = (1..=n.scale.iterations)
        .map(|k| format!("iteration {k}"))
        .collect();
    let panels: Vec<Panel> = DIFFICULTIES
        .iter()
        .map(|d| Panel {
            title: format!("{d} maps"),
            categories: iterations.clone(),
            series: n
                .fig11
                .iter()
                .map(|(c, per)| Bars {
                    name: c.clone(),
                    colour: controller_colour(c),
                    values: per[*d]
                        .iter()
                        .map(|m| {
                            m.mean
                                .is_finite()
                                .then_some((100.0 * m.mean, 100.0 * m.std))
                        })
                        .collect(),
                })
                .collect(),
        })
        .collect();
    grouped_bars(
        &dir.join("fig11_intervention_rate.png"),
        "Fig. 11: intervention rate during DAgger (mean ± std over pilots)",
        "intervention rate (%)",
        &panels,
    )?;
    let single = |labels: Vec<String>, values: Vec<(f64, f64)>| -> Vec<Panel> {
        let series = ControllerKind::LEARNED
            .iter()
            .map(|c| Bars {
                name: c.name().into(),
                colour: controller_colour(c.name()),
                values: labels
                    .iter()
                    .zip(&values)
                    .map(|(l, v)| l.starts_with(&format!("{} ", c.name())).then_some(*v))
                    .collect(),
            })
            .collect();
        vec![Panel {
            title: String::new(),
            categories: labels,
            series,
        }]
    };
    let (l12, v12): (Vec<String>, Vec<(f64, f64)>) = n
        .fig12
        .iter()
        .map(|(l, m)| (l.clone(), (m.mean, m.std)))
        .unzip();
    grouped_bars(
        &dir.join("fig12_max_distance.png"),
        &format!(
            "Fig. 12: distance before the first failure on {} (mean ± std over trials)",
            n.scale.test_map
        ),
        "distance (m)",
        &single(l12, v12),
    )?;
    let (l13, v13): (Vec<String>, Vec<(f64, f64)>) = n
        .fig13
        .iter()
        .map(|(l, d)| (l.clone(), (d.per_failure_m, 0.0)))
        .unzip();
    grouped_bars(
        &dir.join("fig13_distance_per_failure.png"),
        &format!(
            "Fig. 13: average distance per failure on {}, random starts",
            n.scale.test_map
        ),
        "distance per failure (m)",
        &single(l13, v13),
    )?;
    let t4: Vec<Panel> = vec![Panel {
        title: String::new(),
        categories: vec!["processing time".into()],
        series: n
            .table4
            .iter()
            .map(|(c, m)| Bars {
                name: c.clone(),
                colour: controller_colour(c),
                values: vec![m.mean.is_finite().then_some((m.mean, m.std))],
            })
            .collect(),
    }];
    grouped_bars(
        &dir.join("fig14_processing_time.png"),
        "Fig. 14 / Table 4: processing time per frame",
        "ms per frame",
        &t4,
    )?;
    let lights = ["dark", "normal", "bright"];
    let f16 = vec![Panel {
        title: String::new(),
        categories: lights.iter().map(|l| l.to_string()).collect(),
        series: n
            .fig16
            .iter()
            .map(|(c, v)| Bars {
                name: format!("{c} (pilot {})", n.best[c]),
                colour: controller_colour(c),
                values: lights
                    .iter()
                    .map(|l| {
                        v.iter()
                            .find(|(x, _)| x == l)
                            .map(|(_, d)| (d.per_failure_m, 0.0))
                    })
                    .collect(),
            })
            .collect(),
    }];
    grouped_bars(
        &dir.join("fig16_light.png"),
        "Fig. 16: average distance per failure under three lights",
        "distance per failure (m)",
        &f16,
    )?;
    let f17 = vec![Panel {
        title: String::new(),
        categories: n.scale.heights_m.iter().map(|h| format!("{h} m")).collect(),
        series: n
            .fig17
            .iter()
            .map(|(c, v)| Bars {
                name: format!("{c} (pilot {})", n.best[c]),
                colour: controller_colour(c),
                values: n
                    .scale
                    .heights_m
                    .iter()
                    .map(|h| {
                        v.iter()
                            .find(|(x, _)| x == h)
                            .map(|(_, d)| (d.per_failure_m, 0.0))
                    })
                    .collect(),
            })
            .collect(),
    }];
    grouped_bars(
        &dir.join("fig17_height.png"),
        "Fig. 17: average distance per failure at four heights (leaving the river fails)",
        "distance per failure (m)",
        &f17,
    )?;
    let f = &n.fig18;
    let f18 = vec![Panel {
        title: String::new(),
        categories: vec![
            format!("taught map ({})", n.fig18.teach_repeat.taught_on),
            format!("test map ({})", n.scale.test_map),
        ],
        series: vec![
            Bars {
                name: format!(
                    "vae (pilot {})",
                    f.vae_pilot.map_or("-".into(), |p| p.to_string())
                ),
                colour: controller_colour(VAE),
                values: vec![
                    f.vae_training_map_m.map(|d| (f64::from(d), 0.0)),
                    f.vae_test_map_m.map(|d| (d, 0.0)),
                ],
            },
            Bars {
                name: "visual teach and repeat".into(),
                colour: RGB_GREY,
                values: vec![
                    Some((f64::from(f.teach_repeat.training_map_m), 0.0)),
                    Some((f64::from(f.teach_repeat.test_map_m), 0.0)),
                ],
            },
        ],
    }];
    grouped_bars(
        &dir.join("fig18_teach_repeat.png"),
        "Fig. 18: distance before the first failure, VAE vs teach and repeat",
        "distance (m)",
        &f18,
    )?;
    let panels19: Vec<(String, Vec<Histogram>)> = ControllerKind::LEARNED
        .iter()
        .map(|c| {
            let group = by_group(pilots, *c);
            let all: Vec<[f32; 2]> = group
                .iter()
                .flat_map(|p| p.tests.commands.iter().copied())
                .collect();
            (
                format!("{} group", c.name()),
                vec![
                    Histogram {
                        name: "pilot".into(),
                        colour: RGB_GREY,
                        values: all.iter().map(|c| f64::from(c[0])).collect(),
                    },
                    Histogram {
                        name: "model".into(),
                        colour: controller_colour(c.name()),
                        values: all.iter().map(|c| f64::from(c[1])).collect(),
                    },
                ],
            )
        })
        .collect();
    histograms(
        &dir.join("fig19_commands.png"),
        "Fig. 19: pilot commands and model predictions",
        "yaw rate (deg/s)",
        (-45.0, 45.0),
        18,
        &panels19,
    )?;
    draw_maps(dir, n, pilots)?;
    draw_pictures(dir, n, pilots)
}

/// The left and right banks of `map`'s river, a point every 2 m (none for an unknown map).
pub(super) fn banks(map: &str) -> [Vec<[f32; 2]>; 2] {
    let Ok(spec) = resolve(map) else {
        return [Vec::new(), Vec::new()];
    };
    let river = crate::world::World::generate(&spec).river;
    let steps = (river.length_m / 2.0) as usize;
    let side = |sign: f32| {
        (0..=steps)
            .map(|i| {
                let s = (i as f32 * 2.0).min(river.length_m);
                let p = river.point_in_world(s, sign * 0.5 * river.width_at(s));
                [p.x, p.y]
            })
            .collect()
    };
    [side(1.0), side(-1.0)]
}

/// The colour of a failure's first cause in Fig. 21 (a takeover: orange).
pub(super) fn cause_colour(tag: &str) -> plotters::style::RGBColor {
    let [r, g, b] = match tag {
        "takeover" => [255, 140, 0],
        _ => tag_colour(tag),
    };
    plotters::style::RGBColor(r, g, b)
}

/// Fig. 10 (the best controllers' paths) and Fig. 21 (where the test flights failed), over
/// the test map seen from above.
pub(super) fn draw_maps(
    dir: &Path,
    n: &Numbers,
    pilots: &[&PilotResult],
) -> Result<(), ReportError> {
    let banks = banks(&n.scale.test_map);
    let tracks: Vec<Track> = n
        .best
        .iter()
        .filter_map(|(c, p)| {
            let pilot = pilots.iter().find(|x| x.pilot == *p)?;
            Some(Track {
                name: format!("{c} (pilot {p}), {:.0} m", pilot.tests.trials_m.first()?),
                colour: controller_colour(c),
                points: pilot.tests.trial_path.clone(),
                dots: false,
            })
        })
        .collect();
    trajectories(
        &dir.join("fig10_trajectories.png"),
        &format!(
            "Fig. 10: first trial of each group's best controller on {} (x: where it ended)",
            n.scale.test_map
        ),
        &banks,
        &tracks,
    )?;
    let mut by_cause: BTreeMap<String, Vec<[f32; 2]>> = BTreeMap::new();
    for p in pilots {
        for f in &p.tests.test_failures {
            let cause = f.tags.first().cloned().unwrap_or_default();
            by_cause.entry(cause).or_default().push(f.xy);
        }
    }
    let spots: Vec<Track> = by_cause
        .into_iter()
        .map(|(cause, points)| Track {
            name: format!("{cause} ({})", points.len()),
            colour: cause_colour(&cause),
            points,
            dots: true,
        })
        .collect();
    trajectories(
        &dir.join("fig21_failure_spots.png"),
        &format!(
            "Fig. 21: where the test flights on {} failed, every pilot, by first cause",
            n.scale.test_map
        ),
        &banks,
        &spots,
    )?;
    Ok(())
}

/// Fig. 15 (the lights) and Fig. 20 (the attention of two networks trained on one pilot's
/// data), when the units kept their pictures.
pub(super) fn draw_pictures(
    dir: &Path,
    n: &Numbers,
    pilots: &[&PilotResult],
) -> Result<(), ReportError> {
    let decoded = |p: &Picture| p.image().map(|i| (p.caption.clone(), i));
    let lights: Vec<(String, image::RgbImage)> =
        n.similarity.lights.iter().filter_map(decoded).collect();
    if !lights.is_empty() {
        picture_grid(
            &dir.join("fig15_lighting.png"),
            &format!("Fig. 15: {} under the three lights", n.scale.test_map),
            &[lights],
        )?;
    }
    if let Some((pilot, pair)) = pilots
        .iter()
        .find_map(|p| Some((p.pilot, p.attention.as_ref()?)))
    {
        let rows: Vec<Vec<(String, image::RgbImage)>> = (0..2)
            .map(|k| {
                pair.places
                    .iter()
                    .filter_map(|pl| decoded(&pl[k]))
                    .collect()
            })
            .collect();
        picture_grid(
            &dir.join("fig20_attention.png"),
            &format!(
                "Fig. 20: Grad-CAM of the VAE (top) and a ResNet-8 (bottom) trained on pilot {pilot}'s data"
            ),
            &rows,
        )?;
    }
    Ok(())
}

pub(super) const RGB_GREY: plotters::style::RGBColor = plotters::style::RGBColor(120, 120, 120);
