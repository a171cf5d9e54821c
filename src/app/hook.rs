//! The flight's side of the app: a `LivePort` to the window, and for each flight a
//! `LiveHook` that paces it at 10 Hz (× the chosen speed), gives it the person's stick, and
//! sends each step to the window.

use std::sync::Arc;
use std::sync::mpsc::Sender;
use std::time::{Duration, Instant};

use super::controls::Controls;
use super::stats::Percentiles;
use crate::episode::StepRecord;
use crate::nets::Heatmap;
use crate::observation::Frame;
use crate::runner::{HookError, StepHook, StepView};

/// How long before a step is due the flight stops sleeping and waits on the CPU.
const SPIN: Duration = Duration::from_millis(2);

/// What the window shows of a flight before its first step.
#[derive(Debug, Clone)]
pub struct FlightInfo {
    /// Its title (map, controller, iteration).
    pub title: String,
    /// The map from above, north up, covering `bounds`.
    pub topdown: Frame,
    /// The world's extent, m: (west, south), (east, north).
    pub bounds: ([f32; 2], [f32; 2]),
    /// The river's length, m.
    pub length_m: f32,
    /// The agent's name, when one flies.
    pub agent: Option<String>,
    /// Wait for the person to start it (Space).
    pub start_paused: bool,
    /// A recorded flight to re-fly from (its path, world x and y per step, and the
    /// control period): the window offers a time and a button.
    pub recorded: Option<(Vec<[f32; 2]>, f32)>,
}

/// One step, as the window shows it.
#[derive(Debug, Clone)]
pub struct LiveStep {
    /// What the step emitted.
    pub record: StepRecord,
    /// What the camera saw.
    pub frame: Option<Frame>,
    /// Where the agent looked (when the overlay is on and the agent explains itself).
    pub attention: Option<Heatmap>,
}

/// From the flight to the window.
#[derive(Debug, Clone)]
pub enum Update {
    /// A flight begins.
    Flight(Box<FlightInfo>),
    /// A step was flown.
    Step(Box<LiveStep>),
    /// The flight ended, and why.
    Ended(String),
}

/// Why a live flight stopped before its end (a `RunError::Hook`'s source).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum Stop {
    /// The person closed the window.
    #[error("the window was closed mid-flight")]
    Closed,
    /// The person asked to fly it again from its start.
    #[error("restarted from the app")]
    Restart,
}

/// The flight's end of the link to the window.
#[derive(Clone)]
pub struct LivePort {
    controls: Arc<Controls>,
    tx: Sender<Update>,
    wake: Arc<dyn Fn() + Send + Sync>,
}

impl LivePort {
    /// A port sending to `tx`, reading `controls`; `wake` asks the window to redraw.
    pub fn new(
        controls: Arc<Controls>,
        tx: Sender<Update>,
        wake: Arc<dyn Fn() + Send + Sync>,
    ) -> Self {
        Self { controls, tx, wake }
    }

    /// The person's controls.
    pub fn controls(&self) -> &Arc<Controls> {
        &self.controls
    }

    fn send(&self, update: Update) -> Result<(), Stop> {
        self.tx.send(update).map_err(|_| Stop::Closed)?;
        (self.wake)();
        Ok(())
    }

    /// Shows `info` and gives the hook that flies the flight live.
    pub fn flight(&self, info: FlightInfo, control_dt_s: f32) -> Result<LiveHook, Stop> {
        if self.controls.get().closed {
            return Err(Stop::Closed);
        }
        let paused = info.start_paused;
        self.controls.update(|s| {
            s.restart = false;
            s.paused = paused;
            s.stick_dps = None;
        });
        self.send(Update::Flight(Box::new(info)))?;
        Ok(LiveHook {
            port: self.clone(),
            period_s: control_dt_s,
            deadline: None,
            lateness_ms: Vec::new(),
            live_from: 0,
        })
    }

