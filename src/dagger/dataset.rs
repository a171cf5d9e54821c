//! The aggregated DAgger data set on disk: append-only, one chunk file per (iteration, map)
//! unit, each committed atomically (written to `NAME.partial`, synced, renamed). A chunk
//! that exists is complete and checked; a `.partial` left by a killed run is not part of
//! the data set and is removed on resume. The format is documented in `docs/dataset.md`.
//!
//! A chunk file is: the magic `RNDAGGR1`; a little-endian `u64` header length and the
//! header as JSON (`ChunkHeader`: who, where, the flights' metrics, one `SampleMeta` per
//! sample); then per sample a `u32` PNG length, the 64×64 network input as PNG and
//! `feature_len` little-endian `f32` hand-made features; last, the SHA-256 of everything
//! before it.

use std::fs;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use super::timing::Timings;
use crate::episode::FlightMetrics;
use crate::files::write_atomically;
use crate::observation::Frame;
use crate::pilot::Control;

const MAGIC: &[u8; 8] = b"RNDAGGR1";
const FORMAT: u32 = 1;
/// Chunk files end with this.
pub const CHUNK_EXT: &str = "rnds";

/// Where one sample came from, and its label.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SampleMeta {
    /// The pilot who labelled it.
    pub pilot: String,
    /// The map.
    pub map: String,
    /// The DAgger iteration (0: the pilot's own demonstrations).
    pub iteration: u32,
    /// The control step within its flight.
    pub step: u64,
    /// Sim time, s.
    pub t_s: f32,
    /// UAV position at the frame, world frame, m.
    pub position: [f32; 3],
    /// Heading at the frame, degrees.
    pub heading_deg: f32,
    /// Who was flying at this step.
    pub flown_by: Control,
    /// The pilot's command: the label, deg/s.
    pub label_dps: f32,
    /// The agent's command, when an agent flew or was watched, deg/s.
    pub agent_dps: Option<f32>,
    /// The UAV failed at this step and was put back on the river: the next sample starts
    /// a new stretch of flight.
    #[serde(default)]
    pub respawned: bool,
}

/// One training sample: where it came from, what the network sees, and the features.
#[derive(Debug, Clone, PartialEq)]
pub struct DataSample {
    /// Provenance and label.
    pub meta: SampleMeta,
    /// The 64×64 network input.
    pub image: Frame,
    /// The frame's hand-made features (empty unless the controller needs them).
    pub features: Vec<f32>,
}

/// A chunk's header.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChunkHeader {
    /// Format version.
    pub format: u32,
    /// The iteration.
    pub iteration: u32,
    /// The map flown.
    pub map: String,
    /// The pilot.
    pub pilot: String,
    /// The controller trained (`ridge`, `e2e`, `vae`).
    pub controller: String,
    /// Metrics of the unit's flights.
    pub flights: Vec<FlightMetrics>,
    /// Where the unit's time went (wall clock; differs between runs).
    pub timings: Timings,
    /// Hand-made features per sample (0 or 2,736).
    pub feature_len: usize,
    /// The samples, in the order their blobs follow.
    pub samples: Vec<SampleMeta>,
}

/// A chunk read from disk.
#[derive(Debug, Clone, PartialEq)]
pub struct Chunk {
    /// Its header.
    pub header: ChunkHeader,
    /// Its samples.
    pub samples: Vec<DataSample>,
}

/// A data set file that cannot be used. Each names the file and the place.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// The file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The chunk could not be written.
    #[error(transparent)]
    File(#[from] crate::files::FileError),
    /// The file is truncated or corrupt.
    #[error("{}: corrupt data set chunk at byte {offset}: {what}; delete it and rerun with --resume to fly that unit again", path.display())]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// Where, bytes from the start.
        offset: u64,
        /// What is wrong.
        what: String,
    },
}

/// The file of the chunk of `iteration` and `map` under the data set folder `dir`.
pub fn chunk_path(dir: &Path, iteration: u32, map: &str) -> PathBuf {
    dir.join(format!("iter-{iteration}"))
        .join(format!("{map}.{CHUNK_EXT}"))
}

