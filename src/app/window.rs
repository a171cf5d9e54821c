//! The window: the live camera view (with the agent's attention as an option), a HUD, and
//! the small map. It runs on its own thread (X11 and Wayland allow an event loop there),
//! so that the flight keeps the caller's thread and its 10 Hz.

use std::path::PathBuf;
use std::sync::mpsc::{self, Receiver};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use rerun::external::eframe;
use rerun::external::egui::{
    self, Align2, Color32, ColorImage, FontId, Key, Pos2, Rect, RichText, Stroke, TextureHandle,
    TextureOptions, Vec2,
};
use rerun::external::re_viewer;

use super::controls::{Controls, SPEEDS};
use super::hook::{FlightInfo, LivePort, LiveStep, Update};
use super::input::Stick;
use super::minimap::{self, AGENT, PERSON, Track};
use super::stats::Percentiles;
use crate::episode::{Event, StepRecord};
use crate::inspect::{has_display, take_screenshot};
use crate::nets::Heatmap;
use crate::observation::Frame;
use crate::pilot::Control;

/// The window thread's nice value.
const UI_NICE: i32 = 5;

/// How the window opens.
#[derive(Debug, Clone)]
pub struct WindowOptions {
    /// Its title.
    pub title: String,
    /// Its size, points.
    pub size: [f32; 2],
    /// Close the window after this many steps (a scripted run, a benchmark).
    pub close_after: Option<u64>,
    /// Write a PNG of the window when it closes after `close_after` steps.
    pub screenshot_to: Option<PathBuf>,
}

/// What the window measured while it was open.
#[derive(Debug, Clone, Default)]
pub struct WindowReport {
    /// Frames drawn.
    pub frames: u64,
    /// Time between frames drawn while a flight ran, ms.
    pub frame_ms: Option<Percentiles>,
    /// Whether a gamepad was connected.
    pub gamepad: bool,
}

/// The app could not open or run.
#[derive(Debug, thiserror::Error)]
pub enum AppError {
    /// There is no display.
    #[error(
        "no display to open the pilot app on (DISPLAY and WAYLAND_DISPLAY are unset): fly headless with `rivernav fly` (or `dagger` with a simulated pilot), or run under Xvfb (`xvfb-run rivernav pilot …`)"
    )]
    NoDisplay,
    /// The window or its renderer failed.
    #[error("the pilot app failed: {0}")]
    Window(String),
    /// The screenshot could not be written.
    #[error("cannot write the screenshot '{}': {reason}", path.display())]
    Screenshot {
        /// Where it was to go.
        path: PathBuf,
        /// Why.
        reason: String,
    },
}

/// Opens the window on its own thread; gives the flights' port to it and the thread, which
/// ends when the window closes.
pub fn open(
    options: WindowOptions,
) -> Result<(LivePort, JoinHandle<Result<WindowReport, AppError>>), AppError> {
    if !has_display() {
        return Err(AppError::NoDisplay);
    }
    let controls = Controls::new(false);
    let (tx, rx) = mpsc::channel();
    let context: Arc<Mutex<Option<egui::Context>>> = Arc::default();
    let wake_context = context.clone();
    let wake = Arc::new(move || {
        if let Some(ctx) = wake_context.lock().ok().and_then(|c| c.clone()) {
            ctx.request_repaint();
        }
    });
    let port = LivePort::new(controls.clone(), tx, wake);
    let (ready_tx, ready_rx) = mpsc::channel();
    let thread = std::thread::Builder::new()
        .name("pilot-app".into())
        .spawn(move || {
            // The window (and the rasterizer threads its renderer starts, which inherit
            // this) yields to the flight: the control loop's 10 Hz comes first.
            crate::threads::lower_this_threads_priority(UI_NICE);
            let report = Arc::new(Mutex::new(WindowReport::default()));
            let shot_error = Arc::new(Mutex::new(None::<String>));
            let (report_in, error_in, closed) =
                (report.clone(), shot_error.clone(), controls.clone());
            let mut native = re_viewer::native::eframe_options(None);
            native.persist_window = false;
            native.viewport = native
                .viewport
                .with_inner_size(options.size)
                .with_title(options.title.clone())
                .with_app_id("rivernav-pilot");
            native.event_loop_builder = Some(Box::new(|builder| {
                use winit::platform::x11::EventLoopBuilderExtX11;
                builder.with_any_thread(true);
            }));
            let screenshot = options.screenshot_to.clone();
            let result = eframe::run_native(
                "rivernav pilot",
                native,
                Box::new(move |cc| {
                    if let Ok(mut c) = context.lock() {
                        *c = Some(cc.egui_ctx.clone());
                    }
                    let _ = ready_tx.send(());
                    Ok(Box::new(PilotWindow::new(
                        controls, rx, &options, report_in, error_in,
                    )))
                }),
            );
            closed.update(|s| s.closed = true);
            result.map_err(|e| AppError::Window(e.to_string()))?;
            if let (Some(path), Some(reason)) =
                (screenshot, shot_error.lock().ok().and_then(|e| e.clone()))
            {
                return Err(AppError::Screenshot { path, reason });
            }
            Ok(report.lock().map(|r| r.clone()).unwrap_or_default())
        })
        .map_err(|e| AppError::Window(e.to_string()))?;
    // Wait for the window, or for the thread to end without one.
    loop {
        match ready_rx.recv_timeout(Duration::from_millis(100)) {
            Ok(()) => return Ok((port, thread)),
            Err(mpsc::RecvTimeoutError::Timeout) if !thread.is_finished() => continue,
            Err(_) => {
                return Err(match thread.join() {
                    Ok(Err(e)) => e,
                    _ => AppError::Window("the window closed before it opened".into()),
                });
            }
        }
    }
}

