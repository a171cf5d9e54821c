//! MCAP out and in, as a user meets them: an exported flight reads back with the `mcap`
//! crate; replaying Foxglove and ROS 2 image streams gives the controller's own commands;
//! bad input gets a clear error (or a warning naming the frames skipped), never a panic.

mod common;

use common::rivernav;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use foxglove::McapWriteOptions;
use foxglove::messages::{CompressedImage, Log, RawImage};
use prost::Message as _;
use rivernav::inspect::Recording;
use rivernav::mcap::to_controller_size;
use rivernav::observation::Frame;
use rivernav::observation::Observation;
use rivernav::observation::synthetic_frames;
use rivernav::policy::ControllerKind;

/// `rivernav replay-mcap MCAP --controller straight --out OUT`.
fn replay_straight(mcap: &Path, out: &Path) -> (bool, String, String) {
    rivernav(&[
        "replay-mcap",
        s(mcap),
        "--controller",
        "straight",
        "--out",
        s(out),
    ])
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Files in `dir`, by name.
fn names(dir: &Path) -> Vec<String> {
    let mut n: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    n.sort();
    n
}

/// `n` distinct 320×240 frames (the benchmark's synthetic scenes, shifted).
fn frames(n: usize) -> Vec<Frame> {
    let base = synthetic_frames();
    (0..n)
        .map(|i| {
            let mut f = base[i % base.len()].clone();
            let shift = (i / base.len()) * 3 * 7;
            f.rgb.rotate_left(shift);
            f
        })
        .collect()
}

fn jpeg(frame: &Frame) -> Vec<u8> {
    rivernav::record::jpeg(frame).unwrap()
}

/// A JPEG of `frame` stretched to `w × h`.
fn jpeg_at(frame: &Frame, w: u32, h: u32) -> Vec<u8> {
    let img = image::RgbImage::from_raw(frame.width, frame.height, frame.rgb.clone()).unwrap();
    let big = image::imageops::resize(&img, w, h, image::imageops::FilterType::Triangle);
    jpeg(&Frame {
        width: w,
        height: h,
        rgb: big.into_raw(),
    })
}

/// What the controller commands on these encoded frames, decoded the way a reader would.
fn direct_commands(controller: &str, images: &[Vec<u8>]) -> Vec<f32> {
    let mut c = ControllerKind::parse(controller)
        .unwrap()
        .load(None)
        .unwrap()
        .controller;
    images
        .iter()
        .enumerate()
        .map(|(i, bytes)| {
            let rgb = image::load_from_memory(bytes).unwrap().into_rgb8();
            let frame = to_controller_size(Frame {
                width: rgb.width(),
                height: rgb.height(),
                rgb: rgb.into_raw(),
            });
            c.command(&Observation {
                t_s: i as f32 * 0.1,
                frame: Some(&frame),
            })
        })
        .collect()
}

/// The commands a replay recorded, by step.
fn recorded_commands(rrd: &Path, id: &str) -> Vec<(i64, f32)> {
    let rec = Recording::read(rrd).unwrap();
    rec.scalars(&format!("flights/{id}/yaw/agent"))
        .into_iter()
        .map(|(stamp, v)| (stamp.step, v as f32))
        .collect()
}

/// Writes an MCAP with the Foxglove SDK: `images` on `/cam` (10 Hz), a log message on `/log`,
/// in small chunks (so a cut file keeps whole chunks).
fn foxglove_mcap(path: &Path, images: &[(Vec<u8>, &str)]) {
    let ctx = foxglove::Context::new();
    let writer =
        foxglove::McapWriter::with_options(McapWriteOptions::new().chunk_size(Some(16 * 1024)))
            .context(&ctx)
            .create_new_buffered_file(path)
            .unwrap();
    let cam = ctx.channel_builder("/cam").build::<CompressedImage>();
    let log = ctx.channel_builder("/log").build::<Log>();
    log.log_with_time(
        &Log {
            message: "taking off".into(),
            ..Default::default()
        },
        1_000_000_000u64,
    );
    for (i, (data, format)) in images.iter().enumerate() {
        let msg = CompressedImage {
            timestamp: None,
            frame_id: "cam".into(),
            data: data.clone().into(),
            format: format.to_string(),
        };
        cam.log_with_time(&msg, 1_000_000_000u64 + i as u64 * 100_000_000);
    }
    writer.close().unwrap();
}

/// Appends a CDR string (u32 length with the NUL, bytes, NUL), aligned to 4 from the body.
fn cdr_string(buf: &mut Vec<u8>, s: &str) {
    cdr_align(buf);
    buf.extend(((s.len() + 1) as u32).to_le_bytes());
    buf.extend(s.as_bytes());
    buf.push(0);
}

fn cdr_align(buf: &mut Vec<u8>) {
    // The 4-byte encapsulation header does not count.
    while !(buf.len() - 4).is_multiple_of(4) {
        buf.push(0);
    }
}

/// A ROS 2 `sensor_msgs/msg/CompressedImage` in little-endian CDR, written by hand from the
/// message definition.
fn ros2_compressed_image(sec: i32, format: &str, data: &[u8]) -> Vec<u8> {
    let mut buf = vec![0x00, 0x01, 0x00, 0x00];
    buf.extend(sec.to_le_bytes());
    buf.extend(0u32.to_le_bytes());
    cdr_string(&mut buf, "camera_optical");
    cdr_string(&mut buf, format);
    cdr_align(&mut buf);
    buf.extend((data.len() as u32).to_le_bytes());
    buf.extend(data);
    buf
}

/// A ROS 2 `sensor_msgs/msg/Image` of `frame` in bgr8, rows padded to `step` bytes.
fn ros2_bgr8_image(frame: &Frame, step: u32) -> Vec<u8> {
    let mut buf = vec![0x00, 0x01, 0x00, 0x00];
    buf.extend(0i32.to_le_bytes());
    buf.extend(0u32.to_le_bytes());
    cdr_string(&mut buf, "camera_optical");
    cdr_align(&mut buf);
    buf.extend(frame.height.to_le_bytes());
    buf.extend(frame.width.to_le_bytes());
    cdr_string(&mut buf, "bgr8");
    buf.push(0); // is_bigendian
    cdr_align(&mut buf);
    buf.extend(step.to_le_bytes());
    let mut data = Vec::new();
    for row in frame.rgb.chunks_exact(frame.width as usize * 3) {
        data.extend(row.chunks_exact(3).flat_map(|p| [p[2], p[1], p[0]]));
        data.resize(data.len() + (step - frame.width * 3) as usize, 0xAB);
    }
    buf.extend((data.len() as u32).to_le_bytes());
    buf.extend(data);
    buf
}

/// Writes a ROS 2 style MCAP (`ros2msg` schemas, `cdr` messages) with the `mcap` crate.
fn ros2_mcap(path: &Path, schema_name: &str, topic: &str, messages: &[Vec<u8>]) {
    let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut w = mcap::Writer::new(file).unwrap();
    // The message definition is documentation here: CDR readers go by the schema's name.
    let schema = w
        .add_schema(schema_name, "ros2msg", b"std_msgs/Header header\n...")
        .unwrap();
    let channel = w
        .add_channel(schema, topic, "cdr", &BTreeMap::new())
        .unwrap();
    for (i, data) in messages.iter().enumerate() {
        let t = 5_000_000_000 + i as u64 * 50_000_000;
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: channel,
                sequence: i as u32,
                log_time: t,
                publish_time: t,
            },
            data,
        )
        .unwrap();
    }
    w.finish().unwrap();
}

