//! `Scenario`: one world and flight configuration, flown by any number of controllers
//! from the same start (`rivernav fly`, `compare`, `demo`, `baseline`, `bench record`).

use std::cell::{RefCell, RefMut};

use rerun::RecordingStream;

use super::flight_run::{FlightRun, Flown, RunError};
use super::hook::StepHook;
use super::recording::{RecordInto, TOPDOWN_PX};
use crate::camera::{Camera, CameraError, CameraParams};
use crate::episode::EpisodeConfig;
use crate::pilot::{Pilot, PilotProfile};
use crate::policy::ControllerSpec;
use crate::record::{RecordError, log_map};
use crate::world::World;

/// A validated world and configuration, ready to fly.
pub struct Scenario {
    /// The map as the user named it.
    pub map: String,
    /// The world.
    pub world: World,
    /// Episode configuration.
    pub config: EpisodeConfig,
    /// The pilot: it flies alone, or watches the controller.
    pub pilot: Option<PilotProfile>,
    camera: RefCell<Option<Camera>>,
}

impl Scenario {
    /// The world `world` (named `map`), flown under `config`, watched by `pilot`.
    pub fn new(
        map: &str,
        world: World,
        config: EpisodeConfig,
        pilot: Option<PilotProfile>,
    ) -> Self {
        Self {
            map: map.to_string(),
            world,
            config,
            pilot,
            camera: RefCell::new(None),
        }
    }

    /// The camera, created on first use (a clear error names a missing driver).
    pub fn camera(&self) -> Result<RefMut<'_, Camera>, CameraError> {
        let mut slot = self.camera.borrow_mut();
        if slot.is_none() {
            *slot = Some(Camera::new(CameraParams::default())?);
        }
        Ok(RefMut::map(slot, |c| c.as_mut().expect("created above")))
    }

    /// Logs the map, with its rendered top-down view, into a recording.
    pub fn log_map(&self, stream: &RecordingStream) -> Result<(), RunError> {
        let topdown = self.camera()?.topdown(&self.world, TOPDOWN_PX)?;
        log_map(stream, &self.world, Some(&topdown)).map_err(RecordError::from)?;
        Ok(())
    }

    /// The flight id of `controller` (the pilot's name when it flies alone; the expert if
    /// no pilot was named).
    pub fn flight_id(&self, controller: Option<&ControllerSpec>) -> String {
        controller
            .map(ControllerSpec::id)
            .or_else(|| self.pilot.as_ref().map(|p| p.name.clone()))
            .unwrap_or_else(|| "expert".into())
    }

    /// Flies once: `controller` (watched by the pilot, if any) or the pilot alone (the expert if none was named), recorded into
    /// `stream` when given. The camera renders when the controller sees or the flight is
    /// recorded.
    pub fn fly(
        &self,
        controller: Option<&ControllerSpec>,
        stream: Option<&RecordingStream>,
        hooks: Vec<&mut dyn StepHook>,
    ) -> Result<Flown, RunError> {
        let pilot = match (&self.pilot, controller) {
            (None, None) => Some(PilotProfile::expert()),
            (p, _) => p.clone(),
        };
        let needs_camera = stream.is_some() || controller.is_some_and(|c| c.kind.needs_camera());
        let mut camera = needs_camera.then(|| self.camera()).transpose()?;
        let mut run = FlightRun::new(&self.world, &self.map, self.config.clone());
        if let Some(spec) = controller {
            run = run.loaded(spec.load().map_err(Box::new)?);
        }
        if let Some(p) = pilot {
            run = run.pilot(Pilot::new(p, self.config.seed));
        }
        if let Some(cam) = camera.as_mut() {
            let hfov_deg = cam.params().hfov_deg;
            run = run.sensor(&mut **cam);
            if let Some(stream) = stream {
                run = run.record(RecordInto::Stream {
                    stream,
                    id: self.flight_id(controller),
                    hfov_deg,
                });
            }
        }
        for hook in hooks {
            run = run.hook(hook);
        }
        run.run()
    }
}
