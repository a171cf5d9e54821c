//! A DAgger run's data set as a LeRobot v3.0 data set (`rivernav export-lerobot RUN --out
//! DIR`), so that LeRobot trains on it and Rerun's LeRobot importer opens it.
//!
//! An episode is one contiguous stretch of steps of one flight, up to a respawn: a whole
//! demonstration in iteration 0, one takeover segment in intervention mode, a whole flight
//! in classic mode. Its frames are the 64×64 network
//! inputs (as PNG inside the Parquet files, LeRobot's `image` dtype), the state (position
//! and heading), the action (the pilot's yaw rate: the label), the agent's command, who
//! flew, and the iteration. One task per map. The format is described in `docs/dataset.md`.
//!
//! The folder is built beside `DIR` as `DIR.partial` and renamed into place when complete,
//! so a killed export leaves no half data set under `DIR`.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow::array::{
    Array, ArrayRef, BinaryArray, BooleanArray, FixedSizeListArray, Float32Array, Int64Array,
    ListArray, RecordBatch, StringArray, StructArray,
};
use arrow::buffer::OffsetBuffer;
use arrow::datatypes::{DataType, Field, Fields, Schema};
use parquet::arrow::ArrowWriter;
use parquet::basic::Compression;
use parquet::file::properties::WriterProperties;
use serde_json::{Value, json};

use super::dataset::{CHUNK_EXT, DataSample, encode_png, read_chunk};
use super::run::dataset_dir;
use crate::files::{FileError, partial_path, write_atomically};
use crate::pilot::Control;

/// The LeRobot format version written.
pub const LEROBOT_VERSION: &str = "v3.0";
/// Frames per second: the paper's control rate.
const FPS: u32 = 10;
/// Files per chunk folder, LeRobot's default.
const CHUNKS_SIZE: usize = 1000;
/// A data file is closed after the episode that takes it past this size (LeRobot's default).
const DATA_FILE_MB: usize = 100;
const DATA_PATH: &str = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet";
const IMAGE: &str = "observation.image";
const STATE_NAMES: [&str; 4] = ["x", "y", "z", "heading_deg"];

/// What an export wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct LeRobotSummary {
    /// The data set folder.
    pub dir: PathBuf,
    /// Episodes (contiguous stretches of steps).
    pub episodes: usize,
    /// Frames.
    pub frames: usize,
    /// Tasks (one per map).
    pub tasks: usize,
    /// Data files written.
    pub data_files: usize,
}