/// Writes a chunk atomically: nothing appears under `path` until all of it is on disk.
pub fn write_chunk(
    path: &Path,
    header: &ChunkHeader,
    samples: &[DataSample],
) -> Result<(), DatasetError> {
    let io = |source| DatasetError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut bytes = Vec::new();
    bytes.extend_from_slice(MAGIC);
    let json = serde_json::to_vec(header).map_err(|e| io(std::io::Error::other(e)))?;
    bytes.extend_from_slice(&(json.len() as u64).to_le_bytes());
    bytes.extend_from_slice(&json);
    for s in samples {
        let png = encode_png(&s.image).map_err(io)?;
        bytes.extend_from_slice(&(png.len() as u32).to_le_bytes());
        bytes.extend_from_slice(&png);
        for v in &s.features {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
    }
    let hash = Sha256::digest(&bytes);
    bytes.extend_from_slice(&hash);
    write_atomically(path, &bytes)?;
    Ok(())
}

/// Reads and checks a chunk.
pub fn read_chunk(path: &Path) -> Result<Chunk, DatasetError> {
    let bytes = fs::read(path).map_err(|source| DatasetError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    // The checksum first: nothing of a file that was altered (or cut) is trusted.
    let body_end = bytes.len().saturating_sub(32);
    let mut r = Reader {
        path,
        bytes: &bytes[..body_end],
        at: 0,
    };
    let n = bytes.len().min(MAGIC.len());
    if bytes[..n] != MAGIC[..n] {
        return Err(r.corrupt(0, "not a rivernav data set chunk (wrong magic bytes)"));
    }
    if bytes.len() < MAGIC.len() + 32 {
        let what = format!("truncated (file is {} bytes)", bytes.len());
        return Err(r.corrupt(bytes.len() as u64, &what));
    }
    if Sha256::digest(&bytes[..body_end])[..] != bytes[body_end..] {
        return Err(r.corrupt(
            body_end as u64,
            "checksum mismatch: the file was altered or truncated",
        ));
    }
    r.take(MAGIC.len(), "the magic bytes")?;
    let len = u64::from_le_bytes(r.array("the header length")?) as usize;
    let header_at = r.at;
    let header: ChunkHeader = serde_json::from_slice(r.take(len, "the header")?)
        .map_err(|e| r.corrupt(header_at, &format!("bad header: {e}")))?;
    if header.format != FORMAT {
        return Err(r.corrupt(
            header_at,
            &format!("format {} (this rivernav reads {FORMAT})", header.format),
        ));
    }
    let mut samples = Vec::with_capacity(header.samples.len());
    for (i, meta) in header.samples.iter().enumerate() {
        let what = format!("sample {i} of {}", header.samples.len());
        let png_len = u32::from_le_bytes(r.array(&what)?) as usize;
        let png_at = r.at;
        let image = decode_png(r.take(png_len, &what)?)
            .map_err(|e| r.corrupt(png_at as u64, &format!("{what}: bad image: {e}")))?;
        let feature_bytes = header
            .feature_len
            .checked_mul(4)
            .ok_or_else(|| r.corrupt(header_at, "a feature length beyond any file"))?;
        let raw = r.take(feature_bytes, &what)?;
        let features = raw
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        samples.push(DataSample {
            meta: meta.clone(),
            image,
            features,
        });
    }
    if r.at != body_end {
        return Err(r.corrupt(r.at as u64, "unexpected bytes after the last sample"));
    }
    Ok(Chunk { header, samples })
}

/// Every committed chunk of iterations `0..=last` under `dir`, in (iteration, map) order as
/// listed in `maps`; a missing one is an error.
pub fn read_all(dir: &Path, last: u32, maps: &[String]) -> Result<Vec<Chunk>, DatasetError> {
    let mut out = Vec::new();
    for k in 0..=last {
        for m in maps {
            out.push(read_chunk(&chunk_path(dir, k, m))?);
        }
    }
    Ok(out)
}

/// Bounds-checked reading of a chunk's bytes.
struct Reader<'a> {
    path: &'a Path,
    bytes: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn take(&mut self, n: usize, what: &str) -> Result<&[u8], DatasetError> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.bytes.len());
        let Some(end) = end else {
            return Err(self.corrupt(
                self.bytes.len() as u64,
                &format!("truncated in {what} (file is {} bytes)", self.bytes.len()),
            ));
        };
        let out = &self.bytes[self.at..end];
        self.at = end;
        Ok(out)
    }

    fn array<const N: usize>(&mut self, what: &str) -> Result<[u8; N], DatasetError> {
        let b = self.take(N, what)?;
        Ok(b.try_into().expect("took N bytes"))
    }

    fn corrupt(&self, offset: impl TryInto<u64>, what: &str) -> DatasetError {
        DatasetError::Corrupt {
            path: self.path.to_path_buf(),
            offset: offset.try_into().unwrap_or(u64::MAX),
            what: what.to_string(),
        }
    }
}

/// A frame as PNG (lossless).
pub(super) fn encode_png(f: &Frame) -> std::io::Result<Vec<u8>> {
    use image::ImageEncoder;
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(&f.rgb, f.width, f.height, image::ExtendedColorType::Rgb8)
        .map_err(std::io::Error::other)?;
    Ok(out)
}

