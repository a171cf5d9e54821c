//! From what the person does to a stick command: the arrow keys or A/D (held: steer,
//! released: hands off), or a gamepad's left stick.

use rerun::external::egui::{InputState, Key};

/// The yaw-rate limit, deg/s (the paper's ±45).
const MAX_DPS: f32 = 45.0;
/// How fast a held key turns the command up, deg/s per second (full rate in 0.3 s), so
/// that a tap steers gently and a hold steers hard.
const RAMP_DPS_PER_S: f32 = 150.0;
/// Stick deflections below this are hands off.
const DEADZONE: f32 = 0.15;

/// The keyboard's and the gamepad's state.
pub struct Stick {
    held_dps: f32,
    gamepads: Option<gilrs::Gilrs>,
}

impl Stick {
    /// Looks for gamepads; without one, says once that the keyboard steers.
    pub fn new() -> Self {
        let gamepads = gilrs::Gilrs::new().ok();
        if !gamepads
            .as_ref()
            .is_some_and(|g| g.gamepads().any(|(_, p)| p.is_connected()))
        {
            eprintln!("no gamepad found: steer with the arrow keys or A/D");
        }
        Self {
            held_dps: 0.0,
            gamepads,
        }
    }

    /// Whether a gamepad is connected.
    pub fn has_gamepad(&self) -> bool {
        self.gamepads
            .as_ref()
            .is_some_and(|g| g.gamepads().any(|(_, p)| p.is_connected()))
    }

    /// What the person steers now, deg/s (none: hands off).
    pub fn read(&mut self, input: &InputState) -> Option<f32> {
        if let Some(x) = self.gamepad_x()
            && x.abs() > DEADZONE
        {
            self.held_dps = 0.0;
            // Stick left (negative x) turns left: a positive, counter-clockwise yaw rate.
            return Some(-x * MAX_DPS);
        }
        let left = input.key_down(Key::ArrowLeft) || input.key_down(Key::A);
        let right = input.key_down(Key::ArrowRight) || input.key_down(Key::D);
        keys_command(left, right, &mut self.held_dps, input.stable_dt.min(0.1))
    }

    fn gamepad_x(&mut self) -> Option<f32> {
        let g = self.gamepads.as_mut()?;
        while g.next_event().is_some() {}
        let (_, pad) = g.gamepads().find(|(_, p)| p.is_connected())?;
        Some(pad.value(gilrs::Axis::LeftStickX))
    }
}

/// The command while `left` and/or `right` are held, ramped from `held_dps` over `dt_s`
/// (none when neither is; both held: straight on, still in control).
pub fn keys_command(left: bool, right: bool, held_dps: &mut f32, dt_s: f32) -> Option<f32> {
    if !left && !right {
        *held_dps = 0.0;
        return None;
    }
    let target = MAX_DPS * (f32::from(u8::from(left)) - f32::from(u8::from(right)));
    let step = RAMP_DPS_PER_S * dt_s;
    *held_dps += (target - *held_dps).clamp(-step, step);
    Some(*held_dps)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rerun::external::egui::{self, Event, Modifiers, RawInput};

    fn key(k: Key, pressed: bool) -> Event {
        Event::Key {
            key: k,
            physical_key: None,
            pressed,
            repeat: false,
            modifiers: Modifiers::NONE,
        }
    }

    #[test]
    fn a_held_key_steers_and_ramps_and_letting_go_hands_back() {
        let ctx = egui::Context::default();
        let mut held = 0.0;
        let mut read = |events: Vec<Event>| {
            let raw = RawInput {
                events,
                ..Default::default()
            };
            let mut out = None;
            let mut output = ctx.run_ui(raw, |ui| {
                ui.input(|i| {
                    let left = i.key_down(Key::ArrowLeft) || i.key_down(Key::A);
                    let right = i.key_down(Key::ArrowRight) || i.key_down(Key::D);
                    out = keys_command(left, right, &mut held, 0.1);
                });
            });
            // No renderer here to take the font atlas.
            output.textures_delta.clear();
            out
        };
        assert_eq!(read(vec![]), None, "hands off");
        assert_eq!(read(vec![key(Key::ArrowLeft, true)]), Some(15.0));
        assert_eq!(read(vec![]), Some(30.0), "still held: ramps up");
        assert_eq!(read(vec![]), Some(45.0));
        assert_eq!(read(vec![]), Some(45.0), "at the limit");
        assert_eq!(read(vec![key(Key::ArrowLeft, false)]), None, "let go");
        assert_eq!(read(vec![key(Key::D, true)]), Some(-15.0), "D turns right");
    }
}
