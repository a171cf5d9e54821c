//! What the person does, shared between the window (which writes it) and the flight
//! (which reads it at every step).

use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::Duration;

/// The speeds the app offers, × real time.
pub const SPEEDS: [f32; 3] = [0.5, 1.0, 2.0];

/// The person's inputs and the app's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State {
    /// What the person steers, deg/s (none: hands off, the agent flies).
    pub stick_dps: Option<f32>,
    /// The flight waits.
    pub paused: bool,
    /// Steps to fly while paused (the step key).
    pub step_once: u32,
    /// × real time.
    pub speed: f32,
    /// Show the agent's attention over the camera.
    pub overlay: bool,
    /// Fly the flight again from its start.
    pub restart: bool,
    /// The window was closed.
    pub closed: bool,
    /// Re-fly the loaded recording from this time, s (its button).
    pub refly_at_s: Option<f32>,
}

/// `State` behind a lock, with a signal for the flight waiting on it.
#[derive(Debug)]
pub struct Controls {
    state: Mutex<State>,
    changed: Condvar,
}

impl Controls {
    /// Hands off, at real time; paused when `paused`.
    pub fn new(paused: bool) -> Arc<Self> {
        Arc::new(Self {
            state: Mutex::new(State {
                stick_dps: None,
                paused,
                step_once: 0,
                speed: 1.0,
                overlay: false,
                restart: false,
                closed: false,
                refly_at_s: None,
            }),
            changed: Condvar::new(),
        })
    }

    fn lock(&self) -> MutexGuard<'_, State> {
        // A panic elsewhere never leaves the plain data half-written.
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The state now.
    pub fn get(&self) -> State {
        *self.lock()
    }

    /// Changes the state and wakes the flight.
    pub fn update(&self, change: impl FnOnce(&mut State)) {
        change(&mut self.lock());
        self.changed.notify_all();
    }

    /// Waits until the state changes or `timeout` passes; gives the state then.
    pub fn wait(&self, timeout: Duration) -> State {
        let guard = self.lock();
        let (guard, _) = self
            .changed
            .wait_timeout(guard, timeout)
            .unwrap_or_else(|e| e.into_inner());
        *guard
    }
}
