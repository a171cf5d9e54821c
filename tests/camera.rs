//! The camera, on whatever adapter the machine has (CI: Mesa's software Vulkan driver).
//! Properties with tolerances, no exact-pixel goldens. Fails when there is no adapter.

use nalgebra::{Vector2, Vector3};
use rivernav::camera::{Camera, CameraParams, Label, LabelImage, network_input};
use rivernav::episode::spawn_state;
use rivernav::flight::{FlightParams, FlightState};
use rivernav::observation::{Frame, Sensor};
use rivernav::world::{MapSpec, Species, Tree, World, catalogue, resolve};

fn camera() -> Camera {
    match Camera::new(CameraParams::default()) {
        Ok(c) => c,
        Err(e) => panic!("the camera needs an adapter here: {e}"),
    }
}

fn world(name: &str) -> World {
    World::generate(&resolve(name).expect("a catalogue map or spec"))
}

/// The UAV in the corridor middle at `s_m`, facing downstream, `height_m` above the water.
fn pose(world: &World, s_m: f32, height_m: f32) -> FlightState {
    let flight = FlightParams {
        height_m,
        ..Default::default()
    };
    spawn_state(world, s_m, &flight)
}

/// The arc length in the flown range where the river is straightest over the next 40 m.
fn straightest(world: &World) -> f32 {
    let r = &world.river;
    (0..((r.length_m - 45.0) / 5.0) as usize)
        .map(|i| 5.0 + i as f32 * 5.0)
        .min_by(|a, b| bend(world, *a).total_cmp(&bend(world, *b)))
        .unwrap_or(5.0)
}

fn bend(world: &World, s: f32) -> f32 {
    let h0 = world.river.heading_at(s);
    (0..=8)
        .map(|k| (world.river.heading_at(s + k as f32 * 5.0) - h0).abs())
        .fold(0.0, f32::max)
}

fn luminance(f: &Frame) -> f32 {
    let sum: f32 = f
        .rgb
        .chunks(3)
        .map(|p| 0.299 * p[0] as f32 + 0.587 * p[1] as f32 + 0.114 * p[2] as f32)
        .sum();
    sum / (f.width * f.height) as f32
}

fn share(
    labels: &LabelImage,
    label: Label,
    cols: std::ops::Range<u32>,
    rows: std::ops::Range<u32>,
) -> f32 {
    labels.share(label, cols, rows)
}

#[test]
fn frames_show_a_river_corridor() {
    let mut cam = camera();
    let w = world("map1");
    let s = straightest(&w);
    let c = cam.capture(&w, &pose(&w, s, 5.0)).expect("renders");
    let (fw, fh) = (c.frame.width, c.frame.height);
    assert_eq!((fw, fh), (320, 240));
    assert_eq!(c.frame.rgb.len(), 320 * 240 * 3);
    // Not a constant image.
    let first = &c.frame.rgb[..3];
    let differing = c.frame.rgb.chunks(3).filter(|p| *p != first).count();
    assert!(differing > 320 * 240 / 2, "frame is nearly constant");
    // Lower middle: mostly water. Top middle: mostly sky.
    let water = share(&c.labels, Label::Water, 100..220, 170..240);
    let sky = share(&c.labels, Label::Sky, 100..220, 0..30);
    assert!(water > 0.6, "water share {water} in the lower middle");
    assert!(sky > 0.6, "sky share {sky} at the top");
    // The banks and trees are there too.
    let sides = share(&c.labels, Label::Ground, 0..320, 0..240)
        + share(&c.labels, Label::Vegetation, 0..320, 0..240);
    assert!(sides > 0.2, "ground and vegetation share {sides}");
}