/// The flight as the window knows it.
#[derive(Default)]
struct Shown {
    info: Option<FlightInfo>,
    topdown: Option<TextureHandle>,
    camera: Option<TextureHandle>,
    attention: Option<TextureHandle>,
    last: Option<StepRecord>,
    path: Vec<([f32; 2], Control)>,
    failures: Vec<[f32; 2]>,
    ended: Option<String>,
}

struct PilotWindow {
    controls: Arc<Controls>,
    rx: Receiver<Update>,
    shown: Shown,
    stick: Stick,
    /// The step of a loaded recording to re-fly from.
    pick: usize,
    steps_seen: u64,
    last_frame: Option<Instant>,
    frame_ms: Vec<f32>,
    close_after: Option<u64>,
    screenshot: Option<PathBuf>,
    requested: bool,
    report: Arc<Mutex<WindowReport>>,
    shot_error: Arc<Mutex<Option<String>>>,
}

impl PilotWindow {
    fn new(
        controls: Arc<Controls>,
        rx: Receiver<Update>,
        options: &WindowOptions,
        report: Arc<Mutex<WindowReport>>,
        shot_error: Arc<Mutex<Option<String>>>,
    ) -> Self {
        Self {
            controls,
            rx,
            shown: Shown::default(),
            stick: Stick::new(),
            pick: 0,
            steps_seen: 0,
            last_frame: None,
            frame_ms: Vec::new(),
            close_after: options.close_after,
            screenshot: options.screenshot_to.clone(),
            requested: false,
            report,
            shot_error,
        }
    }

    /// Takes in what the flight sent.
    fn receive(&mut self, ctx: &egui::Context) {
        while let Ok(update) = self.rx.try_recv() {
            match update {
                Update::Flight(info) => {
                    let topdown =
                        ctx.load_texture("topdown", image(&info.topdown), TextureOptions::LINEAR);
                    self.shown = Shown {
                        info: Some(*info),
                        topdown: Some(topdown),
                        ..Shown::default()
                    };
                }
                Update::Step(step) => self.step(ctx, *step),
                Update::Ended(why) => self.shown.ended = Some(why),
            }
        }
    }

    fn step(&mut self, ctx: &egui::Context, step: LiveStep) {
        self.steps_seen += 1;
        let shown = &mut self.shown;
        if let Some(frame) = &step.frame {
            let img = image(frame);
            match &mut shown.camera {
                Some(t) => t.set(img, TextureOptions::NEAREST),
                None => {
                    shown.camera = Some(ctx.load_texture("camera", img, TextureOptions::NEAREST))
                }
            }
        }
        shown.attention = step
            .attention
            .as_ref()
            .map(|h| ctx.load_texture("attention", heat(h), TextureOptions::LINEAR));
        let r = &step.record;
        shown.path.push(([r.position[0], r.position[1]], r.control));
        for e in &r.events {
            if let Event::Failure(f) = e {
                shown.failures.push([f.position.x, f.position.y]);
            }
        }
        shown.last = Some(step.record);
    }

    /// Keys: steering, pause, step, restart, speed, overlay, quit.
    fn input(&mut self, ctx: &egui::Context) {
        let (stick, keys, close) = ctx.input(|i| {
            let pressed = |k| i.key_pressed(k);
            (
                self.stick.read(i),
                [
                    pressed(Key::Space),
                    pressed(Key::N),
                    pressed(Key::R),
                    pressed(Key::Num1),
                    pressed(Key::Num2),
                    pressed(Key::Num3),
                    pressed(Key::O),
                ],
                i.viewport().close_requested() || i.key_pressed(Key::Escape),
            )
        });
        let before = self.controls.get();
        let mut next = before;
        next.stick_dps = stick;
        let [pause, step, restart, s1, s2, s3, overlay] = keys;
        if pause {
            next.paused = !next.paused;
        }
        if step && next.paused {
            next.step_once += 1;
        }
        next.restart |= restart;
        for (hit, speed) in [s1, s2, s3].into_iter().zip(SPEEDS) {
            if hit {
                next.speed = speed;
            }
        }
        next.overlay ^= overlay;
        next.closed |= close;
        if next != before {
            self.controls.update(|s| *s = next);
        }
        // Closed by the person, or by the flights' side once it is done.
        if next.closed {
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }
    }

