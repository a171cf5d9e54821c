//! `rivernav._rivernav`: the engine as a Python extension module. `Sim` is one UAV over
//! one map: the Python policy steers it (the episode's person at the stick), the expert
//! pilot says what it would fly (the label), the camera renders what the UAV sees, and a
//! flight can be recorded as `rivernav fly --record` records it. The gymnasium classes in
//! `rivernav/__init__.py` wrap it.

use std::path::PathBuf;

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use rivernav::camera::{Camera, CameraParams, network_input};
use rivernav::dagger::{
    ChunkHeader, DataSample, SampleMeta, Timings, chunk_path, read_chunk, write_chunk,
};
use rivernav::episode::{Episode, EpisodeConfig, Event, FlightMeta, StepRecord};
use rivernav::flight::FlightParams;
use rivernav::observation::Frame;
use rivernav::pilot::{Control, Pilot as SimPilot, PilotProfile};
use rivernav::record::{FlightRecorder, RrdFile, flight_blueprint, log_map};
use rivernav::world::{Light, World, resolve};

/// The top-down map's longer side in recordings, pixels (as `fly --record`).
const TOPDOWN_PX: u32 = 2048;

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

fn runtime_error(e: impl std::fmt::Display) -> PyErr {
    PyRuntimeError::new_err(e.to_string())
}

/// A flight being recorded.
struct Recording {
    file: RrdFile,
    recorder: FlightRecorder,
}

/// One UAV over one map, stepped by Python.
#[pyclass(unsendable)]
struct Sim {
    map: String,
    /// Lives as long as the module: an episode borrows its world.
    world: &'static World,
    config: EpisodeConfig,
    camera: Camera,
    episode: Option<Episode<'static>>,
    expert: SimPilot,
    frame: Option<Frame>,
    label_dps: f32,
    record_to: Option<PathBuf>,
    recording: Option<Recording>,
    /// Samples kept for a data set (`keep`), written by `write_dataset`.
    kept: Vec<DataSample>,
}

#[pymethods]
impl Sim {
    /// A UAV over `map` (catalogue name or spec) at `height` m, in `light` (dark, normal,
    /// bright; none: the map's own); flights end after `max_steps` steps (none: three
    /// times the river's length at 2 m/s).
    #[new]
    #[pyo3(signature = (map, height=5.0, light=None, max_steps=None))]
    fn new(map: &str, height: f32, light: Option<&str>, max_steps: Option<u64>) -> PyResult<Self> {
        let mut spec = resolve(map).map_err(value_error)?;
        if let Some(l) = light {
            spec.light = match l {
                "dark" => Light::Dark,
                "normal" => Light::Normal,
                "bright" => Light::Bright,
                other => {
                    return Err(value_error(format!(
                        "light must be 'dark', 'normal' or 'bright' (or None), not '{other}'"
                    )));
                }
            };
        }
        let flight = FlightParams {
            height_m: height,
            ..FlightParams::default()
        };
        flight
            .validate()
            .map_err(|e| value_error(format!("height: {e}")))?;
        if max_steps == Some(0) {
            return Err(value_error("max_steps must be at least 1"));
        }
        let config = EpisodeConfig {
            flight,
            max_time_s: max_steps
                .map(|n| n as f32 * flight.control_dt_s - flight.control_dt_s / 2.0),
            ..EpisodeConfig::default()
        };
        let camera = Camera::new(CameraParams::default()).map_err(runtime_error)?;
        Ok(Self {
            map: map.to_string(),
            world: Box::leak(Box::new(World::generate(&spec))),
            config,
            camera,
            episode: None,
            expert: SimPilot::new(PilotProfile::expert(), 0),
            frame: None,
            label_dps: 0.0,
            record_to: None,
            recording: None,
            kept: Vec::new(),
        })
    }

