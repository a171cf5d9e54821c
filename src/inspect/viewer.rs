//! The embedded Rerun viewer (`rivernav view`): opens recordings with their layout, and can
//! take a screenshot of the laid-out window and exit cleanly (the viewer's own
//! screenshot-then-quit panics on exit in 0.36.3, so rivernav takes the picture itself).

use std::io::BufReader;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use rerun::external::eframe;
use rerun::external::egui;
use rerun::external::re_log_channel::{DataSourceMessage, LogSource, log_channel};
use rerun::external::re_log_encoding::DecoderApp;
use rerun::external::re_viewer;

use super::read::{ReadError, Recording};

/// How to open the viewer.
#[derive(Debug, Clone, Default)]
pub struct ViewOptions {
    /// Write a PNG of the laid-out window here, then exit.
    pub screenshot_to: Option<PathBuf>,
    /// Window size in points (default: 1280×720).
    pub window_size: Option<[f32; 2]>,
    /// Seconds to let the recording load and lay out before the screenshot (default: 4).
    pub settle_s: Option<f32>,
    /// Follow the one file while it is written, and each new attempt written to it
    /// (`rivernav pilot --viewer`), instead of reading finished files.
    pub follow: bool,
}

/// The viewer could not show the recordings.
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    /// A recording is missing or unreadable.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// There is no display to open a window on.
    #[error(
        "no display to open the viewer on (DISPLAY and WAYLAND_DISPLAY are unset): open {} on a machine with a display, or run under Xvfb (`xvfb-run rivernav view …`)",
        files
    )]
    NoDisplay {
        /// The files that were to be shown.
        files: String,
    },
    /// The window or its renderer failed.
    #[error("the viewer failed: {0}")]
    Viewer(String),
    /// The screenshot could not be written.
    #[error("cannot write the screenshot '{}': {reason}", path.display())]
    Screenshot {
        /// Where it was to go.
        path: PathBuf,
        /// Why.
        reason: String,
    },
}

/// Whether a window can be opened here.
pub fn has_display() -> bool {
    ["DISPLAY", "WAYLAND_DISPLAY"]
        .iter()
        .any(|v| std::env::var_os(v).is_some_and(|s| !s.is_empty()))
}

/// What the viewer reports after closing.
#[derive(Debug, Clone, Copy)]
pub struct ViewReport {
    /// Time from the call until the first frame was drawn, s.
    pub first_frame_s: f64,
}

/// Opens `files` in the embedded viewer; returns when the window closes (or the screenshot
/// is written). Must be called on the main thread.
pub fn view(files: &[PathBuf], options: &ViewOptions) -> Result<ViewReport, ViewError> {
    let started = Instant::now();
    if options.follow && files.len() != 1 {
        return Err(ViewError::Viewer(format!(
            "--follow follows one recording; {} were given",
            files.len()
        )));
    }
    // Check every file first, so a bad one is named before any window opens (a followed
    // one may not be written yet).
    for f in files.iter().filter(|_| !options.follow) {
        let r = Recording::read(f)?;
        if let Some(cut) = &r.truncated {
            eprintln!(
                "warning: '{}' ends early ({cut}); showing what was written",
                f.display()
            );
        }
    }
    if !has_display() {
        return Err(ViewError::NoDisplay {
            files: files
                .iter()
                .map(|f| f.display().to_string())
                .collect::<Vec<_>>()
                .join(" "),
        });
    }
    let (tx, rx) = log_channel(LogSource::File {
        path: files.first().cloned().unwrap_or_default(),
    });
    if options.follow {
        let path = files[0].clone();
        let folder = path.parent().filter(|d| !d.as_os_str().is_empty());
        if folder.is_some_and(|d| !d.is_dir()) {
            return Err(ViewError::Viewer(format!(
                "--follow {}: its folder does not exist, so nothing can be written there",
                path.display()
            )));
        }
        if !path.exists() && !crate::files::partial_path(&path).exists() {
            eprintln!(
                "waiting for {} to be written (the viewer shows it as it grows)",
                path.display()
            );
        }
        std::thread::Builder::new()
            .name("follow".into())
            .spawn(move || super::follow::follow(path, tx))
            .map_err(|e| ViewError::Viewer(e.to_string()))?;
    } else {
        for f in files {
            for msg in read_messages(f)? {
                tx.send(DataSourceMessage::LogMsg(msg)).ok();
            }
        }
    }
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()
        .map_err(|e| ViewError::Viewer(e.to_string()))?;
    let token = re_viewer::MainThreadToken::i_promise_i_am_on_the_main_thread();
    let mut native = re_viewer::native::eframe_options(None);
    let [w, h] = options.window_size.unwrap_or([1280.0, 720.0]);
    // The window is the size asked for, never one that eframe restored from an earlier run,
    // and what eframe keeps goes to rivernav's own folder, not the user's Rerun viewer's.
    native.persist_window = false;
    native.viewport = native
        .viewport
        .with_inner_size([w, h])
        .with_title("rivernav")
        .with_app_id("rivernav");
    let report = std::sync::Arc::new(std::sync::Mutex::new(None::<f64>));
    let screenshot_error = std::sync::Arc::new(std::sync::Mutex::new(None::<String>));
    let (report_in, error_in) = (report.clone(), screenshot_error.clone());
    let target = options.screenshot_to.clone();
    let settle = Duration::from_secs_f32(options.settle_s.unwrap_or(4.0));
    let handle = runtime.handle().clone();
    eframe::run_native(
        "rivernav",
        native,
        Box::new(move |cc| {
            re_viewer::customize_eframe_and_setup_renderer(cc)?;
            let startup = re_viewer::StartupOptions {
                persist_state: false,
                ..Default::default()
            };
            let mut app = re_viewer::App::new(
                token,
                build_info(),
                re_viewer::AppEnvironment::Custom("rivernav".into()),
                startup,
                cc,
                None,
                re_viewer::AsyncRuntimeHandle::new_native(handle),
            );
            app.add_log_receiver(rx);
            Ok(Box::new(Shell {
                inner: app,
                started,
                target,
                settle,
                loaded_at: None,
                requested: false,
                report: report_in,
                error: error_in,
            }))
        }),
    )
    .map_err(|e| ViewError::Viewer(e.to_string()))?;
    if let (Some(path), Some(reason)) = (
        &options.screenshot_to,
        screenshot_error.lock().ok().and_then(|e| e.clone()),
    ) {
        return Err(ViewError::Screenshot {
            path: path.clone(),
            reason,
        });
    }
    let first_frame_s = report.lock().ok().and_then(|r| *r).unwrap_or(f64::NAN);
    Ok(ViewReport { first_frame_s })
}

