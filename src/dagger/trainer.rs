//! DAgger with the user's own trainer (`rivernav dagger --controller onnx:MODEL.onnx
//! --train-cmd 'python train.py {dataset} {out}'`): each iteration writes the aggregate as
//! NumPy arrays, runs the command, and checks the model it wrote against the contract.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

use super::dataset::DataSample;
use crate::files::{FileError, write_atomically};

/// The user's training command and its time limit; kept in `run.json`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct TrainerCommand {
    /// The shell command; `{dataset}`, `{out}` and `{previous}` are replaced by the data set
    /// folder, the model file to write and the previous model (empty for none).
    pub command: String,
    /// Seconds the command may run before it is killed.
    pub timeout_s: u64,
    /// The model the first training starts from (`{previous}` of iteration 0).
    pub start_model: Option<PathBuf>,
}

/// The trainer failed.
#[derive(Debug, thiserror::Error)]
pub enum TrainerError {
    /// It could not be started.
    #[error("cannot start the trainer `{command}`: {source}")]
    Start {
        /// The command as run.
        command: String,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// It exited with a failure.
    #[error("the trainer `{command}` failed ({status}); its last lines (all of it in {}):\n{tail}", log.display())]
    Failed {
        /// The command as run.
        command: String,
        /// Its exit status.
        status: String,
        /// Its log.
        log: PathBuf,
        /// Its last lines.
        tail: String,
    },
    /// It ran past its time limit and was killed.
    #[error("the trainer `{command}` ran past --train-timeout ({timeout_s} s) and was killed; its last lines (all of it in {}):\n{tail}", log.display())]
    TimedOut {
        /// The command as run.
        command: String,
        /// The limit, s.
        timeout_s: u64,
        /// Its log.
        log: PathBuf,
        /// Its last lines.
        tail: String,
    },
    /// It succeeded but wrote no model.
    #[error("the trainer `{command}` exited successfully but wrote no model at {}; its log: {}", out.display(), log.display())]
    NoModel {
        /// The command as run.
        command: String,
        /// Where the model was expected.
        out: PathBuf,
        /// Its log.
        log: PathBuf,
    },
    /// Its log could not be written.
    #[error("writing the trainer's log {}: {source}", path.display())]
    Log {
        /// The log.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The data set could not be written.
    #[error(transparent)]
    File(#[from] FileError),
}

/// Writes `samples` into `dir` for a trainer: `images.npy` (`N × 64 × 64 × 3`, uint8 RGB),
/// `labels.npy` (`N`, float32: the pilot's command, deg/s, positive left) and
/// `samples.jsonl` (each sample's metadata, in the same order).
pub fn write_trainer_dataset(dir: &Path, samples: &[&DataSample]) -> Result<(), FileError> {
    let px = samples.first().map_or(64, |s| s.image.width as usize);
    let mut images = npy_header("|u1", &[samples.len(), px, px, 3]);
    for s in samples {
        images.extend_from_slice(&s.image.rgb);
    }
    write_atomically(&dir.join("images.npy"), &images)?;
    let mut labels = npy_header("<f4", &[samples.len()]);
    for s in samples {
        labels.extend_from_slice(&s.meta.label_dps.to_le_bytes());
    }
    write_atomically(&dir.join("labels.npy"), &labels)?;
    let mut meta = Vec::new();
    for s in samples {
        serde_json::to_writer(&mut meta, &s.meta).expect("sample metadata serialises");
        meta.push(b'\n');
    }
    write_atomically(&dir.join("samples.jsonl"), &meta)?;
    Ok(())
}

/// The header of a version-1.0 `.npy` file of C-ordered `descr` values of `shape`.
fn npy_header(descr: &str, shape: &[usize]) -> Vec<u8> {
    let dims: Vec<String> = shape.iter().map(usize::to_string).collect();
    let shape = match dims.len() {
        1 => format!("({},)", dims[0]),
        _ => format!("({})", dims.join(", ")),
    };
    let mut dict = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}");
    // Magic (6) + version (2) + length (2) + dict + newline, padded to 64 bytes.
    while (10 + dict.len() + 1) % 64 != 0 {
        dict.push(' ');
    }
    dict.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend_from_slice(&(dict.len() as u16).to_le_bytes());
    out.extend_from_slice(dict.as_bytes());
    out
}

/// `path` quoted for `sh`.
fn quoted(path: &Path) -> String {
    format!("'{}'", path.display().to_string().replace('\'', r"'\''"))
}

/// Runs `trainer` on the data set `dataset`, to write the model `out`, from `previous`;
/// its output is appended to `log`.
pub fn run_trainer(
    trainer: &TrainerCommand,
    dataset: &Path,
    out: &Path,
    previous: Option<&Path>,
    log: &Path,
) -> Result<(), TrainerError> {
    let command = trainer
        .command
        .replace("{dataset}", &quoted(dataset))
        .replace("{out}", &quoted(out))
        .replace(
            "{previous}",
            &previous.map(quoted).unwrap_or_else(|| "''".into()),
        );
    let log_err = |source| TrainerError::Log {
        path: log.to_path_buf(),
        source,
    };
    let mut file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(log)
        .map_err(log_err)?;
    writeln!(file, "$ {command}").map_err(log_err)?;
    let mut child = Command::new("sh")
        .arg("-c")
        .arg(&command)
        .stdin(Stdio::null())
        .stdout(file.try_clone().map_err(log_err)?)
        .stderr(file.try_clone().map_err(log_err)?)
        .spawn()
        .map_err(|source| TrainerError::Start {
            command: command.clone(),
            source,
        })?;
    let started = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().map_err(log_err)? {
            break status;
        }
        if started.elapsed() > Duration::from_secs(trainer.timeout_s) {
            let _ = child.kill();
            let _ = child.wait();
            return Err(TrainerError::TimedOut {
                command,
                timeout_s: trainer.timeout_s,
                log: log.to_path_buf(),
                tail: tail(log),
            });
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    if !status.success() {
        return Err(TrainerError::Failed {
            command,
            status: status.to_string(),
            log: log.to_path_buf(),
            tail: tail(log),
        });
    }
    if !out.is_file() {
        return Err(TrainerError::NoModel {
            command,
            out: out.to_path_buf(),
            log: log.to_path_buf(),
        });
    }
    Ok(())
}

/// The last 20 lines of `log`.
fn tail(log: &Path) -> String {
    let text = std::fs::read_to_string(log).unwrap_or_default();
    let lines: Vec<&str> = text.lines().collect();
    lines[lines.len().saturating_sub(20)..].join("\n")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn npy_headers_are_padded_to_64_bytes_and_say_the_shape() {
        let h = npy_header("|u1", &[7, 64, 64, 3]);
        assert_eq!(h.len() % 64, 0);
        let text = String::from_utf8_lossy(&h[10..]);
        assert!(text.contains("'shape': (7, 64, 64, 3)"), "{text}");
        assert!(String::from_utf8_lossy(&npy_header("<f4", &[5])).contains("(5,)"));
    }

    #[test]
    fn a_trainer_that_fails_hangs_or_writes_nothing_is_reported_with_its_last_lines() {
        let dir = tempfile::tempdir().unwrap();
        let log = dir.path().join("trainer.log");
        let out = dir.path().join("model.onnx");
        let run = |command: &str, timeout_s| {
            let t = TrainerCommand {
                command: command.into(),
                timeout_s,
                start_model: None,
            };
            run_trainer(&t, dir.path(), &out, None, &log)
                .unwrap_err()
                .to_string()
        };
        let failed = run("echo training; echo broken >&2; exit 3", 60);
        assert!(
            failed.contains("exit status: 3") && failed.contains("broken"),
            "{failed}"
        );
        let hung = run("echo waiting; sleep 30", 1);
        assert!(
            hung.contains("--train-timeout (1 s)") && hung.contains("waiting"),
            "{hung}"
        );
        let nothing = run("true", 60);
        assert!(nothing.contains("wrote no model"), "{nothing}");
        let t = TrainerCommand {
            command: "cp {dataset}/x {out}".into(),
            timeout_s: 60,
            start_model: None,
        };
        std::fs::write(dir.path().join("x"), b"m").unwrap();
        run_trainer(&t, dir.path(), &out, None, &log).unwrap();
        assert_eq!(std::fs::read(&out).unwrap(), b"m");
    }
}