    /// Starts a flight with `seed` (altitude noise and the expert's noise, as `rivernav fly
    /// --seed`), from the river's start; returns the info of its first observation.
    fn reset<'py>(&mut self, py: Python<'py>, seed: u64) -> PyResult<Bound<'py, PyDict>> {
        self.finish_recording()?;
        self.config.seed = seed;
        let (episode, expert) = start(self.world, &self.config, seed);
        self.episode = Some(episode);
        self.expert = expert;
        if let Some(path) = self.record_to.take() {
            self.start_recording(&path)?;
        }
        self.observe()?;
        self.info(py, None)
    }

    /// Flies one 0.1 s step with `yaw_rate_dps` (clamped to ±45); returns (reward: metres
    /// of progress along the river, terminated, truncated, info).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        yaw_rate_dps: f64,
    ) -> PyResult<(f64, bool, bool, Bound<'py, PyDict>)> {
        if !yaw_rate_dps.is_finite() {
            return Err(value_error(format!(
                "action: the yaw rate must be a finite number of deg/s in −45…45, not {yaw_rate_dps}"
            )));
        }
        let episode = self
            .episode
            .as_mut()
            .ok_or_else(|| runtime_error("call reset() before step()"))?;
        let (record, progress, terminated, truncated) = fly_step(episode, yaw_rate_dps)
            .ok_or_else(|| runtime_error("the flight has ended: call reset()"))?;
        let done = episode.is_done();
        if let Some(r) = self.recording.as_mut() {
            r.recorder
                .record(&record, self.frame.as_ref(), None)
                .map_err(runtime_error)?;
        }
        // The final observation too: gymnasium hands it back with the termination.
        self.observe()?;
        let info = self.info(py, Some(&record))?;
        if done {
            self.finish_recording()?;
        }
        Ok((progress, terminated, truncated, info))
    }

    /// The camera frame of the current observation: 320×240 RGB bytes, row-major.
    fn frame<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let f = self
            .frame
            .as_ref()
            .ok_or_else(|| runtime_error("call reset() first"))?;
        Ok(PyBytes::new(py, &f.rgb))
    }

    /// The network input of the current observation: 64×64 RGB bytes.
    fn network_input<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let f = self
            .frame
            .as_ref()
            .ok_or_else(|| runtime_error("call reset() first"))?;
        Ok(PyBytes::new(py, &network_input(f).rgb))
    }

    /// Records the next flight (from the next `reset`) into `path`, as `rivernav fly
    /// --record` does; the file is complete when that flight ends or `close()` is called.
    fn record(&mut self, path: PathBuf) {
        self.record_to = Some(path);
    }

    /// Whether `pilot`'s takeover rule judges `yaw_rate_dps` unsafe from the current state
    /// (held for its look-ahead, it touches something the pilot sees or leaves the water).
    fn would_take_over(&self, pilot: &mut Pilot, yaw_rate_dps: f64) -> PyResult<bool> {
        let episode = self
            .episode
            .as_ref()
            .ok_or_else(|| runtime_error("call reset() first"))?;
        Ok(pilot.pilot.judges_unsafe(
            self.world,
            episode.state(),
            yaw_rate_dps as f32,
            Control::Agent,
            &self.config.flight,
        ))
    }

    /// What `pilot` would fly from the current state, deg/s.
    fn pilot_command(&self, pilot: &mut Pilot) -> PyResult<f64> {
        let episode = self
            .episode
            .as_ref()
            .ok_or_else(|| runtime_error("call reset() first"))?;
        Ok(f64::from(pilot.pilot.command(
            self.world,
            episode.state(),
            &self.config.flight,
        )))
    }

    /// Keeps the current observation as a data-set sample labelled `label_dps`, as
    /// `rivernav dagger` keeps one: by `pilot`, flown by the pilot (`flown_by_pilot`) or the
    /// agent, whose command was `agent_dps`.
    #[pyo3(signature = (label_dps, pilot, flown_by_pilot=true, agent_dps=None, iteration=0))]
    fn keep(
        &mut self,
        label_dps: f64,
        pilot: &str,
        flown_by_pilot: bool,
        agent_dps: Option<f64>,
        iteration: u32,
    ) -> PyResult<()> {
        if !label_dps.is_finite() {
            return Err(value_error(format!(
                "label_dps: a finite yaw rate, not {label_dps}"
            )));
        }
        let episode = self
            .episode
            .as_ref()
            .ok_or_else(|| runtime_error("call reset() first"))?;
        let frame = self.frame.as_ref().expect("observed after reset");
        let state = episode.state();
        self.kept.push(DataSample {
            meta: SampleMeta {
                pilot: pilot.to_string(),
                map: self.map.clone(),
                iteration,
                step: episode.summary().steps,
                t_s: state.t_s,
                position: state.position.into(),
                heading_deg: state.heading_rad.to_degrees(),
                flown_by: if flown_by_pilot {
                    Control::Pilot
                } else {
                    Control::Agent
                },
                label_dps: label_dps as f32,
                agent_dps: agent_dps.map(|a| a as f32),
                // A Python flight ends at a failure (the environment terminates).
                respawned: false,
            },
            image: network_input(frame),
            features: Vec::new(),
        });
        Ok(())
    }

    /// Writes the samples kept since the last call as `rivernav dagger`'s data-set chunk for
    /// `iteration` under `folder` (`iter-K/MAP.rnds`, checksummed); returns its path.
    #[pyo3(signature = (folder, iteration=0, pilot="python", controller="python"))]
    fn write_dataset(
        &mut self,
        folder: PathBuf,
        iteration: u32,
        pilot: &str,
        controller: &str,
    ) -> PyResult<PathBuf> {
        let path = chunk_path(&folder, iteration, &self.map);
        let samples = std::mem::take(&mut self.kept);
        let header = ChunkHeader {
            format: 1,
            iteration,
            map: self.map.clone(),
            pilot: pilot.to_string(),
            controller: controller.to_string(),
            flights: Vec::new(),
            timings: Timings::default(),
            feature_len: 0,
            samples: samples.iter().map(|s| s.meta.clone()).collect(),
        };
        write_chunk(&path, &header, &samples).map_err(runtime_error)?;
        Ok(path)
    }

    /// Finishes a recording in progress.
    fn close(&mut self) -> PyResult<()> {
        self.finish_recording()
    }
}