    /// Shows `info` (which holds a recorded flight) and waits until the person picks a
    /// time to re-fly it from (its button), s.
    pub fn pick_time(&self, info: FlightInfo) -> Result<f32, Stop> {
        self.controls.update(|s| s.refly_at_s = None);
        self.send(Update::Flight(Box::new(info)))?;
        loop {
            let s = self.controls.wait(Duration::from_millis(100));
            if s.closed {
                return Err(Stop::Closed);
            }
            if let Some(t) = s.refly_at_s {
                return Ok(t);
            }
        }
    }

    /// Tells the window that the flight ended and why.
    pub fn ended(&self, why: &str) {
        let _ = self.send(Update::Ended(why.to_string()));
    }

    /// After a flight: waits until the person asks for it again (`Restart`) or closes the
    /// window (`Closed`).
    pub fn wait_for_restart(&self) -> Stop {
        loop {
            let s = self.controls.wait(Duration::from_millis(100));
            if s.closed {
                return Stop::Closed;
            }
            if s.restart {
                return Stop::Restart;
            }
        }
    }
}

/// Flies one flight live: a `StepHook` that the flight runner calls at every step.
pub struct LiveHook {
    port: LivePort,
    period_s: f32,
    /// When the next step is due (none: at once, after a pause).
    deadline: Option<Instant>,
    lateness_ms: Vec<f32>,
    /// The first step flown live: the steps before it are re-simulated at full speed.
    live_from: u64,
}

impl LiveHook {
    /// Flies live from step `step` on; the steps before it run at once, unshown (a
    /// re-flight's re-simulation).
    pub fn from_step(mut self, step: u64) -> Self {
        self.live_from = step;
        self
    }

    /// How late the steps started against the 10 Hz schedule (pauses excluded).
    pub fn lateness(&self) -> Option<Percentiles> {
        Percentiles::of(&self.lateness_ms)
    }

    /// Waits until the next step is due; stops when the window closes or restarts.
    fn pace(&mut self) -> Result<(), Stop> {
        loop {
            let s = self.port.controls.get();
            if s.closed {
                return Err(Stop::Closed);
            }
            if s.restart {
                return Err(Stop::Restart);
            }
            if s.paused {
                self.deadline = None;
                if s.step_once > 0 {
                    self.port
                        .controls
                        .update(|s| s.step_once = s.step_once.saturating_sub(1));
                    return Ok(());
                }
                self.port.controls.wait(Duration::from_millis(100));
                continue;
            }
            let period = Duration::from_secs_f32(self.period_s / s.speed);
            let now = Instant::now();
            let Some(due) = self.deadline else {
                self.deadline = Some(now + period);
                continue;
            };
            if now >= due {
                self.lateness_ms.push((now - due).as_secs_f32() * 1e3);
                // A step that ran long does not make the next ones hurry.
                self.deadline = Some((due + period).max(now));
                return Ok(());
            }
            match (due - now).checked_sub(SPIN) {
                // Sleep until shortly before the step is due (a change of the controls
                // wakes it early)...
                Some(sleep) if !sleep.is_zero() => {
                    self.port.controls.wait(sleep);
                }
                // ...then stay on the CPU for the rest: a thread woken at the due time
                // waits for a core behind the window's rasterizer threads.
                _ => std::hint::spin_loop(),
            }
        }
    }
}

impl StepHook for LiveHook {
    fn stick_dps(&mut self, step: u64) -> Option<f32> {
        match step < self.live_from {
            true => None,
            false => self.port.controls.get().stick_dps,
        }
    }

    fn after_step(&mut self, step: &StepView<'_>) -> Result<(), HookError> {
        if step.record.step < self.live_from {
            return Ok(());
        }
        let attention = match self.port.controls.get().overlay {
            true => step
                .agent
                .and_then(|a| a.explain())
                .and_then(|e| e.attention),
            false => None,
        };
        self.port.send(Update::Step(Box::new(LiveStep {
            record: step.record.clone(),
            frame: step.frame.cloned(),
            attention,
        })))?;
        self.pace()?;
        Ok(())
    }
}