#[test]
fn an_exported_flight_reads_back_with_foxglove_schemas_and_all_its_messages() {
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("f.rrd");
    let (ok, _, err) = rivernav(&[
        "fly",
        "--map",
        "easy:len=100",
        "--start",
        "90",
        "--controller",
        "vae",
        "--pilot",
        "expert",
        "--record",
        s(&rrd),
    ]);
    assert!(ok, "{err}");
    let out = dir.path().join("f.mcap");
    let (ok, stdout, err) = rivernav(&["export-mcap", s(&rrd), "--out", s(&out)]);
    assert!(ok, "{err}");
    assert!(stdout.contains("/camera"), "{stdout}");
    assert_eq!(names(dir.path()), ["f.mcap", "f.rrd"], "no .partial left");

    let bytes = std::fs::read(&out).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary");
    let counts = &summary
        .stats
        .as_ref()
        .expect("statistics")
        .channel_message_counts;
    let by_topic: BTreeMap<String, (String, String, u64)> = summary
        .channels
        .values()
        .map(|c| {
            let schema = c.schema.as_ref().expect("a schema");
            (
                c.topic.clone(),
                (
                    schema.name.clone(),
                    c.message_encoding.clone(),
                    counts.get(&c.id).copied().unwrap_or(0),
                ),
            )
        })
        .collect();

    let rec = Recording::read(&rrd).unwrap();
    let e = |leaf: &str| format!("flights/vae/{leaf}");
    let frames = rec.encoded_images(&e("camera/frame")).len() as u64;
    let steps = rec.scalars(&e("yaw/executed")).len() as u64;
    let events = rec.text_log(&e("events")).len() as u64;
    assert!(
        frames > 10 && steps == frames,
        "{frames} frames, {steps} steps"
    );
    assert!(events >= 1, "the flight ends with an event");
    let expect = [
        ("/camera", "foxglove.CompressedImage", frames),
        ("/camera/attention", "foxglove.CompressedImage", frames),
        ("/network/input", "foxglove.CompressedImage", frames),
        (
            "/network/reconstruction",
            "foxglove.CompressedImage",
            frames,
        ),
        ("/tf", "foxglove.FrameTransform", steps),
        ("/uav/pose", "foxglove.PoseInFrame", steps),
        ("/events", "foxglove.Log", events),
        ("/yaw", "yawrates.YawRates", steps),
    ];
    assert_eq!(by_topic.len(), expect.len(), "{by_topic:?}");
    for (topic, schema, n) in expect {
        let (got_schema, encoding, got) = &by_topic[topic];
        assert_eq!(
            (got_schema.as_str(), encoding.as_str(), *got),
            (schema, "protobuf", n),
            "{topic}"
        );
    }

    // The frames are the recording's JPEGs, and the pose starts where the flight did.
    let first_frame = rec.encoded_images(&e("camera/frame"))[0].1.clone();
    let first_uav = rec.points2d(&e("uav"))[0].1;
    let (_, first_level, first_event) = rec.text_log(&e("events"))[0].clone();
    let mut saw_frame = false;
    let mut saw_pose = false;
    let mut saw_event = false;
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        match m.channel.topic.as_str() {
            "/camera" if !saw_frame => {
                let img = CompressedImage::decode(&m.data[..]).unwrap();
                assert_eq!(img.format, "jpeg");
                assert_eq!(&img.data[..], &first_frame[..]);
                saw_frame = true;
            }
            "/uav/pose" if !saw_pose => {
                let p = foxglove::messages::PoseInFrame::decode(&m.data[..]).unwrap();
                let pos = p.pose.unwrap().position.unwrap();
                assert_eq!(p.frame_id, "world");
                assert!((pos.x - f64::from(first_uav[0])).abs() < 1e-4);
                assert!((pos.y + f64::from(first_uav[1])).abs() < 1e-4, "y is north");
                assert!((pos.z - 5.0).abs() < 1e-6, "the flight height");
                saw_pose = true;
            }
            "/events" if !saw_event => {
                let log = Log::decode(&m.data[..]).unwrap();
                assert_eq!(log.message, first_event);
                let level = match first_level.as_str() {
                    "ERROR" => foxglove::messages::log::Level::Error,
                    "WARN" => foxglove::messages::log::Level::Warning,
                    _ => foxglove::messages::log::Level::Info,
                };
                assert_eq!(log.level, level as i32, "{first_level}");
                saw_event = true;
            }
            _ => {}
        }
    }
    assert!(saw_frame && saw_pose && saw_event);
}