/// Reads a data-set chunk with `rivernav dagger`'s reader: (its header as JSON, each
/// sample's label and who flew it).
#[pyfunction]
fn read_dataset(path: PathBuf) -> PyResult<(String, Vec<(f32, String)>)> {
    let chunk = read_chunk(&path).map_err(value_error)?;
    let header = serde_json::to_string(&chunk.header).map_err(runtime_error)?;
    Ok((
        header,
        chunk
            .samples
            .iter()
            .map(|s| {
                let who = match s.meta.flown_by {
                    Control::Pilot => "pilot",
                    Control::Agent => "agent",
                };
                (s.meta.label_dps, who.to_string())
            })
            .collect(),
    ))
}

impl Sim {
    /// Renders the current state and asks the expert for its label.
    fn observe(&mut self) -> PyResult<()> {
        let episode = self.episode.as_ref().expect("observed during a flight");
        let state = *episode.state();
        self.frame = Some(
            self.camera
                .render(self.world, &state)
                .map_err(runtime_error)?,
        );
        self.label_dps = self.expert.command(self.world, &state, &self.config.flight);
        Ok(())
    }

    fn info<'py>(
        &self,
        py: Python<'py>,
        record: Option<&StepRecord>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let episode = self.episode.as_ref().expect("info during a flight");
        info_dict(py, self.world, episode, self.label_dps, record)
    }

    fn start_recording(&mut self, path: &std::path::Path) -> PyResult<()> {
        let id = "python";
        let file = RrdFile::create(path, flight_blueprint(id, Default::default()))
            .map_err(runtime_error)?;
        let topdown = self
            .camera
            .topdown(self.world, TOPDOWN_PX)
            .map_err(runtime_error)?;
        log_map(&file.stream, self.world, Some(&topdown)).map_err(runtime_error)?;
        let mut meta = FlightMeta::new(&self.map, &self.world.spec, &self.config);
        meta.person = true;
        let recorder = FlightRecorder::new(&file.stream, id, &meta, self.camera.params().hfov_deg)
            .map_err(runtime_error)?;
        self.recording = Some(Recording { file, recorder });
        Ok(())
    }

    fn finish_recording(&mut self) -> PyResult<()> {
        if let (Some(r), Some(episode)) = (self.recording.take(), self.episode.as_ref()) {
            r.recorder
                .finish(episode.summary())
                .map_err(runtime_error)?;
            r.file.finish().map_err(runtime_error)?;
        }
        Ok(())
    }
}

/// `n` UAVs over one map, stepped together; their cameras render in batches (one GPU
/// submission for up to 32 views).
#[pyclass(unsendable)]
struct VecSim {
    world: &'static World,
    config: EpisodeConfig,
    camera: Camera,
    n: usize,
    episodes: Vec<Episode<'static>>,
    experts: Vec<SimPilot>,
    frames: Vec<Frame>,
    labels: Vec<f32>,
}

