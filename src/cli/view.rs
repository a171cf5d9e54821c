//! `rivernav view`: recordings in the embedded Rerun viewer, laid out.

use std::path::PathBuf;

use anyhow::bail;
use clap::Args;

/// Flags of `view`.
#[derive(Debug, Args)]
pub struct ViewArgs {
    /// Recordings to open (.rrd).
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Render the layout to this PNG and exit (works under Xvfb on the software driver).
    #[arg(long, value_name = "PNG")]
    screenshot_to: Option<PathBuf>,
    /// Window size in points, WIDTHxHEIGHT.
    #[arg(long, default_value = "1280x720")]
    window_size: String,
    /// Follow the recording while it is written (and each new attempt written to the same
    /// path), as `rivernav pilot --viewer` opens it.
    #[arg(long)]
    follow: bool,
}

/// Parses `WIDTHxHEIGHT`.
pub(super) fn window_size(text: &str) -> anyhow::Result<[f32; 2]> {
    let parsed = text
        .split_once('x')
        .and_then(|(w, h)| Some([w.parse::<f32>().ok()?, h.parse::<f32>().ok()?]));
    match parsed {
        Some([w, h]) if (200.0..=8000.0).contains(&w) && (200.0..=8000.0).contains(&h) => {
            Ok([w, h])
        }
        _ => bail!("bad --window-size '{text}': use WIDTHxHEIGHT in points, e.g. 1280x720"),
    }
}

/// Runs `view`.
#[cfg(feature = "viewer")]
pub fn run(args: &ViewArgs) -> anyhow::Result<()> {
    let options = rivernav::inspect::ViewOptions {
        screenshot_to: args.screenshot_to.clone(),
        window_size: Some(window_size(&args.window_size)?),
        settle_s: None,
        follow: args.follow,
    };
    let report = rivernav::inspect::view(&args.files, &options)?;
    if let Some(png) = &args.screenshot_to {
        println!(
            "screenshot: {} (first frame after {:.2} s)",
            png.display(),
            report.first_frame_s
        );
    }
    Ok(())
}

/// Runs `view` (this build has no viewer).
#[cfg(not(feature = "viewer"))]
pub fn run(args: &ViewArgs) -> anyhow::Result<()> {
    window_size(&args.window_size)?;
    for f in &args.files {
        rivernav::inspect::Recording::read(f)?;
    }
    bail!(
        "this rivernav was built without the `viewer` feature: rebuild with default features, or open the files with a stock viewer (`pip install rerun-sdk==0.36.3`, then `rerun {}`)",
        args.files
            .iter()
            .map(|f| f.display().to_string())
            .collect::<Vec<_>>()
            .join(" ")
    )
}