#[test]
fn a_tree_dead_ahead_grows_as_the_uav_approaches() {
    let mut w = world("easy:seed=7");
    let s = straightest(&w);
    let target = s + 30.0;
    let xy = w
        .river
        .point_in_world(target, w.river.corridor_offset_at(target));
    let base = Vector3::new(xy.x, xy.y, -1.0);
    w.vegetation.trees.push(Tree {
        species: Species::Broadleaf,
        base,
        axis: Vector3::z(),
        trunk_length_m: 6.0,
        trunk_radius_m: 0.3,
        canopy_centre: base + Vector3::new(0.0, 0.0, 6.0),
        canopy_radius_h_m: 2.5,
        canopy_radius_v_m: 2.2,
        tint: 0.0,
    });
    let mut cam = camera();
    let centre = |distance: f32, cam: &mut Camera| {
        let c = cam
            .capture(&w, &pose(&w, target - distance, 5.0))
            .expect("renders");
        share(&c.labels, Label::Vegetation, 130..190, 90..150)
    };
    let shares: Vec<f32> = [28.0, 16.0, 9.0, 5.0]
        .iter()
        .map(|&d| centre(d, &mut cam))
        .collect();
    assert!(
        shares.windows(2).all(|p| p[1] > p[0]),
        "vegetation share in the centre should grow: {shares:?}"
    );
    assert!(
        shares[3] > 0.8,
        "at 5 m the tree fills the centre: {shares:?}"
    );
}

#[test]
fn brighter_light_gives_brighter_frames() {
    let mut cam = camera();
    let mean = |light: &str, cam: &mut Camera| {
        let w = world(&format!("medium:{light}:seed=11"));
        let l: f32 = [40.0, 120.0, 200.0]
            .iter()
            .map(|&s| luminance(&cam.render(&w, &pose(&w, s, 5.0)).expect("renders")))
            .sum();
        l / 3.0
    };
    let (dark, normal, bright) = (
        mean("dark", &mut cam),
        mean("normal", &mut cam),
        mean("bright", &mut cam),
    );
    assert!(
        dark + 10.0 < normal && normal + 5.0 < bright,
        "mean luminance dark {dark}, normal {normal}, bright {bright}"
    );
}

#[test]
fn flying_higher_shows_more_sky() {
    let mut cam = camera();
    for name in ["map2", "map4"] {
        let w = world(name);
        let sky = |h: f32, cam: &mut Camera| -> f32 {
            [50.0, 130.0, 190.0]
                .iter()
                .map(|&s| {
                    cam.capture(&w, &pose(&w, s, h))
                        .expect("renders")
                        .labels
                        .share_all(Label::Sky)
                })
                .sum()
        };
        let (low, high) = (sky(3.0, &mut cam), sky(9.0, &mut cam));
        assert!(
            high > low * 1.1,
            "{name}: sky share at 3 m {low}, at 9 m {high}"
        );
    }
}

#[test]
fn every_catalogue_map_renders() {
    let mut cam = camera();
    for e in catalogue() {
        let w = World::generate(&e.spec);
        for k in 1..=3 {
            let s = w.river.length_m * k as f32 / 4.0;
            let c = cam.capture(&w, &pose(&w, s, 5.0)).expect("renders");
            let all = |l| c.labels.share_all(l);
            assert!(
                all(Label::Water) > 0.03,
                "{} at {s} m: no water in view",
                e.name
            );
            assert!(all(Label::Sky) > 0.01, "{} at {s} m: no sky", e.name);
            assert!(
                all(Label::Ground) + all(Label::Vegetation) > 0.1,
                "{} at {s} m: no banks",
                e.name
            );
            assert!(
                luminance(&c.frame) > 5.0,
                "{} at {s} m: black frame",
                e.name
            );
        }
    }
}

#[test]
fn the_same_pose_gives_the_same_pixels() {
    let w = world("map3");
    let (a, b) = (pose(&w, 60.0, 5.0), pose(&w, 140.0, 6.0));
    let mut cam = camera();
    let first = cam.observe(&w, &a);
    let _ = cam.observe(&w, &b);
    let other = world("map6");
    let _ = cam.observe(&other, &pose(&other, 30.0, 5.0));
    // (Frames are compared with `==`: their debug print is 230,400 numbers.)
    assert!(cam.observe(&w, &a) == first, "same camera, same pose");
    assert!(cam.take_error().is_none());
    assert!(camera().observe(&w, &a) == first, "a second camera");
    let batch = cam.render_batch(&w, &[b, a]).expect("renders");
    assert!(batch[1] == first, "in a batch");
}