#[pymethods]
impl VecSim {
    /// `n` UAVs over `map`, as `Sim` takes it.
    #[new]
    #[pyo3(signature = (n, map, height=5.0, light=None, max_steps=None))]
    fn new(
        n: usize,
        map: &str,
        height: f32,
        light: Option<&str>,
        max_steps: Option<u64>,
    ) -> PyResult<Self> {
        if n == 0 {
            return Err(value_error("n: at least one environment"));
        }
        let one = Sim::new(map, height, light, max_steps)?;
        Ok(Self {
            world: one.world,
            config: one.config,
            camera: one.camera,
            n,
            episodes: Vec::with_capacity(n),
            experts: Vec::with_capacity(n),
            frames: Vec::new(),
            labels: vec![0.0; n],
        })
    }

    /// Starts every flight, flight `i` with `seeds[i]`; returns their infos.
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seeds: Vec<u64>,
    ) -> PyResult<Vec<Bound<'py, PyDict>>> {
        if seeds.len() != self.n {
            return Err(value_error(format!(
                "seeds: one per environment ({}), not {}",
                self.n,
                seeds.len()
            )));
        }
        self.episodes.clear();
        self.experts.clear();
        for &seed in &seeds {
            let (episode, expert) = start(self.world, &self.config, seed);
            self.episodes.push(episode);
            self.experts.push(expert);
        }
        self.observe()?;
        (0..self.n).map(|i| self.info(py, i, None)).collect()
    }

    /// Flies one step of each flight with `actions[i]`; a flight whose `reset[i]` is set
    /// starts again with `seeds[i]` instead (reward 0). Returns rewards, terminated,
    /// truncated and infos.
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: Vec<f64>,
        reset: Vec<bool>,
        seeds: Vec<u64>,
    ) -> PyResult<(Vec<f64>, Vec<bool>, Vec<bool>, Vec<Bound<'py, PyDict>>)> {
        let n = self.n;
        if self.episodes.len() != n {
            return Err(runtime_error("call reset() before step()"));
        }
        if actions.len() != n || reset.len() != n || seeds.len() != n {
            return Err(value_error(format!(
                "actions: one yaw rate per environment ({n}), not {}",
                actions.len()
            )));
        }
        if let Some(a) = actions.iter().find(|a| !a.is_finite()) {
            return Err(value_error(format!(
                "actions: every yaw rate must be a finite number of deg/s in −45…45, not {a}"
            )));
        }
        let (mut rewards, mut terms, mut truncs) = (vec![0.0; n], vec![false; n], vec![false; n]);
        let mut records = Vec::with_capacity(n);
        for i in 0..n {
            if reset[i] {
                let (episode, expert) = start(self.world, &self.config, seeds[i]);
                self.episodes[i] = episode;
                self.experts[i] = expert;
                records.push(None);
                continue;
            }
            let (record, reward, terminated, truncated) =
                fly_step(&mut self.episodes[i], actions[i])
                    .ok_or_else(|| runtime_error(format!("environment {i} has ended: reset it")))?;
            (rewards[i], terms[i], truncs[i]) = (reward, terminated, truncated);
            records.push(Some(record));
        }
        self.observe()?;
        let infos = (0..n)
            .map(|i| self.info(py, i, records[i].as_ref()))
            .collect::<PyResult<_>>()?;
        Ok((rewards, terms, truncs, infos))
    }

    /// Every flight's camera frame, one after another: n × 240 × 320 × 3 RGB bytes.
    fn frames<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        let rgb: Vec<u8> = self
            .frames
            .iter()
            .flat_map(|f| f.rgb.iter().copied())
            .collect();
        PyBytes::new(py, &rgb)
    }

    /// Every flight's network input: n × 64 × 64 × 3 RGB bytes.
    fn network_inputs<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        let rgb: Vec<u8> = self
            .frames
            .iter()
            .flat_map(|f| network_input(f).rgb)
            .collect();
        PyBytes::new(py, &rgb)
    }
}