#[test]
fn replaying_foxglove_frames_gives_the_controllers_own_commands() {
    let dir = tempfile::tempdir().unwrap();
    let images: Vec<Vec<u8>> = frames(24).iter().map(jpeg).collect();
    let mcap = dir.path().join("cam.mcap");
    foxglove_mcap(
        &mcap,
        &images
            .iter()
            .map(|d| (d.clone(), "jpeg"))
            .collect::<Vec<_>>(),
    );
    let out = dir.path().join("replay.rrd");
    let (ok, stdout, err) = rivernav(&[
        "replay-mcap",
        s(&mcap),
        "--controller",
        "vae",
        "--out",
        s(&out),
    ]);
    assert!(ok, "{err}");
    assert!(stdout.contains("24 frames"), "{stdout}");
    assert!(!err.contains("warning"), "{err}");
    let recorded = recorded_commands(&out, "vae");
    let direct = direct_commands("vae", &images);
    assert!(direct.windows(2).any(|w| w[0] != w[1]), "{direct:?}");
    assert_eq!(
        recorded,
        direct
            .iter()
            .enumerate()
            .map(|(i, &c)| (i as i64, c))
            .collect::<Vec<_>>()
    );
    // Laid out like a flight: frames, Grad-CAM, reconstruction.
    let rec = Recording::read(&out).unwrap();
    assert!(rec.has_blueprint);
    let rows = rec.rows_per_entity();
    for leaf in [
        "camera/frame",
        "camera/attention",
        "network/reconstruction",
        "meta",
        "summary",
    ] {
        assert!(
            rows.contains_key(&format!("/flights/vae/{leaf}")),
            "missing {leaf}: {:?}",
            rows.keys().collect::<Vec<_>>()
        );
    }
    assert_eq!(rec.encoded_images("flights/vae/camera/frame").len(), 24);
    assert_eq!(names(dir.path()), ["cam.mcap", "replay.rrd"]);
}