fn read_messages(path: &Path) -> Result<Vec<rerun::log::LogMsg>, ReadError> {
    let file = std::fs::File::open(path).map_err(|source| ReadError::Open {
        path: path.to_path_buf(),
        source,
    })?;
    let decoder =
        DecoderApp::decode_eager(BufReader::new(file)).map_err(|e| ReadError::Corrupt {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
    // Stop quietly at a cut: everything before it is shown.
    Ok(decoder.map_while(Result::ok).collect())
}

/// rerun's build script fills these for its own binaries; rivernav fills them by hand.
fn build_info() -> rerun::external::re_build_info::BuildInfo {
    use rerun::external::re_build_info::{BuildInfo, CrateVersion};
    BuildInfo {
        crate_name: "rivernav".into(),
        features: "viewer".into(),
        version: CrateVersion::parse("0.36.3"),
        rustc_version: "".into(),
        llvm_version: "".into(),
        git_hash: "".into(),
        git_branch: "".into(),
        is_in_rerun_workspace: false,
        target_triple: "".into(),
        datetime: "".into(),
        is_debug_build: cfg!(debug_assertions),
    }
}

/// The viewer's app, plus the first-frame timing and the screenshot.
struct Shell {
    inner: re_viewer::App,
    started: Instant,
    target: Option<PathBuf>,
    settle: Duration,
    /// When the viewer had taken in every message of the files.
    loaded_at: Option<Instant>,
    requested: bool,
    report: std::sync::Arc<std::sync::Mutex<Option<f64>>>,
    error: std::sync::Arc<std::sync::Mutex<Option<String>>>,
}

impl eframe::App for Shell {
    fn clear_color(&self, visuals: &egui::Visuals) -> [f32; 4] {
        self.inner.clear_color(visuals)
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        self.inner.save(storage);
    }

    fn logic(&mut self, ctx: &egui::Context, frame: &mut eframe::Frame) {
        self.inner.logic(ctx, frame);
    }

    /// For a screenshot, the pointer is kept out of the window (under Xvfb it sits over the
    /// views and opens their hover tooltips).
    fn raw_input_hook(&mut self, ctx: &egui::Context, raw_input: &mut egui::RawInput) {
        self.inner.raw_input_hook(ctx, raw_input);
        if self.target.is_some() {
            raw_input.events.retain(|e| {
                !matches!(
                    e,
                    egui::Event::PointerMoved(_)
                        | egui::Event::MouseMoved(_)
                        | egui::Event::PointerButton { .. }
                )
            });
            raw_input.events.push(egui::Event::PointerGone);
        }
    }

    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        self.inner.ui(ui, frame);
        if let Ok(mut r) = self.report.lock()
            && r.is_none()
        {
            *r = Some(self.started.elapsed().as_secs_f64());
        }
        let Some(target) = self.target.clone() else {
            return;
        };
        let ctx = ui.ctx().clone();
        ctx.request_repaint();
        // The picture waits until every message is in and the images had time to decode.
        if self.loaded_at.is_none() && self.inner.msg_receive_set().queue_len() == 0 {
            self.loaded_at = Some(Instant::now());
        }
        let loaded = self
            .loaded_at
            .is_some_and(|t| t.elapsed() >= Duration::from_secs(2));
        if !self.requested && loaded && self.started.elapsed() >= self.settle {
            ctx.send_viewport_cmd(egui::ViewportCommand::Screenshot(egui::UserData::default()));
            self.requested = true;
        }
        if let Some(result) = take_screenshot(&ctx, &target) {
            if let (Err(e), Ok(mut slot)) = (result, self.error.lock()) {
                *slot = Some(e);
            }
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }
    }
}

/// The screenshot that the viewport sent back this frame (after
/// `ViewportCommand::Screenshot`), written to `path` as PNG: none until it has come,
/// `Some(Err(why))` when it could not be written.
pub fn take_screenshot(ctx: &egui::Context, path: &Path) -> Option<Result<(), String>> {
    let image = ctx.input(|i| {
        i.events.iter().find_map(|e| match e {
            egui::Event::Screenshot { image, .. } => Some(image.clone()),
            _ => None,
        })
    })?;
    let [w, h] = image.size;
    let rgba: Vec<u8> = image.pixels.iter().flat_map(|c| c.to_array()).collect();
    Some(
        image::save_buffer(
            path,
            &rgba,
            w as u32,
            h as u32,
            image::ExtendedColorType::Rgba8,
        )
        .map_err(|e| e.to_string()),
    )
}