impl VecSim {
    /// Renders every flight's state in batches and asks each expert for its label.
    fn observe(&mut self) -> PyResult<()> {
        let states: Vec<_> = self.episodes.iter().map(|e| *e.state()).collect();
        self.frames = self
            .camera
            .render_batch(self.world, &states)
            .map_err(runtime_error)?;
        for ((label, expert), state) in self.labels.iter_mut().zip(&mut self.experts).zip(&states) {
            *label = expert.command(self.world, state, &self.config.flight);
        }
        Ok(())
    }

    fn info<'py>(
        &self,
        py: Python<'py>,
        i: usize,
        record: Option<&StepRecord>,
    ) -> PyResult<Bound<'py, PyDict>> {
        info_dict(py, self.world, &self.episodes[i], self.labels[i], record)
    }
}

/// A flight over `world` from the river's start with `seed`, steered from Python, and the
/// expert that labels it, seeded as `rivernav fly --seed` seeds its pilot.
fn start(world: &'static World, config: &EpisodeConfig, seed: u64) -> (Episode<'static>, SimPilot) {
    let config = EpisodeConfig {
        seed,
        ..config.clone()
    };
    (
        Episode::new(world, config).with_person(),
        SimPilot::new(PilotProfile::expert(), seed),
    )
}

/// One step steered with `yaw_rate_dps`: its record, the reward (metres of progress along
/// the river), terminated (a failure or the river's end) and truncated (the time limit);
/// none once the flight has ended.
fn fly_step(episode: &mut Episode<'_>, yaw_rate_dps: f64) -> Option<(StepRecord, f64, bool, bool)> {
    let before = episode.summary().progress_m;
    let record = episode.step_with(0.0, Some(yaw_rate_dps as f32))?;
    let reward = f64::from(episode.summary().progress_m - before);
    let failed = record.events.iter().any(|e| matches!(e, Event::Failure(_)));
    let terminated = failed || record.events.contains(&Event::Finished);
    let truncated = record.events.contains(&Event::TimeLimit) && !failed;
    Some((record, reward, terminated, truncated))
}

/// What a step's `info` holds: the expert's label for the observation, distance, progress,
/// steps, the failure's cause, the clearance and the position.
fn info_dict<'py>(
    py: Python<'py>,
    world: &World,
    episode: &Episode<'_>,
    label_dps: f32,
    record: Option<&StepRecord>,
) -> PyResult<Bound<'py, PyDict>> {
    let s = episode.summary();
    let d = PyDict::new(py);
    d.set_item("expert_dps", label_dps)?;
    d.set_item("distance_m", s.distance_m)?;
    d.set_item("progress_m", s.progress_m)?;
    d.set_item("steps", s.steps)?;
    let failure = record.and_then(|r| {
        r.events.iter().find_map(|e| match e {
            Event::Failure(f) => Some(f.cause.name()),
            _ => None,
        })
    });
    d.set_item("failure", failure)?;
    let position = episode.state().position;
    d.set_item(
        "clearance_m",
        world
            .clearance(&position, rivernav::episode::CLEARANCE_REACH_M)
            .distance_m,
    )?;
    d.set_item("position", (position.x, position.y, position.z))?;
    Ok(d)
}

/// A simulated pilot: `expert`, `beginner` or a Table 2 pilot 1–15.
#[pyclass(unsendable)]
struct Pilot {
    profile: PilotProfile,
    pilot: SimPilot,
}

#[pymethods]
impl Pilot {
    #[new]
    #[pyo3(signature = (name, seed=0))]
    fn new(name: &Bound<'_, PyAny>, seed: u64) -> PyResult<Self> {
        let name: String = match name.extract::<u32>() {
            Ok(n) => n.to_string(),
            Err(_) => name.extract::<String>().map_err(|_| {
                pyo3::exceptions::PyTypeError::new_err(
                    "name: a pilot is 'expert', 'beginner' or a Table 2 number 1–15",
                )
            })?,
        };
        let profile = PilotProfile::named(&name).map_err(value_error)?;
        Ok(Self {
            pilot: SimPilot::new(profile.clone(), seed),
            profile,
        })
    }

    /// The pilot's name.
    #[getter]
    fn name(&self) -> String {
        self.profile.name.clone()
    }
}

/// The extension module.
#[pymodule]
fn _rivernav(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Sim>()?;
    m.add_class::<Pilot>()?;
    m.add_class::<VecSim>()?;
    m.add_function(wrap_pyfunction!(read_dataset, m)?)?;
    m.add("VERSION", rivernav::VERSION)?;
    Ok(())
}