#[test]
fn replaying_ros2_compressed_images_resizes_them_and_gives_the_controllers_own_commands() {
    let dir = tempfile::tempdir().unwrap();
    // 480×360 frames: replayed at the controllers' 320×240.
    let images: Vec<Vec<u8>> = frames(16).iter().map(|f| jpeg_at(f, 480, 360)).collect();
    let messages: Vec<Vec<u8>> = images
        .iter()
        .enumerate()
        .map(|(i, d)| ros2_compressed_image(i as i32, "rgb8; jpeg compressed bgr8", d))
        .collect();
    let mcap = dir.path().join("ros.mcap");
    ros2_mcap(
        &mcap,
        "sensor_msgs/msg/CompressedImage",
        "/camera/image_raw/compressed",
        &messages,
    );
    let out = dir.path().join("replay.rrd");
    let (ok, stdout, err) = rivernav(&[
        "replay-mcap",
        s(&mcap),
        "--controller",
        "e2e",
        "--topic",
        "/camera/image_raw/compressed",
        "--out",
        s(&out),
    ]);
    assert!(ok, "{err}");
    assert!(stdout.contains("resized from 480×360"), "{stdout}");
    let recorded = recorded_commands(&out, "e2e");
    let direct = direct_commands("e2e", &images);
    assert_eq!(recorded.len(), 16);
    for ((step, got), (i, want)) in recorded.iter().zip(direct.iter().enumerate()) {
        assert_eq!((*step, *got), (i as i64, *want));
    }
}

#[test]
fn ros2_raw_bgr8_images_with_padded_rows_replay_as_the_same_pixels() {
    let dir = tempfile::tempdir().unwrap();
    let originals = frames(8);
    let messages: Vec<Vec<u8>> = originals
        .iter()
        .map(|f| ros2_bgr8_image(f, f.width * 3 + 8))
        .collect();
    let mcap = dir.path().join("raw.mcap");
    ros2_mcap(
        &mcap,
        "sensor_msgs/msg/Image",
        "/camera/image_raw",
        &messages,
    );
    let out = dir.path().join("replay.rrd");
    let (ok, _, err) = rivernav(&[
        "replay-mcap",
        s(&mcap),
        "--controller",
        "ridge",
        "--out",
        s(&out),
    ]);
    assert!(ok, "{err}");
    let mut c = ControllerKind::Ridge.load(None).unwrap().controller;
    let direct: Vec<(i64, f32)> = originals
        .iter()
        .enumerate()
        .map(|(i, f)| {
            let obs = Observation {
                t_s: 0.0,
                frame: Some(f),
            };
            (i as i64, c.command(&obs))
        })
        .collect();
    assert!(direct.windows(2).any(|w| w[0].1 != w[1].1), "{direct:?}");
    assert_eq!(recorded_commands(&out, "ridge"), direct);
}