    fn hud(&mut self, ui: &mut egui::Ui) {
        let state = self.controls.get();
        let shown = &self.shown;
        let Some(info) = &shown.info else {
            ui.label("Waiting for the flight…");
            return;
        };
        ui.heading(&info.title);
        if let Some((path, dt)) = &info.recorded {
            ui.label("Pick a moment of the recorded flight (grey), then re-fly from it: the flight is re-simulated to there, and you fly on.");
            let last = path.len().saturating_sub(1);
            let mut pick = self.pick.min(last);
            ui.add(
                egui::Slider::new(&mut pick, 0..=last)
                    .custom_formatter(|v, _| format!("{:.1} s", v as f32 * dt)),
            );
            self.pick = pick;
            if ui.button("Re-fly from here").clicked() {
                let t = pick as f32 * dt;
                self.controls.update(|s| s.refly_at_s = Some(t));
            }
            if let Some(topdown) = &shown.topdown {
                let width = ui.available_width();
                minimap::draw(
                    ui,
                    width,
                    &Track {
                        texture: topdown,
                        bounds: info.bounds,
                        path: &[],
                        failures: &[],
                        heading_deg: 0.0,
                        recorded: Some((path, pick)),
                    },
                );
            }
            return;
        }
        let (status, colour) = match (&shown.ended, &shown.last, state.paused) {
            (Some(why), ..) => (
                format!("{why} — R: fly again, Esc: quit"),
                Color32::LIGHT_GRAY,
            ),
            (None, None, true) => ("Press Space to fly".to_string(), Color32::YELLOW),
            (None, _, true) => (
                "Paused — Space: go on, N: one step".to_string(),
                Color32::YELLOW,
            ),
            (None, Some(r), false) if r.control == Control::Pilot => {
                ("YOU FLY".to_string(), PERSON)
            }
            (None, _, false) if info.agent.is_some() => (
                format!(
                    "{} FLIES — steer to take over",
                    info.agent.as_deref().unwrap_or("agent").to_uppercase()
                ),
                AGENT,
            ),
            (None, ..) => ("YOU FLY (alone)".to_string(), PERSON),
        };
        ui.label(RichText::new(status).size(18.0).strong().color(colour));
        ui.add_space(6.0);
        let r = shown.last.as_ref();
        yaw_bar(ui, "agent", r.and_then(|r| r.agent_dps), AGENT);
        yaw_bar(
            ui,
            "you",
            r.and_then(|r| r.pilot_dps).or(state.stick_dps),
            PERSON,
        );
        ui.add_space(6.0);
        let takeovers = shown
            .path
            .windows(2)
            .filter(|w| w[0].1 == Control::Agent && w[1].1 == Control::Pilot)
            .count();
        egui::Grid::new("numbers").num_columns(2).show(ui, |ui| {
            let row = |ui: &mut egui::Ui, k: &str, v: String| {
                ui.label(k);
                ui.label(RichText::new(v).monospace());
                ui.end_row();
            };
            if let Some(r) = r {
                row(ui, "time", format!("{:.1} s", r.t_s));
                row(ui, "distance", format!("{:.1} m", r.distance_m));
                row(
                    ui,
                    "along the river",
                    format!("{:.0} / {:.0} m", r.progress_m, info.length_m),
                );
                row(
                    ui,
                    "clearance",
                    match r.clearance_m.is_finite() {
                        true => format!("{:.2} m", r.clearance_m),
                        false => "–".into(),
                    },
                );
            }
            row(ui, "failures", shown.failures.len().to_string());
            row(ui, "takeovers", takeovers.to_string());
            row(ui, "speed", format!("×{}", state.speed));
        });
        ui.add_space(6.0);
        if let Some(topdown) = &shown.topdown {
            let width = ui.available_width();
            minimap::draw(
                ui,
                width,
                &Track {
                    texture: topdown,
                    bounds: info.bounds,
                    path: &shown.path,
                    failures: &shown.failures,
                    heading_deg: r.map_or(0.0, |r| r.heading_deg),
                    recorded: None,
                },
            );
        }
        ui.add_space(6.0);
        let pad = match self.stick.has_gamepad() {
            true => "gamepad stick or ",
            false => "",
        };
        ui.label(RichText::new(format!(
            "Steer: {pad}Left/Right or A/D (hold to take over, let go to hand back)\nSpace pause · N step · R restart · 1/2/3 speed ×0.5/×1/×2 · O attention · Esc quit"
        )).small());
    }

