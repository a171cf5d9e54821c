//! The fuzz targets: each takes arbitrary bytes, hands them to one of rivernav's readers of
//! other people's files the way the command line does, and returns. A reader may refuse the
//! bytes with an error; it may not panic, hang or allocate without bound. The same
//! functions run under libFuzzer (`fuzz/`, `tools/fuzz.sh`) and over the kept corpora and
//! crashes in the test build (`tests/fuzz_inputs.rs`).

use std::path::PathBuf;
use std::str::FromStr;

use rivernav::dagger::read_chunk;
use rivernav::inspect::Recording;
use rivernav::mcap::{McapSource, decode_frame, to_controller_size};
use rivernav::nets::{BetaVae, MlpHead, Model, OnnxModel, ResNet8, RidgeFile, sidecar_path};
use rivernav::world::{MapSpec, resolve};
use sha2::{Digest, Sha256};

/// A fuzz target: bytes in, nothing out.
pub type Target = fn(&[u8]);

/// The targets by name, as `tools/fuzz.sh` and the corpus folders name them.
pub const TARGETS: [(&str, Target); 6] = [
    ("map_spec", map_spec),
    ("mcap", mcap),
    ("rrd", rrd),
    ("weights", weights),
    ("chunk", chunk),
    ("onnx", onnx),
];

/// A map name or spec as typed after `--map`: resolved, and when it resolves, written back
/// and parsed again to the same spec.
pub fn map_spec(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(spec) = resolve(text) {
        let again = MapSpec::from_str(&spec.to_string())
            .unwrap_or_else(|e| panic!("'{spec}' (from '{text}') does not parse again: {e}"));
        assert_eq!(again, spec, "'{text}' does not survive a round trip");
    }
}

/// An MCAP file given to `replay-mcap`: opened, its image topic chosen, and every message
/// of it decoded and brought to the controllers' frame size.
pub fn mcap(data: &[u8]) {
    let path = scratch("in.mcap", data);
    let Ok(source) = McapSource::open(&path) else {
        return;
    };
    let _ = source.image_topics();
    let Ok(topic) = source.choose(None) else {
        return;
    };
    let Ok(messages) = source.messages(&topic) else {
        return;
    };
    for message in messages {
        let Ok(message) = message else {
            break;
        };
        if let Ok(frame) = decode_frame(topic.kind, &message.data) {
            let _ = to_controller_size(frame);
        }
    }
}

/// A recording given to `compare`, `hotspots` or `export-mcap`: read, and every flight's
/// summary, metadata and recorded series looked up.
pub fn rrd(data: &[u8]) {
    let path = scratch("in.rrd", data);
    let Ok(recording) = Recording::read(&path) else {
        return;
    };
    let _ = (recording.rows_per_entity(), recording.timelines());
    for id in recording.flight_ids() {
        let _ = (recording.summary(&id), recording.flight_meta(&id));
    }
}

/// A weights file and its JSON sidecar, loaded as the network the first byte picks
/// (ResNet-8, β-VAE, MLP head, ridge). The bytes are: the pick, the sidecar's length (u16,
/// little-endian), the sidecar, the safetensors file.
pub fn weights(data: &[u8]) {
    let [pick, a, b, rest @ ..] = data else {
        return;
    };
    let split = usize::from(u16::from_le_bytes([*a, *b])).min(rest.len());
    let (sidecar, tensors) = rest.split_at(split);
    let path = scratch("in.safetensors", tensors);
    std::fs::write(sidecar_path(&path), sidecar).expect("scratch sidecar");
    match pick % 4 {
        0 => drop(Model::<ResNet8>::load(&path)),
        1 => drop(Model::<BetaVae>::load(&path)),
        2 => drop(Model::<MlpHead>::load(&path)),
        _ => drop(RidgeFile::load(&path)),
    }
}

/// A DAgger data-set chunk, read back. The bytes are the chunk's body: its SHA-256 is
/// appended as rivernav writes it, so that the reader's parsing behind the checksum is
/// explored (a crafted file can carry a right checksum too).
pub fn chunk(data: &[u8]) {
    let mut bytes = data.to_vec();
    bytes.extend_from_slice(&Sha256::digest(data));
    let path = scratch("in.chunk", &bytes);
    let _ = read_chunk(&path);
}

/// An ONNX model given as `--controller onnx:F.onnx`: loaded, checked against its contract
/// and run once, as `fly` does before it flies.
pub fn onnx(data: &[u8]) {
    let path = scratch("in.onnx", data);
    let _ = OnnxModel::load(&path);
}

/// `data` written to a file named `name` in a folder of this process and thread (the tests
/// run targets on several threads at once).
fn scratch(name: &str, data: &[u8]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "rivernav-fuzz-{}-{:?}",
        std::process::id(),
        std::thread::current().id()
    ));
    std::fs::create_dir_all(&dir).expect("scratch folder");
    let path = dir.join(name);
    std::fs::write(&path, data).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    path
}