#[test]
fn frames_in_an_unexpected_encoding_are_skipped_and_named() {
    let dir = tempfile::tempdir().unwrap();
    let good = frames(6);
    let mcap = dir.path().join("raw.mcap");
    {
        let ctx = foxglove::Context::new();
        let writer = foxglove::McapWriter::new()
            .context(&ctx)
            .create_new_buffered_file(&mcap)
            .unwrap();
        let cam = ctx.channel_builder("/raw").build::<RawImage>();
        for (i, f) in good.iter().enumerate() {
            // Frames 2 and 4 come in an encoding rivernav does not read.
            let encoding = if i == 2 || i == 4 {
                "bayer_rggb8"
            } else {
                "rgb8"
            };
            cam.log_with_time(
                &RawImage {
                    width: f.width,
                    height: f.height,
                    encoding: encoding.into(),
                    step: f.width * 3,
                    data: f.rgb.clone().into(),
                    ..Default::default()
                },
                i as u64 * 100_000_000,
            );
        }
        writer.close().unwrap();
    }
    let out = dir.path().join("r.rrd");
    let (ok, _, err) = replay_straight(&mcap, &out);
    assert!(ok, "{err}");
    for needle in [
        "warning",
        "skipped 2 of 6",
        "frame 2",
        "frame 4",
        "bayer_rggb8",
    ] {
        assert!(err.contains(needle), "{err:?} should mention {needle:?}");
    }
    let steps: Vec<i64> = recorded_commands(&out, "straight")
        .iter()
        .map(|(k, _)| *k)
        .collect();
    assert_eq!(steps, [0, 1, 3, 5]);

    // Nothing readable at all is an error, and leaves no file.
    let webp = dir.path().join("webp.mcap");
    foxglove_mcap(&webp, &vec![(b"RIFF....WEBPVP8 ".to_vec(), "webp"); 3]);
    let out = dir.path().join("none.rrd");
    let (ok, _, err) = replay_straight(&webp, &out);
    assert!(!ok);
    for needle in [s(&webp), "no frame of topic '/cam'", "webp", "jpeg and png"] {
        assert!(err.contains(needle), "{err:?} should mention {needle:?}");
    }
    assert!(!names(dir.path()).iter().any(|n| n.starts_with("none")));
}

#[test]
fn topics_are_chosen_or_refused_with_the_image_topics_listed() {
    let dir = tempfile::tempdir().unwrap();
    let mcap = dir.path().join("cam.mcap");
    foxglove_mcap(&mcap, &[(jpeg(&frames(1)[0]), "jpeg")]);
    let out = dir.path().join("out.rrd");
    let replay = |extra: &[&str]| {
        let mut args = vec![
            "replay-mcap",
            s(&mcap),
            "--controller",
            "straight",
            "--out",
            s(&out),
        ];
        args.extend_from_slice(extra);
        rivernav(&args)
    };
    let (ok, _, err) = replay(&["--topic", "/nope"]);
    assert!(!ok);
    for needle in [s(&mcap), "no topic '/nope'", "/cam (1 messages)"] {
        assert!(err.contains(needle), "{err:?} should mention {needle:?}");
    }
    let (ok, _, err) = replay(&["--topic", "/log"]);
    assert!(!ok);
    for needle in ["'/log'", "foxglove.Log", "/cam"] {
        assert!(err.contains(needle), "{err:?} should mention {needle:?}");
    }
    assert!(!out.exists());

    // Two image topics and no --topic: asked to choose.
    let two = dir.path().join("two.mcap");
    {
        let ctx = foxglove::Context::new();
        let writer = foxglove::McapWriter::new()
            .context(&ctx)
            .create_new_buffered_file(&two)
            .unwrap();
        for topic in ["/left", "/right"] {
            ctx.channel_builder(topic)
                .build::<CompressedImage>()
                .log_with_time(&CompressedImage::default(), 0u64);
        }
        writer.close().unwrap();
    }
    let (ok, _, err) = replay_straight(&two, &out);
    assert!(!ok);
    for needle in ["several image topics", "/left", "/right", "--topic"] {
        assert!(err.contains(needle), "{err:?} should mention {needle:?}");
    }

    // No image topic at all.
    let logs = dir.path().join("logs.mcap");
    {
        let ctx = foxglove::Context::new();
        let writer = foxglove::McapWriter::new()
            .context(&ctx)
            .create_new_buffered_file(&logs)
            .unwrap();
        ctx.channel_builder("/rosout")
            .build::<Log>()
            .log_with_time(&Log::default(), 0u64);
        writer.close().unwrap();
    }
    let (ok, _, err) = replay_straight(&logs, &out);
    assert!(!ok);
    for needle in [
        s(&logs),
        "no image topic",
        "/rosout (foxglove.Log, protobuf)",
    ] {
        assert!(err.contains(needle), "{err:?} should mention {needle:?}");
    }
    assert!(!out.exists());
}

