//! Following a recording while it is written (`rivernav view --follow F.rrd`): the flight
//! being flown is read from `F.rrd.partial` as it grows, and each new attempt written to
//! the same path (a restart in the pilot app) arrives as a recording of its own.

use std::fs::File;
use std::io::{BufReader, Read};
use std::os::unix::fs::MetadataExt as _;
use std::path::{Path, PathBuf};
use std::time::Duration;

use rerun::external::re_log_channel::{DataSourceMessage, LogSender};
use rerun::external::re_log_encoding::DecoderApp;

use crate::files::partial_path;

/// How often a growing file is looked at again.
const POLL: Duration = Duration::from_millis(50);

/// Sends every message written to `path` into `tx`, as it is written, until the viewer
/// closes (the process then ends, and this thread with it): first the file as it is
/// (finished or being written), then each new attempt.
pub(super) fn follow(path: PathBuf, tx: LogSender) {
    let partial = partial_path(&path);
    // A flight that has already finished is shown whole; then the next ones.
    let mut last = None;
    if !partial.exists()
        && let Ok(file) = File::open(&path)
    {
        last = file.metadata().ok().map(|m| m.ino());
        if !send_all(BufReader::new(file), &tx) {
            return;
        }
    }
    loop {
        let Some(file) = next_attempt(&partial, last) else {
            std::thread::sleep(POLL);
            continue;
        };
        last = file.metadata().ok().map(|m| m.ino());
        let growing = Growing {
            file,
            partial: partial.clone(),
        };
        if !send_all(BufReader::new(growing), &tx) {
            return;
        }
        if !partial.exists() {
            // Renamed into place, or deleted by a recording that failed: a deleted file's
            // inode may come back for the next attempt, which must not pass for this one.
            last = None;
        }
    }
}

/// The partial file of an attempt not seen yet, if one is being written.
fn next_attempt(partial: &Path, seen: Option<u64>) -> Option<File> {
    let file = File::open(partial).ok()?;
    let ino = file.metadata().ok()?.ino();
    (Some(ino) != seen).then_some(file)
}

/// Decodes `reader` into `tx`; false once the viewer has gone.
fn send_all(reader: impl std::io::BufRead, tx: &LogSender) -> bool {
    // A cut or foreign file ends its attempt quietly: what was written is shown.
    for msg in DecoderApp::decode_lazy(reader).map_while(Result::ok) {
        if tx.send(DataSourceMessage::LogMsg(msg)).is_err() {
            return false;
        }
    }
    true
}

/// A file still being written: at its end, reading waits for more until the writer has
/// renamed it into place (or another attempt took its name).
struct Growing {
    file: File,
    partial: PathBuf,
}

impl Growing {
    fn still_written(&self) -> bool {
        let mine = self.file.metadata().map(|m| m.ino()).ok();
        std::fs::metadata(&self.partial).is_ok_and(|m| Some(m.ino()) == mine)
    }
}

impl Read for Growing {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        loop {
            let n = self.file.read(buf)?;
            if n > 0 {
                return Ok(n);
            }
            if !self.still_written() {
                // Renamed into place: what was written after the last read, then the end.
                return self.file.read(buf);
            }
            std::thread::sleep(POLL);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rerun::external::re_log_channel::{LogSource, log_channel};

    /// The recordings (by store id) whose messages `rx` has received within `wait`.
    fn received(rx: &rerun::external::re_log_channel::LogReceiver, wait: Duration) -> Vec<String> {
        let mut ids = Vec::new();
        while let Ok(m) = rx.recv_timeout(wait) {
            if let Some(DataSourceMessage::LogMsg(msg)) = m.data() {
                let id = format!("{:?}", msg.store_id());
                if !ids.contains(&id) {
                    ids.push(id);
                }
            }
        }
        ids
    }

    fn attempt(path: &Path) -> rerun::RecordingStream {
        let rec = rerun::RecordingStreamBuilder::new("follow-test")
            .save(partial_path(path))
            .unwrap();
        rec.log("x", &rerun::Scalars::single(1.0)).unwrap();
        rec.flush_blocking().unwrap();
        rec
    }

    #[test]
    fn a_file_is_shown_while_written_and_each_new_attempt_after_it() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f.rrd");
        let (tx, rx) = log_channel(LogSource::File { path: path.clone() });
        let followed = path.clone();
        std::thread::spawn(move || follow(followed, tx));
        let first = attempt(&path);
        // Still being written: its messages arrive all the same.
        let seen = received(&rx, Duration::from_secs(2));
        assert_eq!(seen.len(), 1, "{seen:?}");
        drop(first);
        std::fs::rename(partial_path(&path), &path).unwrap();
        // A restart writes a new attempt to the same path: another recording.
        let second = attempt(&path);
        let more = received(&rx, Duration::from_secs(2));
        assert_eq!(more.len(), 1, "{more:?}");
        assert_ne!(seen, more);
        drop(second);
    }
}
