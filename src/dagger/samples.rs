//! Keeping a flight's steps as training samples: the 64×64 network input, the pilot's
//! label and, for the ridge controller, the frame's hand-made features (from the agent
//! when it computed them, else extracted here in flight order, since the optical flow
//! needs the previous frame).

use std::time::Instant;

use super::dataset::{DataSample, SampleMeta};
use crate::camera::network_input;
use crate::episode::{Event, StepRecord};
use crate::features::FeatureExtractor;
use crate::pilot::Control;
use crate::runner::{HookError, StepHook, StepView};

/// Which steps become samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Keep {
    /// Every step the pilot labelled (its own flights; classic DAgger).
    Labelled,
    /// Only the steps the pilot flew (intervention-based DAgger: the takeovers).
    PilotFlown,
}

/// A step hook that keeps samples.
pub struct SampleKeeper {
    pilot: String,
    map: String,
    iteration: u32,
    keep: Keep,
    /// Features wanted; extracted here unless the agent gives them.
    features: Option<Option<FeatureExtractor>>,
    /// The samples kept so far.
    pub samples: Vec<DataSample>,
    /// Time spent extracting features here, s.
    pub features_s: f64,
}

impl SampleKeeper {
    /// Keeps `keep` steps of `pilot`'s labels on `map` in `iteration`, with features when
    /// `features` (taken from the agent when `agent_has_features`, else extracted).
    pub fn new(
        pilot: &str,
        map: &str,
        iteration: u32,
        keep: Keep,
        features: bool,
        agent_has_features: bool,
    ) -> Self {
        Self {
            pilot: pilot.to_string(),
            map: map.to_string(),
            iteration,
            keep,
            features: features.then(|| (!agent_has_features).then(FeatureExtractor::default)),
            samples: Vec::new(),
            features_s: 0.0,
        }
    }

    fn keeps(&self, r: &StepRecord) -> bool {
        match self.keep {
            Keep::Labelled => true,
            Keep::PilotFlown => r.control == Control::Pilot,
        }
    }
}

impl StepHook for SampleKeeper {
    fn after_step(&mut self, s: &StepView<'_>) -> Result<(), HookError> {
        let r = s.record;
        let frame = s
            .frame
            .ok_or("samples need a camera: the flight has none")?;
        let t = Instant::now();
        let features = match self.features.as_mut() {
            None => Vec::new(),
            Some(Some(x)) => x.extract(frame).to_vec(),
            Some(None) => s
                .agent
                .and_then(|a| a.features())
                .map(<[f32]>::to_vec)
                .unwrap_or_default(),
        };
        // After a respawn the next frame's flow starts afresh, as the agent's does.
        if r.events.contains(&Event::Respawn)
            && let Some(Some(x)) = self.features.as_mut()
        {
            x.reset();
        }
        self.features_s += t.elapsed().as_secs_f64();
        if self.keeps(r)
            && let Some(label) = r.pilot_dps
        {
            self.samples.push(DataSample {
                meta: SampleMeta {
                    pilot: self.pilot.clone(),
                    map: self.map.clone(),
                    iteration: self.iteration,
                    step: r.step,
                    t_s: r.t_s,
                    position: r.position,
                    heading_deg: r.heading_deg,
                    flown_by: r.control,
                    label_dps: label,
                    agent_dps: r.agent_dps,
                    respawned: r.events.contains(&Event::Respawn),
                },
                image: network_input(frame),
                features,
            });
        }
        Ok(())
    }
}

/// How unsteady a pilot's labels are: the mean absolute change of its command between
/// consecutive steps of one flight, deg/s per step (none without two consecutive samples).
/// A smoother demonstration has a lower value.
pub fn label_roughness(samples: &[DataSample]) -> Option<f32> {
    let (sum, n) = samples
        .windows(2)
        .filter(|w| w[1].meta.step == w[0].meta.step + 1 && w[1].meta.map == w[0].meta.map)
        .fold((0.0f64, 0usize), |(s, n), w| {
            (
                s + f64::from((w[1].meta.label_dps - w[0].meta.label_dps).abs()),
                n + 1,
            )
        });
    (n > 0).then(|| (sum / n as f64) as f32)
}