#[test]
fn cut_and_corrupt_files_are_replayed_up_to_the_cut_or_refused() {
    let dir = tempfile::tempdir().unwrap();
    let images: Vec<(Vec<u8>, &str)> = frames(30).iter().map(|f| (jpeg(f), "jpeg")).collect();
    let full = dir.path().join("full.mcap");
    foxglove_mcap(&full, &images);
    let bytes = std::fs::read(&full).unwrap();

    // Cut in the middle: the whole chunks before the cut are replayed, with a warning.
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 6 / 10]).unwrap();
    let out = dir.path().join("cut.rrd");
    let (ok, _, err) = replay_straight(&cut, &out);
    assert!(ok, "{err}");
    assert!(
        err.contains("warning") && err.contains(s(&cut)) && err.contains("cut short"),
        "{err}"
    );
    let replayed = recorded_commands(&out, "straight").len();
    assert!((1..30).contains(&replayed), "{replayed} frames");

    let refused = |path: &PathBuf, needles: &[&str]| {
        let out = dir.path().join("refused.rrd");
        let (ok, _, err) = rivernav(&[
            "replay-mcap",
            s(path),
            "--controller",
            "straight",
            "--out",
            s(&out),
        ]);
        assert!(!ok, "{path:?} should be refused");
        assert!(err.contains(s(path)), "{err:?} should name the file");
        for n in needles {
            assert!(err.contains(n), "{err:?} should mention {n:?}");
        }
        assert!(!err.contains("panicked"), "{err}");
        assert!(!names(dir.path()).iter().any(|n| n.starts_with("refused")));
    };
    // Cut before its first whole chunk.
    let stub = dir.path().join("stub.mcap");
    std::fs::write(&stub, &bytes[..40]).unwrap();
    refused(&stub, &["not a readable MCAP file"]);
    // Not MCAP at all; MCAP magic then garbage; missing; empty.
    let garbage = dir.path().join("garbage.mcap");
    std::fs::write(&garbage, b"this is not an mcap file at all").unwrap();
    refused(&garbage, &["not a readable MCAP file", "magic"]);
    let scrambled = dir.path().join("scrambled.mcap");
    let mut junk = bytes[..8].to_vec();
    junk.extend((0..4000u32).map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8));
    std::fs::write(&scrambled, &junk).unwrap();
    refused(&scrambled, &["not a readable MCAP file"]);
    refused(&dir.path().join("missing.mcap"), &["cannot read"]);
    let empty = dir.path().join("empty.mcap");
    std::fs::write(&empty, b"").unwrap();
    refused(&empty, &["not a readable MCAP file"]);
    // A chunk that claims 4 GB once decompressed: refused before anything that size is held.
    let huge = dir.path().join("huge.mcap");
    std::fs::write(&huge, chunk_claiming(4 << 30)).unwrap();
    refused(
        &huge,
        &["not a readable MCAP file", "exceeds limit", "4294967296"],
    );
}