#[test]
fn a_batch_over_several_submissions_keeps_its_order_and_pixels() {
    let w = world("map2");
    // More poses than one submission holds (32), so the last submission is only partly full.
    let poses: Vec<_> = (0..40)
        .map(|i| pose(&w, 10.0 + 5.0 * i as f32, 5.0))
        .collect();
    let mut cam = camera();
    let batch = cam.render_batch(&w, &poses).expect("renders");
    assert_eq!(batch.len(), poses.len());
    for (i, p) in poses.iter().enumerate() {
        assert!(
            batch[i] == cam.render(&w, p).expect("renders"),
            "frame {i} of the batch differs from the same pose rendered alone"
        );
    }
}

#[test]
fn a_thin_branch_across_the_view_is_visible_and_labelled() {
    let mut w = world("easy:seed=3");
    let s = straightest(&w);
    let uav = pose(&w, s, 5.0);
    let ahead = w
        .river
        .point_in_world(s + 6.0, w.river.corridor_offset_at(s + 6.0));
    let left = {
        let h = w.river.heading_at(s + 6.0);
        Vector2::new(-h.sin(), h.cos())
    };
    // A 4 cm branch 6 m ahead, across the view at eye height (a pixel or two wide).
    let z = uav.position.z + 0.8;
    let (a, b) = (ahead + left * 3.0, ahead - left * 3.0);
    w.vegetation.branches.push(rivernav::world::Branch {
        tree: 0,
        start: Vector3::new(a.x, a.y, z),
        end: Vector3::new(b.x, b.y, z),
        radius_m: 0.04,
    });
    let c = camera().capture(&w, &uav).expect("renders");
    let columns_hit = (120..200)
        .filter(|&x| (0..240).any(|y| c.labels.at(x, y) == Label::Branch))
        .count();
    assert!(
        columns_hit >= 76,
        "branch seen in {columns_hit} of 80 columns"
    );
    let thickest = (120..200)
        .map(|x| {
            (0..240)
                .filter(|&y| c.labels.at(x, y) == Label::Branch)
                .count()
        })
        .max()
        .unwrap_or(0);
    assert!(thickest <= 4, "a 4 cm branch at 6 m is {thickest} px thick");
}

#[test]
fn network_input_averages_the_frame() {
    let w = world("map2");
    let f = camera().render(&w, &pose(&w, 80.0, 5.0)).expect("renders");
    let small = network_input(&f);
    assert_eq!(
        (small.width, small.height, small.rgb.len()),
        (64, 64, 64 * 64 * 3)
    );
    assert!((luminance(&small) - luminance(&f)).abs() < 1.5);
}

#[test]
fn the_topdown_map_shows_the_river() {
    let w = world("map1");
    let img = camera().topdown(&w, 800).expect("renders");
    let (lo, hi) = w.bounds;
    let px_per_m = 800.0 / (hi - lo).x.max((hi - lo).y);
    assert_eq!(img.width.max(img.height), 800);
    let watery = w
        .river
        .points
        .iter()
        .step_by(10)
        .filter(|p| {
            let x = ((p.x - lo.x) * px_per_m) as u32;
            let y = ((hi.y - p.y) * px_per_m) as u32;
            let i = ((y.min(img.height - 1) * img.width + x.min(img.width - 1)) * 3) as usize;
            let (r, g, b) = (img.rgb[i], img.rgb[i + 1], img.rgb[i + 2]);
            b > r && g > r
        })
        .count();
    let total = w.river.points.iter().step_by(10).count();
    assert!(
        watery * 10 > total * 8,
        "{watery} of {total} centerline points look like water"
    );
}

#[test]
fn bad_parameters_are_refused() {
    let bad = CameraParams {
        width: 0,
        ..Default::default()
    };
    assert!(Camera::new(bad).is_err());
    let spec: MapSpec = resolve("map1").expect("catalogue");
    assert!(camera().topdown(&World::generate(&spec), 5).is_err());
}