/// An export that cannot be done; each names the file or folder.
#[derive(Debug, thiserror::Error)]
pub enum LeRobotError {
    /// The run holds no data set.
    #[error(
        "{}: no DAgger data set here (expected {}/iter-K/MAP.{CHUNK_EXT}); give the --out folder of a `rivernav dagger` run",
        run.display(), dataset_dir(run).display()
    )]
    NoDataset {
        /// The run folder.
        run: PathBuf,
    },
    /// The output folder already holds something (or is a file).
    #[error("{}: {what}; export into a new or empty folder (nothing was written)", dir.display())]
    NotEmpty {
        /// The output folder.
        dir: PathBuf,
        /// What is there.
        what: &'static str,
    },
    /// The run's data set holds no samples.
    #[error("{}: the data set holds no samples, and a LeRobot data set needs at least one episode", run.display())]
    Empty {
        /// The run folder.
        run: PathBuf,
    },
    /// A folder of the data set cannot be read.
    #[error("cannot read '{}': {source}", path.display())]
    Read {
        /// The folder.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A chunk of the data set is damaged.
    #[error(transparent)]
    Dataset(#[from] super::DatasetError),
    /// A file could not be written.
    #[error(transparent)]
    File(#[from] FileError),
    /// A Parquet file could not be encoded.
    #[error("{}: cannot encode the Parquet file: {reason}", path.display())]
    Parquet {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
}

/// One episode's frames, in order.
struct Episode<'a> {
    task: usize,
    samples: Vec<&'a DataSample>,
}

/// Writes the data set of the DAgger run in `run` as a LeRobot v3.0 data set in `out`;
/// `progress(done, total)` is called after each episode is encoded.
pub fn export_lerobot(
    run: &Path,
    out: &Path,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<LeRobotSummary, LeRobotError> {
    export_in_files_of(run, out, DATA_FILE_MB << 20, progress)
}

/// `export_lerobot`, closing a data file after the episode that takes it past `file_bytes`.
fn export_in_files_of(
    run: &Path,
    out: &Path,
    file_bytes: usize,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<LeRobotSummary, LeRobotError> {
    let occupied = match out.is_file() {
        true => Some("a file is in the way"),
        false => fs::read_dir(out)
            .is_ok_and(|mut d| d.next().is_some())
            .then_some("the folder is not empty"),
    };
    if let Some(what) = occupied {
        return Err(LeRobotError::NotEmpty {
            dir: out.to_path_buf(),
            what,
        });
    }
    let samples = read_run(run)?;
    if samples.is_empty() {
        return Err(LeRobotError::Empty {
            run: run.to_path_buf(),
        });
    }
    let mut tasks: Vec<String> = Vec::new();
    let episodes = split_episodes(&samples, &mut tasks);
    let building = partial_path(out);
    if building.exists() {
        // Left by an export that was killed; it was never a data set.
        fs::remove_dir_all(&building).map_err(FileError::io(&building, "remove"))?;
    }
    let data_files = write_data(&building, &episodes, file_bytes, progress)?;
    write_episodes(&building, &episodes, &data_files)?;
    write_tasks(&building, &tasks)?;
    let frames = samples.len();
    write_json(
        &building.join("meta/info.json"),
        &info(&episodes, frames, &tasks, &samples),
    )?;
    write_json(&building.join("meta/stats.json"), &stats(&episodes))?;
    if out.is_dir() {
        fs::remove_dir(out).map_err(FileError::io(out, "replace the empty folder"))?;
    }
    fs::rename(&building, out).map_err(FileError::io(out, "rename into place"))?;
    Ok(LeRobotSummary {
        dir: out.to_path_buf(),
        episodes: episodes.len(),
        frames,
        tasks: tasks.len(),
        data_files: data_files.iter().max().map_or(0, |&f| f + 1),
    })
}

/// Every committed sample of the run, by iteration, then map, then step.
fn read_run(run: &Path) -> Result<Vec<DataSample>, LeRobotError> {
    let dir = dataset_dir(run);
    let no_dataset = || LeRobotError::NoDataset {
        run: run.to_path_buf(),
    };
    let read = |path: &Path| {
        let unreadable = |source| LeRobotError::Read {
            path: path.to_path_buf(),
            source,
        };
        fs::read_dir(path)
            .map_err(unreadable)?
            .map(|e| e.map(|e| e.path()).map_err(unreadable))
            .collect::<Result<Vec<PathBuf>, LeRobotError>>()
    };
    if !dir.is_dir() {
        return Err(no_dataset());
    }
    let mut chunks: BTreeMap<(u32, String), PathBuf> = BTreeMap::new();
    for folder in read(&dir)? {
        let name = folder.file_name().unwrap_or_default().to_string_lossy();
        let Some(k) = name
            .strip_prefix("iter-")
            .and_then(|k| k.parse::<u32>().ok())
        else {
            continue;
        };
        for path in read(&folder)? {
            if path.extension().is_some_and(|e| e == CHUNK_EXT) {
                let map = path
                    .file_stem()
                    .unwrap_or_default()
                    .to_string_lossy()
                    .into();
                chunks.insert((k, map), path);
            }
        }
    }
    if chunks.is_empty() {
        return Err(no_dataset());
    }
    let mut samples = Vec::new();
    for path in chunks.values() {
        samples.extend(read_chunk(path)?.samples);
    }
    Ok(samples)
}

/// Contiguous stretches of steps (a new flight, a gap in the steps kept, or a respawn after
/// a failure starts a new episode); `tasks` collects one task per map in order of first
/// appearance.
fn split_episodes<'a>(samples: &'a [DataSample], tasks: &mut Vec<String>) -> Vec<Episode<'a>> {
    let mut episodes: Vec<Episode<'a>> = Vec::new();
    let mut previous: Option<&DataSample> = None;
    for s in samples {
        let task_text = task_of(&s.meta.map);
        let task = match tasks.iter().position(|t| *t == task_text) {
            Some(i) => i,
            None => {
                tasks.push(task_text);
                tasks.len() - 1
            }
        };
        let continues = previous.is_some_and(|p| {
            p.meta.map == s.meta.map
                && p.meta.iteration == s.meta.iteration
                && p.meta.pilot == s.meta.pilot
                && s.meta.step == p.meta.step + 1
                && !p.meta.respawned
        });
        match episodes.last_mut() {
            Some(e) if continues => e.samples.push(s),
            _ => episodes.push(Episode {
                task,
                samples: vec![s],
            }),
        }
        previous = Some(s);
    }
    episodes
}

/// The task (LeRobot's language instruction) of a map.
fn task_of(map: &str) -> String {
    format!("Fly down the river of {map} at 2 m/s, steering by yaw rate only")
}

/// Writes the frames into data files of about `file_bytes` each (an episode never spans
/// two); returns each episode's file number.
fn write_data(
    dir: &Path,
    episodes: &[Episode<'_>],
    file_bytes: usize,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Vec<usize>, LeRobotError> {
    let mut file_of = Vec::with_capacity(episodes.len());
    let mut pending: Vec<(usize, Vec<u8>)> = Vec::new(); // (episode, PNG) of the open file
    let mut bytes = 0;
    let mut file = 0;
    let mut index = 0;
    let features = episodes.first().map_or(0, |e| e.samples[0].features.len());
    let flush = |file: usize, pending: &mut Vec<(usize, Vec<u8>)>, index: &mut usize| {
        let path = dir.join(file_path(DATA_PATH, file));
        let batch =
            data_batch(episodes, pending, features, index).map_err(|e| parquet_error(&path, e))?;
        pending.clear();
        write_parquet(&path, &batch)
    };
    for (e, episode) in episodes.iter().enumerate() {
        for s in &episode.samples {
            let png = encode_png(&s.image).map_err(|e| {
                let m = &s.meta;
                parquet_error(
                    &dir.join(file_path(DATA_PATH, file)),
                    format!(
                        "the image of {} iteration {} step {}: {e}",
                        m.map, m.iteration, m.step
                    ),
                )
            })?;
            bytes += png.len() + 4 * s.features.len() + 64;
            pending.push((e, png));
        }
        file_of.push(file);
        progress(e + 1, episodes.len());
        if bytes > file_bytes {
            flush(file, &mut pending, &mut index)?;
            file += 1;
            bytes = 0;
        }
    }
    if !pending.is_empty() {
        flush(file, &mut pending, &mut index)?;
    }
    Ok(file_of)
}

/// The path of file number `n` under a LeRobot path template.
fn file_path(template: &str, n: usize) -> String {
    template
        .replace("{chunk_index:03d}", &format!("{:03}", n / CHUNKS_SIZE))
        .replace("{file_index:03d}", &format!("{:03}", n % CHUNKS_SIZE))
}

/// One data file's rows: `pending` holds (episode, PNG) per frame, in order; `index` is
/// the data set's running frame index.
fn data_batch(
    episodes: &[Episode<'_>],
    pending: &[(usize, Vec<u8>)],
    features: usize,
    index: &mut usize,
) -> Result<RecordBatch, arrow::error::ArrowError> {
    let mut rows = Vec::with_capacity(pending.len());
    let mut frame = 0;
    for (k, (e, png)) in pending.iter().enumerate() {
        if k > 0 && pending[k - 1].0 != *e {
            frame = 0;
        }
        rows.push((*e, frame, episodes[*e].samples[frame], png));
        frame += 1;
    }
    let f32s = |f: &dyn Fn(&DataSample) -> f32| {
        Arc::new(Float32Array::from_iter_values(rows.iter().map(|r| f(r.2)))) as ArrayRef
    };
    let i64s = |f: &dyn Fn(usize, usize, usize) -> i64| {
        let values = rows.iter().enumerate().map(|(k, r)| f(k, r.0, r.1));
        Arc::new(Int64Array::from_iter_values(values)) as ArrayRef
    };
    let image = StructArray::try_new(
        image_fields(),
        vec![
            Arc::new(BinaryArray::from_iter_values(rows.iter().map(|r| r.3))),
            Arc::new(StringArray::from(vec![None::<&str>; rows.len()])),
        ],
        None,
    )?;
    let state = fixed_list(
        4,
        rows.iter()
            .flat_map(|r| {
                let m = &r.2.meta;
                [m.position[0], m.position[1], m.position[2], m.heading_deg]
            })
            .collect(),
    )?;
    let start = *index;
    let mut fields = vec![
        Field::new(IMAGE, DataType::Struct(image_fields()), true),
        Field::new("observation.state", state.data_type().clone(), true),
    ];
    let mut columns: Vec<ArrayRef> = vec![Arc::new(image), Arc::new(state)];
    if features > 0 {
        let values = rows.iter().flat_map(|r| r.2.features.iter().copied());
        let list = fixed_list(features, values.collect())?;
        fields.push(Field::new(
            "observation.features",
            list.data_type().clone(),
            true,
        ));
        columns.push(Arc::new(list));
    }
    let scalars: Vec<(&str, ArrayRef)> = vec![
        ("action", f32s(&|s| s.meta.label_dps)),
        (
            "agent_action",
            f32s(&|s| s.meta.agent_dps.unwrap_or(f32::NAN)),
        ),
        (
            "pilot_in_control",
            Arc::new(BooleanArray::from_iter(
                rows.iter()
                    .map(|r| Some(r.2.meta.flown_by == Control::Pilot)),
            )),
        ),
        (
            "iteration",
            i64s(&|k, _, _| i64::from(rows[k].2.meta.iteration)),
        ),
        (
            "timestamp",
            Arc::new(Float32Array::from_iter_values(
                rows.iter().map(|r| r.1 as f32 / FPS as f32),
            )),
        ),
        ("frame_index", i64s(&|_, _, f| f as i64)),
        ("episode_index", i64s(&|_, e, _| e as i64)),
        ("index", i64s(&|k, _, _| (start + k) as i64)),
        ("task_index", i64s(&|_, e, _| episodes[e].task as i64)),
    ];
    for (name, column) in scalars {
        fields.push(Field::new(name, column.data_type().clone(), true));
        columns.push(column);
    }
    *index += rows.len();
    RecordBatch::try_new(Arc::new(Schema::new(fields)), columns)
}

/// LeRobot's (Hugging Face `datasets`') image cell: the encoded bytes and an optional path.
fn image_fields() -> Fields {
    Fields::from(vec![
        Field::new("bytes", DataType::Binary, true),
        Field::new("path", DataType::Utf8, true),
    ])
}

/// `values` as rows of `n` float32 (a fixed-size list, as `datasets.Sequence(length=n)`).
fn fixed_list(n: usize, values: Vec<f32>) -> Result<FixedSizeListArray, arrow::error::ArrowError> {
    let item = Arc::new(Field::new("item", DataType::Float32, true));
    FixedSizeListArray::try_new(item, n as i32, Arc::new(Float32Array::from(values)), None)
}

/// `meta/episodes/chunk-000/file-000.parquet`: one row per episode, where its frames are.
fn write_episodes(
    dir: &Path,
    episodes: &[Episode<'_>],
    data_files: &[usize],
) -> Result<(), LeRobotError> {
    let path = dir.join(file_path(
        "meta/episodes/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet",
        0,
    ));
    let n = episodes.len();
    let mut from = Vec::with_capacity(n);
    let mut at = 0i64;
    for e in episodes {
        from.push(at);
        at += e.samples.len() as i64;
    }
    let ints = |v: Vec<i64>| Arc::new(Int64Array::from(v)) as ArrayRef;
    let task_names: Vec<String> = episodes
        .iter()
        .map(|e| task_of(&e.samples[0].meta.map))
        .collect();
    let tasks = ListArray::try_new(
        Arc::new(Field::new("item", DataType::Utf8, true)),
        OffsetBuffer::from_lengths(std::iter::repeat_n(1, n)),
        Arc::new(StringArray::from_iter_values(&task_names)),
        None,
    )
    .map_err(|e| parquet_error(&path, e))?;
    let lengths: Vec<i64> = episodes.iter().map(|e| e.samples.len() as i64).collect();
    let columns: Vec<(&str, ArrayRef)> = vec![
        ("episode_index", ints((0..n as i64).collect())),
        ("tasks", Arc::new(tasks)),
        ("length", ints(lengths.clone())),
        (
            "data/chunk_index",
            ints(
                data_files
                    .iter()
                    .map(|&f| (f / CHUNKS_SIZE) as i64)
                    .collect(),
            ),
        ),
        (
            "data/file_index",
            ints(
                data_files
                    .iter()
                    .map(|&f| (f % CHUNKS_SIZE) as i64)
                    .collect(),
            ),
        ),
        ("dataset_from_index", ints(from.clone())),
        (
            "dataset_to_index",
            ints(from.iter().zip(&lengths).map(|(f, l)| f + l).collect()),
        ),
        ("meta/episodes/chunk_index", ints(vec![0; n])),
        ("meta/episodes/file_index", ints(vec![0; n])),
        (
            "pilot",
            Arc::new(StringArray::from_iter_values(
                episodes.iter().map(|e| &e.samples[0].meta.pilot),
            )),
        ),
        (
            "map",
            Arc::new(StringArray::from_iter_values(
                episodes.iter().map(|e| &e.samples[0].meta.map),
            )),
        ),
    ];
    let (fields, arrays): (Vec<Field>, Vec<ArrayRef>) = columns
        .into_iter()
        .map(|(name, a)| (Field::new(name, a.data_type().clone(), true), a))
        .unzip();
    let batch = RecordBatch::try_new(Arc::new(Schema::new(fields)), arrays)
        .map_err(|e| parquet_error(&path, e))?;
    write_parquet(&path, &batch)
}

/// `meta/tasks.parquet`: the task strings as pandas' index (`__index_level_0__`, named by the
/// schema's `pandas` metadata, as pandas writes it) beside `task_index`.
fn write_tasks(dir: &Path, tasks: &[String]) -> Result<(), LeRobotError> {
    let path = dir.join("meta/tasks.parquet");
    let pandas = json!({
        "index_columns": ["__index_level_0__"],
        "column_indexes": [],
        "columns": [
            {"name": "task_index", "field_name": "task_index", "pandas_type": "int64", "numpy_type": "int64", "metadata": null},
            {"name": null, "field_name": "__index_level_0__", "pandas_type": "unicode", "numpy_type": "object", "metadata": null},
        ],
        "creator": {"library": "rivernav", "version": env!("CARGO_PKG_VERSION")},
        "pandas_version": "2.2.0",
    });
    let schema = Schema::new(vec![
        Field::new("task_index", DataType::Int64, true),
        Field::new("__index_level_0__", DataType::Utf8, true),
    ])
    .with_metadata([("pandas".to_string(), pandas.to_string())].into());
    let batch = RecordBatch::try_new(
        Arc::new(schema),
        vec![
            Arc::new(Int64Array::from_iter_values(0..tasks.len() as i64)),
            Arc::new(StringArray::from_iter_values(tasks)),
        ],
    )
    .map_err(|e| parquet_error(&path, e))?;
    write_parquet(&path, &batch)
}

/// Encodes `batch` as one Parquet file (Snappy, as pandas writes them), atomically.
fn write_parquet(path: &Path, batch: &RecordBatch) -> Result<(), LeRobotError> {
    let props = WriterProperties::builder()
        .set_compression(Compression::SNAPPY)
        .build();
    let mut bytes = Vec::new();
    let mut writer = ArrowWriter::try_new(&mut bytes, batch.schema(), Some(props))
        .map_err(|e| parquet_error(path, e))?;
    writer.write(batch).map_err(|e| parquet_error(path, e))?;
    writer.close().map_err(|e| parquet_error(path, e))?;
    write_atomically(path, &bytes)?;
    Ok(())
}

fn parquet_error(path: &Path, e: impl std::fmt::Display) -> LeRobotError {
    LeRobotError::Parquet {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

fn write_json(path: &Path, value: &Value) -> Result<(), LeRobotError> {
    let text = serde_json::to_vec_pretty(value).expect("JSON values serialise");
    write_atomically(path, &text)?;
    Ok(())
}

/// `meta/info.json`: the features, fps, sizes, path templates and the split.
fn info(
    episodes: &[Episode<'_>],
    frames: usize,
    tasks: &[String],
    samples: &[DataSample],
) -> Value {
    let px = samples.first().map_or(64, |s| s.image.width);
    let scalar = |dtype: &str, names: Value| json!({"dtype": dtype, "shape": [1], "names": names});
    let mut features = serde_json::Map::new();
    features.insert(
        IMAGE.into(),
        json!({"dtype": "image", "shape": [px, px, 3], "names": ["height", "width", "channels"]}),
    );
    features.insert(
        "observation.state".into(),
        json!({"dtype": "float32", "shape": [4], "names": STATE_NAMES}),
    );
    let feature_len = samples.first().map_or(0, |s| s.features.len());
    if feature_len > 0 {
        features.insert(
            "observation.features".into(),
            json!({"dtype": "float32", "shape": [feature_len], "names": null}),
        );
    }
    features.insert("action".into(), scalar("float32", json!(["yaw_rate_dps"])));
    features.insert(
        "agent_action".into(),
        scalar("float32", json!(["yaw_rate_dps"])),
    );
    features.insert("pilot_in_control".into(), scalar("bool", Value::Null));
    features.insert("iteration".into(), scalar("int64", Value::Null));
    features.insert("timestamp".into(), scalar("float32", Value::Null));
    for key in ["frame_index", "episode_index", "index", "task_index"] {
        features.insert(key.into(), scalar("int64", Value::Null));
    }
    json!({
        "codebase_version": LEROBOT_VERSION,
        "robot_type": "rivernav_uav",
        "total_episodes": episodes.len(),
        "total_frames": frames,
        "total_tasks": tasks.len(),
        "chunks_size": CHUNKS_SIZE,
        "data_files_size_in_mb": DATA_FILE_MB,
        "video_files_size_in_mb": 500,
        "fps": FPS,
        "splits": {"train": format!("0:{}", episodes.len())},
        "data_path": DATA_PATH,
        "video_path": null,
        "features": features,
    })
}

/// `meta/stats.json`: min, max, mean, std, count and the 1/10/50/90/99 % quantiles of every
/// feature, as LeRobot computes them for normalisation; the image's per channel over all
/// pixels scaled to 0–1, kept as `[3, 1, 1]`. `agent_action` is summarised over the frames
/// where an agent commanded (all zeros when none did).
fn stats(episodes: &[Episode<'_>]) -> Value {
    let frames: Vec<(usize, usize, &DataSample)> = episodes
        .iter()
        .enumerate()
        .flat_map(|(e, ep)| ep.samples.iter().enumerate().map(move |(f, s)| (e, f, *s)))
        .collect();
    let count = frames.len();
    let column = |f: &dyn Fn(usize, usize, usize, &DataSample) -> f64| -> Vec<f64> {
        frames
            .iter()
            .enumerate()
            .map(|(k, &(e, i, s))| f(k, e, i, s))
            .collect()
    };
    let mut out = serde_json::Map::new();
    let state: Vec<Vec<f64>> = (0..4)
        .map(|i| {
            column(&|_, _, _, s| match i {
                3 => f64::from(s.meta.heading_deg),
                _ => f64::from(s.meta.position[i]),
            })
        })
        .collect();
    out.insert(
        "observation.state".into(),
        summary(state.into_iter().map(each), count),
    );
    let features = frames.first().map_or(0, |f| f.2.features.len());
    if features > 0 {
        // One column at a time: a ridge run's 2,736 columns at once would not fit.
        let columns = (0..features).map(|i| each(column(&|_, _, _, s| f64::from(s.features[i]))));
        out.insert("observation.features".into(), summary(columns, count));
    }
    let scalars: [(&str, Vec<f64>); 9] = [
        ("action", column(&|_, _, _, s| f64::from(s.meta.label_dps))),
        (
            "agent_action",
            frames
                .iter()
                .filter_map(|f| f.2.meta.agent_dps.map(f64::from))
                .collect(),
        ),
        (
            "pilot_in_control",
            column(&|_, _, _, s| f64::from(u8::from(s.meta.flown_by == Control::Pilot))),
        ),
        (
            "iteration",
            column(&|_, _, _, s| f64::from(s.meta.iteration)),
        ),
        ("timestamp", column(&|_, _, i, _| i as f64 / f64::from(FPS))),
        ("frame_index", column(&|_, _, i, _| i as f64)),
        ("episode_index", column(&|_, e, _, _| e as f64)),
        ("index", column(&|k, _, _, _| k as f64)),
        ("task_index", column(&|_, e, _, _| episodes[e].task as f64)),
    ];
    for (name, values) in scalars {
        let values = match values.is_empty() {
            true => vec![0.0],
            false => values,
        };
        out.insert(name.into(), summary([each(values)].into_iter(), count));
    }
    // Per channel, counted by level: the pixels themselves would not fit.
    let channels = (0..3).map(|c| {
        let mut levels = [0usize; 256];
        for f in &frames {
            for &v in f.2.image.rgb.iter().skip(c).step_by(3) {
                levels[usize::from(v)] += 1;
            }
        }
        (0..256)
            .filter(|&v| levels[v] > 0)
            .map(|v| (v as f64 / 255.0, levels[v]))
            .collect()
    });
    let mut image = summary(channels, count);
    for (key, v) in image.as_object_mut().expect("an object") {
        if key != "count" {
            let nested = v
                .as_array()
                .expect("a list")
                .iter()
                .map(|x| json!([[x]]))
                .collect();
            *v = Value::Array(nested);
        }
    }
    out.insert(IMAGE.into(), image);
    Value::Object(out)
}

/// A column's values, each counted once, sorted.
fn each(mut values: Vec<f64>) -> Vec<(f64, usize)> {
    values.sort_by(f64::total_cmp);
    values.into_iter().map(|v| (v, 1)).collect()
}

/// LeRobot's statistics of `columns` (one per dimension, each as sorted `(value, count)`
/// pairs), over `count` frames.
fn summary(columns: impl Iterator<Item = Vec<(f64, usize)>>, count: usize) -> Value {
    let mut s = serde_json::Map::new();
    let mut put = |key: &str, v: f64| {
        s.entry(key)
            .or_insert_with(|| json!([]))
            .as_array_mut()
            .expect("a list")
            .push(json!(v));
    };
    for c in columns {
        let n: usize = c.iter().map(|&(_, k)| k).sum();
        let weight = n.max(1) as f64;
        let mean = c.iter().map(|&(v, k)| v * k as f64).sum::<f64>() / weight;
        let var = c
            .iter()
            .map(|&(v, k)| (v - mean).powi(2) * k as f64)
            .sum::<f64>()
            / weight;
        put("min", c.first().map_or(0.0, |p| p.0));
        put("max", c.last().map_or(0.0, |p| p.0));
        put("mean", mean);
        put("std", var.sqrt());
        for (key, q) in [
            ("q01", 0.01),
            ("q10", 0.1),
            ("q50", 0.5),
            ("q90", 0.9),
            ("q99", 0.99),
        ] {
            // The value of the `at`-th smallest (from 0) of the `n` counted.
            let at = (n.saturating_sub(1) as f64 * q).round() as usize;
            let mut seen = 0;
            let value = c.iter().find(|&&(_, k)| {
                seen += k;
                seen > at
            });
            put(key, value.map_or(0.0, |p| p.0));
        }
    }
    s.insert("count".into(), json!([count]));
    Value::Object(s)
}

#[cfg(test)]
mod tests {
    use re_lerobot::common::LeRobotDataset as _;
    use re_lerobot::datasetv3::LeRobotDatasetV3;

    use super::*;
    use crate::dagger::{ChunkHeader, SampleMeta, chunk_path, write_chunk};
    use crate::observation::Frame;

    fn flight(map: &str, steps: u64) -> Vec<DataSample> {
        (0..steps)
            .map(|step| DataSample {
                meta: SampleMeta {
                    pilot: "expert".into(),
                    map: map.into(),
                    iteration: 0,
                    step,
                    t_s: step as f32 * 0.1,
                    position: [step as f32 * 0.2, 0.0, 5.0],
                    heading_deg: 0.0,
                    flown_by: Control::Pilot,
                    label_dps: 1.0,
                    agent_dps: None,
                    // A failure at step 7: what follows is another stretch.
                    respawned: step == 7,
                },
                image: Frame {
                    width: 64,
                    height: 64,
                    rgb: (0..64 * 64 * 3)
                        .map(|k| ((k as u64 * 31 + step * 7) % 256) as u8)
                        .collect(),
                },
                features: Vec::new(),
            })
            .collect()
    }

    #[test]
    fn large_data_sets_span_several_files_and_a_respawn_starts_an_episode() {
        let dir = tempfile::tempdir().unwrap();
        let run = dir.path().join("run");
        for map in ["map1", "map2"] {
            let samples = flight(map, 12);
            let header = ChunkHeader {
                format: 1,
                iteration: 0,
                map: map.into(),
                pilot: "expert".into(),
                controller: "vae".into(),
                flights: vec![],
                timings: Default::default(),
                feature_len: 0,
                samples: samples.iter().map(|s| s.meta.clone()).collect(),
            };
            write_chunk(&chunk_path(&dataset_dir(&run), 0, map), &header, &samples).unwrap();
        }
        let out = dir.path().join("lerobot");
        // Any episode fills a file here: one file per episode.
        let summary = export_in_files_of(&run, &out, 1, &mut |_, _| {}).unwrap();
        assert_eq!(
            (summary.episodes, summary.frames, summary.data_files),
            (4, 24, 4)
        );
        for f in 0..4 {
            assert!(out.join(file_path(DATA_PATH, f)).is_file(), "file {f}");
        }
        let dataset = LeRobotDatasetV3::load_from_directory(&out).unwrap();
        let episodes: Vec<_> = dataset.iter_episode_indices().collect();
        assert_eq!(episodes.len(), 4);
        for e in episodes {
            // Rerun finds each episode in its own file, with its frames.
            let data = dataset.read_episode_data(e).unwrap();
            assert_eq!(data.num_rows(), if e.0 % 2 == 0 { 8 } else { 4 }, "{e:?}");
        }
    }
}