/// An MCAP file whose one zstd chunk claims `uncompressed` bytes.
fn chunk_claiming(uncompressed: u64) -> Vec<u8> {
    fn string(body: &mut Vec<u8>, s: &str) {
        body.extend((s.len() as u32).to_le_bytes());
        body.extend(s.as_bytes());
    }
    fn record(out: &mut Vec<u8>, opcode: u8, body: &[u8]) {
        out.push(opcode);
        out.extend((body.len() as u64).to_le_bytes());
        out.extend(body);
    }
    let mut out = mcap::MAGIC.to_vec();
    let mut header = Vec::new();
    string(&mut header, "");
    string(&mut header, "crafted");
    record(&mut out, 0x01, &header);
    let mut chunk = Vec::new();
    chunk.extend(0u64.to_le_bytes());
    chunk.extend(1u64.to_le_bytes());
    chunk.extend(uncompressed.to_le_bytes());
    // A CRC, so the chunk is checked whole (and its size first) before its messages.
    chunk.extend(1u32.to_le_bytes());
    string(&mut chunk, "zstd");
    chunk.extend(16u64.to_le_bytes());
    chunk.extend([0x28, 0xb5, 0x2f, 0xfd].iter().chain([0u8; 12].iter()));
    record(&mut out, 0x06, &chunk);
    out
}

#[test]
fn exporting_what_is_not_a_flight_recording_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let garbage = dir.path().join("g.rrd");
    std::fs::write(&garbage, b"not a recording").unwrap();
    let out = dir.path().join("g.mcap");
    let (ok, _, err) = rivernav(&["export-mcap", s(&garbage), "--out", s(&out)]);
    assert!(!ok);
    assert!(err.contains(s(&garbage)), "{err}");
    let missing = dir.path().join("missing.rrd");
    let (ok, _, err) = rivernav(&["export-mcap", s(&missing), "--out", s(&out)]);
    assert!(!ok);
    assert!(err.contains(s(&missing)), "{err}");
    assert_eq!(names(dir.path()), ["g.rrd"]);
}

/// A PNG whose header claims `width × height` RGB pixels, with almost no data behind it.
fn png_claiming(width: u32, height: u32) -> Vec<u8> {
    fn crc32(bytes: &[u8]) -> u32 {
        let mut c = !0u32;
        for &b in bytes {
            c ^= u32::from(b);
            for _ in 0..8 {
                c = if c & 1 != 0 {
                    0xedb8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
            }
        }
        !c
    }
    let chunk = |kind: &[u8], data: &[u8]| {
        let mut out = (data.len() as u32).to_be_bytes().to_vec();
        let mut body = kind.to_vec();
        body.extend_from_slice(data);
        out.extend_from_slice(&body);
        out.extend_from_slice(&crc32(&body).to_be_bytes());
        out
    };
    let mut ihdr = width.to_be_bytes().to_vec();
    ihdr.extend_from_slice(&height.to_be_bytes());
    ihdr.extend_from_slice(&[8, 2, 0, 0, 0]);
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.extend(chunk(b"IHDR", &ihdr));
    png.extend(chunk(
        b"IDAT",
        &[0x78, 0x9c, 0x03, 0x00, 0x00, 0x00, 0x00, 0x01],
    ));
    png.extend(chunk(b"IEND", &[]));
    png
}

#[test]
fn a_frame_claiming_100k_by_100k_pixels_is_skipped_without_allocating_them() {
    let dir = tempfile::tempdir().unwrap();
    let good = frames(3);
    let mut images: Vec<(Vec<u8>, &str)> = good.iter().map(|f| (jpeg(f), "jpeg")).collect();
    // 30 GB of pixels, claimed: decoding must refuse it within the image limits.
    images.insert(1, (png_claiming(100_000, 100_000), "png"));
    let mcap = dir.path().join("huge.mcap");
    foxglove_mcap(&mcap, &images);
    let out = dir.path().join("h.rrd");
    let (ok, _, err) = replay_straight(&mcap, &out);
    assert!(ok, "{err}");
    for needle in ["skipped 1 of 4", "frame 1", "png", "limit"] {
        assert!(err.contains(needle), "{err:?} should mention {needle:?}");
    }
    assert_eq!(recorded_commands(&out, "straight").len(), 3);
}