    fn camera(&self, ui: &mut egui::Ui) {
        let Some(tex) = &self.shown.camera else {
            ui.centered_and_justified(|ui| {
                ui.label("The camera view appears with the first step.")
            });
            return;
        };
        let avail = ui.available_size();
        let scale = (avail.x / 320.0).min(avail.y / 240.0).max(0.1);
        let size = Vec2::new(320.0 * scale, 240.0 * scale);
        let (rect, _) = ui.allocate_exact_size(avail, egui::Sense::hover());
        let rect = Rect::from_center_size(rect.center(), size);
        let uv = Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0));
        let painter = ui.painter_at(rect);
        painter.image(tex.id(), rect, uv, Color32::WHITE);
        if let Some(att) = &self.shown.attention {
            painter.image(att.id(), rect, uv, Color32::WHITE);
            painter.text(
                rect.left_top() + Vec2::splat(8.0),
                Align2::LEFT_TOP,
                "attention",
                FontId::proportional(14.0),
                Color32::WHITE,
            );
        }
    }

    /// After `close_after` steps: the picture, if one is wanted, then closing.
    fn close_when_done(&mut self, ctx: &egui::Context) {
        if self.shown.info.is_none() || self.close_after.is_none_or(|n| self.steps_seen < n) {
            return;
        }
        let Some(path) = self.screenshot.clone() else {
            self.controls.update(|s| s.closed = true);
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            return;
        };
        if !self.requested {
            ctx.send_viewport_cmd(egui::ViewportCommand::Screenshot(egui::UserData::default()));
            self.requested = true;
        }
        if let Some(result) = take_screenshot(ctx, &path) {
            if let (Err(e), Ok(mut slot)) = (result, self.shot_error.lock()) {
                *slot = Some(e);
            }
            self.controls.update(|s| s.closed = true);
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }
    }
}

impl eframe::App for PilotWindow {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        let now = Instant::now();
        let flying =
            self.shown.ended.is_none() && !self.controls.get().paused && self.shown.last.is_some();
        if let Some(last) = self.last_frame.replace(now)
            && flying
        {
            self.frame_ms.push((now - last).as_secs_f32() * 1e3);
        }
        self.receive(&ctx);
        self.input(&ctx);
        egui::Panel::right("hud")
            .exact_size(360.0)
            .show(ui, |ui| self.hud(ui));
        egui::CentralPanel::default().show(ui, |ui| self.camera(ui));
        self.close_when_done(&ctx);
        if let Ok(mut r) = self.report.lock() {
            r.frames += 1;
            r.frame_ms = Percentiles::of(&self.frame_ms);
            r.gamepad = self.stick.has_gamepad();
        }
        ctx.request_repaint_after(Duration::from_millis(16));
    }
}

/// A horizontal bar from the middle: left turns right of it, −45…45 deg/s.
fn yaw_bar(ui: &mut egui::Ui, label: &str, dps: Option<f32>, colour: Color32) {
    ui.horizontal(|ui| {
        ui.label(RichText::new(format!("{label:>5}")).monospace());
        let (rect, _) = ui.allocate_exact_size(
            Vec2::new(ui.available_width() - 70.0, 16.0),
            egui::Sense::hover(),
        );
        let p = ui.painter_at(rect);
        p.rect_filled(rect, 2.0, Color32::from_gray(40));
        let mid = rect.center().x;
        if let Some(v) = dps {
            // A left turn (positive) draws to the left.
            let x = mid - (v / 45.0).clamp(-1.0, 1.0) * rect.width() / 2.0;
            p.rect_filled(
                Rect::from_x_y_ranges(mid.min(x)..=mid.max(x), rect.y_range()),
                2.0,
                colour,
            );
        }
        p.line_segment(
            [Pos2::new(mid, rect.top()), Pos2::new(mid, rect.bottom())],
            Stroke::new(1.0, Color32::GRAY),
        );
        ui.label(RichText::new(dps.map_or("–".to_string(), |v| format!("{v:+.0}°/s"))).monospace());
    });
}

fn image(frame: &Frame) -> ColorImage {
    ColorImage::from_rgb([frame.width as usize, frame.height as usize], &frame.rgb)
}

/// An attention map as a translucent red overlay.
fn heat(h: &Heatmap) -> ColorImage {
    let rgba: Vec<u8> = h
        .values
        .iter()
        .flat_map(|&v| {
            let v = v.clamp(0.0, 1.0);
            [255, (255.0 * (1.0 - v)) as u8, 0, (170.0 * v) as u8]
        })
        .collect();
    ColorImage::from_rgba_unmultiplied([h.width as usize, h.height as usize], &rgba)
}