/// A 64×64 network input from its PNG; any other size is refused before it is decoded.
fn decode_png(bytes: &[u8]) -> Result<Frame, String> {
    let px = crate::camera::NETWORK_INPUT_PX;
    let mut reader =
        image::ImageReader::with_format(std::io::Cursor::new(bytes), image::ImageFormat::Png);
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(px);
    limits.max_image_height = Some(px);
    reader.limits(limits);
    let img = reader.decode().map_err(|e| e.to_string())?.to_rgb8();
    Ok(Frame {
        width: img.width(),
        height: img.height(),
        rgb: img.into_raw(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(i: u32, features: usize) -> DataSample {
        DataSample {
            meta: SampleMeta {
                pilot: "pilot11".into(),
                map: "map1".into(),
                iteration: 1,
                step: u64::from(i),
                t_s: i as f32 * 0.1,
                position: [i as f32, 2.0, 5.0],
                heading_deg: 10.0,
                flown_by: Control::Pilot,
                label_dps: -3.5,
                agent_dps: Some(20.0),
                respawned: false,
            },
            image: Frame {
                width: 64,
                height: 64,
                rgb: (0..64 * 64 * 3)
                    .map(|k| ((k as u32 * 7 + i) % 251) as u8)
                    .collect(),
            },
            features: (0..features).map(|k| k as f32 * 0.5 - i as f32).collect(),
        }
    }

    fn header(samples: &[DataSample], feature_len: usize) -> ChunkHeader {
        ChunkHeader {
            format: FORMAT,
            iteration: 1,
            map: "map1".into(),
            pilot: "pilot11".into(),
            controller: "ridge".into(),
            flights: vec![FlightMetrics::default()],
            timings: Timings::default(),
            feature_len,
            samples: samples.iter().map(|s| s.meta.clone()).collect(),
        }
    }

    #[test]
    fn a_chunk_reads_back_exactly() {
        let dir = tempfile::tempdir().unwrap();
        let path = chunk_path(dir.path(), 1, "map1");
        let samples: Vec<_> = (0..5).map(|i| sample(i, 12)).collect();
        write_chunk(&path, &header(&samples, 12), &samples).unwrap();
        assert!(!crate::files::partial_path(&path).exists());
        let chunk = read_chunk(&path).unwrap();
        assert_eq!(chunk.samples, samples);
        assert_eq!(chunk.header, header(&samples, 12));
    }

    #[test]
    fn truncated_and_altered_chunks_name_the_file_and_place() {
        let dir = tempfile::tempdir().unwrap();
        let path = chunk_path(dir.path(), 0, "map2");
        let samples: Vec<_> = (0..4).map(|i| sample(i, 3)).collect();
        write_chunk(&path, &header(&samples, 3), &samples).unwrap();
        let good = fs::read(&path).unwrap();

        for cut in [4, 12, 40, good.len() / 2, good.len() - 5] {
            fs::write(&path, &good[..cut]).unwrap();
            let err = read_chunk(&path).unwrap_err().to_string();
            assert!(
                err.contains("map2.rnds") && err.contains("truncated"),
                "{cut}: {err}"
            );
        }
        let mut altered = good.clone();
        let k = good.len() - 40;
        altered[k] ^= 0x55;
        fs::write(&path, &altered).unwrap();
        let err = read_chunk(&path).unwrap_err().to_string();
        assert!(err.contains("checksum mismatch"), "{err}");
        fs::write(&path, b"not a chunk at all, just some text").unwrap();
        let err = read_chunk(&path).unwrap_err().to_string();
        assert!(err.contains("magic"), "{err}");
    }

    #[test]
    fn a_crafted_header_with_a_valid_checksum_is_refused_not_trusted() {
        let dir = tempfile::tempdir().unwrap();
        let path = chunk_path(dir.path(), 0, "map3");
        let samples: Vec<_> = (0..1).map(|i| sample(i, 3)).collect();
        let mut h = header(&samples, 3);
        // A feature length whose byte count overflows, checksummed like a real chunk.
        h.feature_len = usize::MAX / 2;
        let json = serde_json::to_vec(&h).unwrap();
        let png = encode_png(&samples[0].image).unwrap();
        let mut bytes = MAGIC.to_vec();
        bytes.extend_from_slice(&(json.len() as u64).to_le_bytes());
        bytes.extend_from_slice(&json);
        bytes.extend_from_slice(&(png.len() as u32).to_le_bytes());
        bytes.extend_from_slice(&png);
        let hash = Sha256::digest(&bytes);
        bytes.extend_from_slice(&hash);
        fs::create_dir_all(path.parent().unwrap()).unwrap();
        fs::write(&path, &bytes).unwrap();
        let err = read_chunk(&path).unwrap_err().to_string();
        assert!(
            err.contains("map3.rnds") && err.contains("feature length"),
            "{err}"
        );
    }
}
