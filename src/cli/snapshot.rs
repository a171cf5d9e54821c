//! `rivernav snapshot`: writes the camera frame at a point of a map (and optionally the
//! top-down map and the label image) as PNG files.

use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Args;
use rivernav::camera::{Camera, CameraParams};
use rivernav::episode::spawn_state;
use rivernav::flight::FlightParams;
use rivernav::observation::Frame;
use rivernav::world::{World, resolve};

/// Flags of `snapshot`.
#[derive(Debug, Args)]
pub struct SnapshotArgs {
    /// Catalogue map, one under another light, or spec (e.g. map5, novel1:dark, hard:autumn:dark:seed=3).
    #[arg(long, default_value = "map5")]
    map: String,
    /// Where along the river, m from the start; the UAV sits in the corridor middle facing downstream.
    #[arg(long, default_value_t = 120.0)]
    at: f32,
    /// Flight height above the water, m.
    #[arg(long, default_value_t = 5.0)]
    height: f32,
    /// Output PNG of the camera frame.
    #[arg(long, default_value = "frame.png")]
    out: PathBuf,
    /// Also write the top-down map of the whole world here.
    #[arg(long)]
    topdown: Option<PathBuf>,
    /// Longer side of the top-down map, pixels.
    #[arg(long, default_value_t = 1024)]
    topdown_px: u32,
    /// Also write the per-pixel labels here (colour-coded PNG).
    #[arg(long)]
    labels: Option<PathBuf>,
}

/// Renders and writes the images.
pub fn run(args: &SnapshotArgs) -> anyhow::Result<()> {
    let spec = resolve(&args.map)?;
    let world = World::generate(&spec);
    let flight = FlightParams {
        height_m: args.height,
        ..Default::default()
    };
    flight.validate()?;
    let state = spawn_state(&world, args.at.clamp(0.0, world.river.length_m), &flight);
    let mut camera = Camera::new(CameraParams::default())?;
    let capture = camera.capture(&world, &state)?;
    write_png(&capture.frame, &args.out)?;
    println!(
        "{}: {} at {:.0} m, {:.1} m high, on {}",
        args.out.display(),
        spec,
        state.progress_m,
        args.height,
        camera.gpu().adapter_name()
    );
    if let Some(path) = &args.labels {
        write_png(&capture.labels.to_frame(), path)?;
        println!("{}: labels", path.display());
    }
    if let Some(path) = &args.topdown {
        write_png(&camera.topdown(&world, args.topdown_px)?, path)?;
        println!("{}: top-down map", path.display());
    }
    Ok(())
}

fn write_png(frame: &Frame, path: &Path) -> anyhow::Result<()> {
    let img = image::RgbImage::from_raw(frame.width, frame.height, frame.rgb.clone())
        .context("frame size does not match its pixels")?;
    img.save(path)
        .with_context(|| format!("writing {}", path.display()))
}
