//! Users' own controllers as ONNX: rivernav's networks exported and flown back as `onnx:`
//! give the built-in commands; a model with its own contract is fed as it says; broken
//! models and contracts are refused with the model, the tensor and what was expected.

mod common;

use common::{python_with, rivernav};

use std::path::{Path, PathBuf};
use std::process::Command;

use prost::Message as _;
use rivernav::camera::downsample;
use rivernav::nets::{OCCLUSION_GRID, write_onnx};
use rivernav::observation::{Observation, synthetic_frames};
use rivernav::policy::{ControllerError, ControllerKind, ControllerSpec, network_as_onnx};
use tract_onnx::pb::{
    self, AttributeProto, GraphProto, ModelProto, NodeProto, OperatorSetIdProto,
    StringStringEntryProto, TensorProto, TensorShapeProto, TypeProto, ValueInfoProto,
};

fn onnx(path: &Path) -> ControllerSpec {
    ControllerSpec {
        kind: ControllerKind::Onnx,
        weights: Some(path.to_path_buf()),
    }
}

fn commands(spec: &ControllerSpec) -> Vec<f32> {
    let mut c = spec.load().unwrap().controller;
    synthetic_frames()
        .iter()
        .map(|f| {
            c.command(&Observation {
                t_s: 0.0,
                frame: Some(f),
            })
        })
        .collect()
}

#[test]
fn exported_networks_flown_as_onnx_command_what_the_built_in_controllers_do() {
    let dir = tempfile::tempdir().unwrap();
    for kind in [ControllerKind::E2e, ControllerKind::Vae] {
        let path = dir.path().join(format!("{}.onnx", kind.name()));
        write_onnx(&network_as_onnx(kind, None).unwrap(), &path).unwrap();
        let built_in = commands(&ControllerSpec::shipped(kind));
        let exported = commands(&onnx(&path));
        for (a, b) in built_in.iter().zip(&exported) {
            assert!(
                (a - b).abs() < 1e-3,
                "{kind:?}: {built_in:?} against {exported:?}"
            );
        }
        assert!(built_in.iter().any(|c| c.abs() > 0.1), "{built_in:?}");
        // Explained by occlusion, on the paper's window grid, scaled to [0, 1].
        let mut c = onnx(&path).load().unwrap().controller;
        let frames = synthetic_frames();
        c.command(&Observation {
            t_s: 0.0,
            frame: Some(&frames[3]),
        });
        let e = c.explain().unwrap();
        let map = e.attention.unwrap();
        assert_eq!((map.width, map.height), OCCLUSION_GRID);
        let max = map.values.iter().copied().fold(0.0f32, f32::max);
        assert!((max - 1.0).abs() < 1e-6, "{:?}", map.values);
        assert!(map.values.iter().all(|v| (0.0..=1.0).contains(v)));
        assert_eq!(e.input.map(|f| (f.width, f.height)), Some((64, 64)));
        assert_eq!(
            c.views().attention.map(|a| a.contains("occlusion")),
            Some(true)
        );
    }
    let err = network_as_onnx(ControllerKind::Ridge, None).err().unwrap();
    assert!(err.to_string().contains("use e2e or vae"), "{err}");
}

/// A float tensor's declared type.
fn tensor_type(name: &str, dims: &[i64]) -> ValueInfoProto {
    use pb::tensor_shape_proto::{Dimension, dimension::Value};
    ValueInfoProto {
        name: name.into(),
        r#type: Some(TypeProto {
            value: Some(pb::type_proto::Value::TensorType(pb::type_proto::Tensor {
                elem_type: 1,
                shape: Some(TensorShapeProto {
                    dim: dims
                        .iter()
                        .map(|&d| Dimension {
                            value: Some(if d < 0 {
                                Value::DimParam("N".into())
                            } else {
                                Value::DimValue(d)
                            }),
                            ..Dimension::default()
                        })
                        .collect(),
                }),
            })),
            ..TypeProto::default()
        }),
        ..ValueInfoProto::default()
    }
}

fn node(op: &str, inputs: &[&str], output: &str, attribute: Vec<AttributeProto>) -> NodeProto {
    NodeProto {
        op_type: op.into(),
        input: inputs.iter().map(|s| s.to_string()).collect(),
        output: vec![output.into()],
        attribute,
        ..NodeProto::default()
    }
}

fn floats(name: &str, dims: &[i64], values: &[f32]) -> TensorProto {
    TensorProto {
        name: name.into(),
        dims: dims.to_vec(),
        data_type: 1,
        float_data: values.to_vec(),
        ..TensorProto::default()
    }
}

fn model(graph: GraphProto, contract: Option<&str>) -> ModelProto {
    ModelProto {
        ir_version: 8,
        opset_import: vec![OperatorSetIdProto {
            domain: String::new(),
            version: 17,
        }],
        producer_name: "a user's script".into(),
        graph: Some(graph),
        metadata_props: contract
            .map(|c| StringStringEntryProto {
                key: "rivernav.contract".into(),
                value: c.into(),
            })
            .into_iter()
            .collect(),
        ..ModelProto::default()
    }
}

/// `examples/onnx/make_policy.py` built here: tanh of the lower right half's green minus the
/// lower left half's, on 64×48 NHWC BGR bytes.
fn green_bank(h: usize, w: usize) -> (ModelProto, Vec<f32>) {
    let mut weights = vec![0.0f32; h * w * 3];
    for y in h / 2..h {
        for x in 0..w {
            weights[(y * w + x) * 3 + 1] =
                if x < w / 2 { -1.0 } else { 1.0 } / ((h / 2) * (w / 2)) as f32 / 40.0;
        }
    }
    let graph = GraphProto {
        name: "green_bank".into(),
        node: vec![
            node("Mul", &["image", "w"], "weighted", vec![]),
            node(
                "ReduceSum",
                &["weighted", "axes"],
                "sum",
                vec![AttributeProto {
                    name: "keepdims".into(),
                    r#type: 2,
                    i: 1,
                    ..AttributeProto::default()
                }],
            ),
            node(
                "Flatten",
                &["sum"],
                "flat",
                vec![AttributeProto {
                    name: "axis".into(),
                    r#type: 2,
                    i: 1,
                    ..AttributeProto::default()
                }],
            ),
            node("Tanh", &["flat"], "turn", vec![]),
        ],
        initializer: vec![
            floats("w", &[1, h as i64, w as i64, 3], &weights),
            TensorProto {
                name: "axes".into(),
                dims: vec![3],
                data_type: 7,
                int64_data: vec![1, 2, 3],
                ..TensorProto::default()
            },
        ],
        input: vec![tensor_type("image", &[-1, h as i64, w as i64, 3])],
        output: vec![tensor_type("turn", &[-1, 1])],
        ..GraphProto::default()
    };
    let contract = format!(
        r#"{{"input": {{"width": {w}, "height": {h}, "layout": "NHWC", "colour": "BGR", "scale": "byte"}}, "output": {{"units": "normalised"}}}}"#
    );
    (model(graph, Some(&contract)), weights)
}

fn save(dir: &Path, name: &str, m: &ModelProto) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, m.encode_to_vec()).unwrap();
    path
}

#[test]
fn a_users_model_is_fed_as_its_contract_says() {
    let dir = tempfile::tempdir().unwrap();
    let (m, weights) = green_bank(48, 64);
    let path = save(dir.path(), "green_bank.onnx", &m);
    let got = commands(&onnx(&path));
    let want: Vec<f32> = synthetic_frames()
        .iter()
        .map(|f| {
            let small = downsample(f, 64, 48);
            let mut sum = 0.0f32;
            for p in 0..64 * 48 {
                for ch in 0..3 {
                    // BGR: the model's channel `ch` is the frame's 2 - ch.
                    sum += weights[p * 3 + ch] * f32::from(small.rgb[p * 3 + 2 - ch]);
                }
            }
            (sum.tanh() * 45.0).clamp(-45.0, 45.0)
        })
        .collect();
    for (a, b) in got.iter().zip(&want) {
        assert!((a - b).abs() < 1e-3, "{got:?} against {want:?}");
    }
    assert_eq!(onnx(&path).id(), "green_bank");
}

fn ints(name: &str, values: &[i64]) -> AttributeProto {
    AttributeProto {
        name: name.into(),
        r#type: 7,
        ints: values.to_vec(),
        ..AttributeProto::default()
    }
}

/// A small user's network on 32×32 NHWC frames: transpose, a strided convolution with a
/// batch norm and ReLU, a 2×2 max-pool, a residual 1×1 convolution, global average
/// pooling, a fully connected layer and tanh. With `max`, an elementwise `Max(y, y)` (the
/// identity, but an op the packed kernels do not run) precedes the tanh.
fn small_convnet(max: bool) -> ModelProto {
    let seeded = |n: usize, k: usize| -> Vec<f32> {
        (0..n)
            .map(|i| ((i * 37 + k * 11) % 17) as f32 / 17.0 - 0.45)
            .collect()
    };
    let mut nodes = vec![
        node(
            "Transpose",
            &["image"],
            "nchw",
            vec![ints("perm", &[0, 3, 1, 2])],
        ),
        node(
            "Conv",
            &["nchw", "k1", "b1"],
            "c1",
            vec![
                ints("kernel_shape", &[3, 3]),
                ints("strides", &[2, 2]),
                ints("pads", &[1, 1, 1, 1]),
            ],
        ),
        node(
            "BatchNormalization",
            &["c1", "g", "beta", "mean", "var"],
            "n1",
            vec![],
        ),
        node("Relu", &["n1"], "r1", vec![]),
        node(
            "MaxPool",
            &["r1"],
            "p1",
            vec![ints("kernel_shape", &[2, 2]), ints("strides", &[2, 2])],
        ),
        node("Conv", &["p1", "k2", "b2"], "c2", vec![]),
        node("Add", &["c2", "p1"], "res", vec![]),
        node("GlobalAveragePool", &["res"], "gap", vec![]),
        node("Flatten", &["gap"], "flat", vec![]),
        node("Gemm", &["flat", "fc", "fcb"], "y", vec![]),
    ];
    if max {
        nodes.push(node("Max", &["y", "y"], "ym", vec![]));
    }
    nodes.push(node(
        "Tanh",
        &[if max { "ym" } else { "y" }],
        "turn",
        vec![],
    ));
    let graph = GraphProto {
        name: "small_convnet".into(),
        node: nodes,
        initializer: vec![
            floats("k1", &[4, 3, 3, 3], &seeded(108, 1)),
            floats("b1", &[4], &seeded(4, 2)),
            floats("g", &[4], &[1.0, 0.5, 2.0, 1.5]),
            floats("beta", &[4], &seeded(4, 3)),
            floats("mean", &[4], &seeded(4, 4)),
            floats("var", &[4], &[0.5, 1.0, 2.0, 0.25]),
            floats("k2", &[4, 4, 1, 1], &seeded(16, 5)),
            floats("b2", &[4], &seeded(4, 6)),
            floats("fc", &[4, 1], &[0.8, -0.6, 0.4, -0.2]),
            floats("fcb", &[1], &[0.05]),
        ],
        input: vec![tensor_type("image", &[1, 32, 32, 3])],
        output: vec![tensor_type("turn", &[1, 1])],
        ..GraphProto::default()
    };
    let contract = r#"{"input": {"width": 32, "height": 32, "layout": "NHWC"}, "output": {"units": "normalised"}}"#;
    model(graph, Some(contract))
}

#[test]
fn common_layers_run_on_the_packed_kernels_and_give_what_tract_gives() {
    use rivernav::nets::{OnnxModel, OnnxRuntime};
    let dir = tempfile::tempdir().unwrap();
    let packed = save(dir.path(), "packed.onnx", &small_convnet(false));
    let tract = save(dir.path(), "tract.onnx", &small_convnet(true));
    let on_packed = OnnxModel::load(&packed).unwrap();
    assert_eq!(on_packed.runtime, OnnxRuntime::Packed);
    let on_tract = OnnxModel::load(&tract).unwrap();
    match &on_tract.runtime {
        OnnxRuntime::Tract(why) => assert!(why.contains("Max"), "{why}"),
        other => panic!("{other:?}"),
    }
    let (a, b) = (commands(&onnx(&packed)), commands(&onnx(&tract)));
    for (a, b) in a.iter().zip(&b) {
        assert!((a - b).abs() < 1e-4, "{a} against {b}");
    }
    assert!(a.iter().any(|c| c.abs() > 0.5), "{a:?}");
    // rivernav's own networks, exported, run on the packed kernels too.
    for kind in [ControllerKind::E2e, ControllerKind::Vae] {
        let path = dir.path().join(format!("{}.onnx", kind.name()));
        write_onnx(&network_as_onnx(kind, None).unwrap(), &path).unwrap();
        assert_eq!(OnnxModel::load(&path).unwrap().runtime, OnnxRuntime::Packed);
    }
}

fn refused(path: &Path, needles: &[&str]) {
    let err = match onnx(path).load() {
        Ok(_) => panic!("{} should be refused", path.display()),
        Err(e) => rivernav::errors::error_chain(&e),
    };
    assert!(
        err.contains(&path.display().to_string()),
        "{err} should name the model"
    );
    for n in needles {
        assert!(err.contains(n), "{err:?} should mention {n:?}");
    }
}

#[test]
fn broken_models_and_contracts_are_refused_naming_the_model_and_the_tensor() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    refused(&d.join("missing.onnx"), &["cannot read"]);
    let garbage = d.join("garbage.onnx");
    std::fs::write(&garbage, b"\x08\x07not a protobuf at all \xff\xff\xff").unwrap();
    refused(&garbage, &["is not a readable ONNX model"]);

    let one_op = |op: &str, input_dims: &[i64], contract: Option<&str>| {
        model(
            GraphProto {
                name: "g".into(),
                node: vec![
                    node(op, &["x"], "h", vec![]),
                    node("ReduceMean", &["h"], "y", vec![]),
                ],
                input: vec![tensor_type("x", input_dims)],
                output: vec![tensor_type("y", &[])],
                ..GraphProto::default()
            },
            contract,
        )
    };
    let rank3 = save(d, "rank3.onnx", &one_op("Relu", &[1, 3, 64], None));
    refused(&rank3, &["input 'x'", "rank 3", "[1, 3, 64, 64]"]);
    let big = save(d, "big.onnx", &one_op("Relu", &[1, 3, 96, 96], None));
    refused(&big, &["input 'x'", "[1, 3, 96, 96]", "[1, 3, 64, 64]"]);
    let unknown = save(
        d,
        "unknown.onnx",
        &one_op("FrobnicateZ", &[1, 3, 64, 64], None),
    );
    refused(&unknown, &["cannot be run", "FrobnicateZ"]);
    let bad_contract = save(
        d,
        "contract.onnx",
        &one_op(
            "Relu",
            &[1, 3, 64, 64],
            Some(r#"{"input": {"layout": "CHWN"}}"#),
        ),
    );
    refused(
        &bad_contract,
        &["contract", "metadata", "CHWN", "docs/onnx.md"],
    );
    // A sidecar beside the model overrides its metadata, and is checked the same way.
    let sidecar = save(d, "sidecar.onnx", &one_op("Relu", &[1, 3, 64, 64], None));
    std::fs::write(d.join("sidecar.json"), r#"{"input": {"frames": 99}}"#).unwrap();
    refused(&sidecar, &["sidecar.json", "input.frames is 99"]);
    // A model whose output is NaN.
    let nan = model(
        GraphProto {
            name: "g".into(),
            node: vec![
                node("ReduceMean", &["x"], "m", vec![]),
                node("Mul", &["m", "zero"], "z", vec![]),
                node("Div", &["z", "zero"], "y", vec![]),
            ],
            initializer: vec![floats("zero", &[], &[0.0])],
            input: vec![tensor_type("x", &[1, 3, 64, 64])],
            output: vec![tensor_type("y", &[])],
            ..GraphProto::default()
        },
        None,
    );
    refused(
        &save(d, "nan.onnx", &nan),
        &["no usable command", "NaN", "'y'"],
    );
    // Two outputs per frame.
    let two = model(
        GraphProto {
            name: "g".into(),
            node: vec![node(
                "ReduceMean",
                &["x"],
                "y",
                vec![AttributeProto {
                    name: "axes".into(),
                    r#type: 7,
                    ints: vec![2, 3],
                    ..AttributeProto::default()
                }],
            )],
            input: vec![tensor_type("x", &[1, 3, 64, 64])],
            output: vec![tensor_type("y", &[1, 3, 1, 1])],
            ..GraphProto::default()
        },
        None,
    );
    refused(&save(d, "two.onnx", &two), &["output 'y'", "3 values"]);
    assert!(matches!(
        ControllerSpec::parse("onnx:"),
        Err(ControllerError::NoModel)
    ));
}

#[test]
fn an_onnx_model_flies_compares_beside_vae_and_gates_ci_from_the_command_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (m, _) = green_bank(48, 64);
    let model = save(d, "green_bank.onnx", &m);
    let spec = format!("onnx:{}", model.display());
    let rrd = d.join("flight.rrd");
    let (ok, out, err) = rivernav(&[
        "fly",
        "--map",
        "map1",
        "--start",
        "200",
        "--controller",
        &spec,
        "--pilot",
        "expert",
        "--record",
        rrd.to_str().unwrap(),
        "--json",
        "--min-distance",
        "1",
    ]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert!(v["steps"].as_u64().unwrap() > 0, "{v}");
    assert!(std::fs::metadata(&rrd).unwrap().len() > 10_000);
    let cmp = d.join("compare.rrd");
    let (ok, out, err) = rivernav(&[
        "compare",
        "--map",
        "map1",
        "--start",
        "200",
        "--controllers",
        &format!("vae,{spec}"),
        "--out",
        cmp.to_str().unwrap(),
        "--json",
    ]);
    assert!(ok, "{err}");
    let list: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    let ids: Vec<&str> = list
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["flight"].as_str().unwrap_or_default())
        .collect();
    assert_eq!(ids, ["vae", "green_bank"], "{list}");
    let broken = d.join("broken.onnx");
    std::fs::write(&broken, b"nope").unwrap();
    let (ok, _, err) = rivernav(&["fly", "--controller", broken.to_str().unwrap()]);
    assert!(
        !ok && err.contains("broken.onnx") && !err.contains("panicked"),
        "{err}"
    );
}

fn dagger_args<'a>(out: &'a str, trainer: &'a str) -> Vec<&'a str> {
    vec![
        "dagger",
        "--controller",
        "onnx:start.onnx",
        "--pilot",
        "expert",
        "--iterations",
        "3",
        // Classic DAgger: every frame the agent flies is labelled, so every iteration
        // brings new samples and runs the trainer.
        "--mode",
        "classic",
        "--maps",
        "map1",
        "--steps",
        "40",
        "--width",
        "128",
        "--height",
        "96",
        "--out",
        out,
        "--train-cmd",
        trainer,
    ]
}

#[test]
fn dagger_with_the_example_trainer_runs_three_iterations_and_resumes_after_a_kill() {
    let py = python_with("numpy, onnx");
    let dir = tempfile::tempdir().unwrap();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/onnx/train.py");
    let trainer = format!("'{py}' '{}' {{dataset}} {{out}}", script.display());
    let whole = dir.path().join("whole");
    let (ok, _, err) = rivernav(&dagger_args(whole.to_str().unwrap(), &trainer));
    assert!(ok, "{err}");
    for k in 0..=3 {
        let iter = whole.join(format!("weights/iter-{k}"));
        assert!(iter.join("model.onnx").is_file(), "iteration {k}: {err}");
        let log = std::fs::read_to_string(iter.join("trainer.log")).unwrap();
        let samples = 40 * (k + 1);
        assert!(
            log.contains(&format!("ridge on {samples} samples")),
            "{log}"
        );
        for f in ["images.npy", "labels.npy", "samples.jsonl"] {
            assert!(iter.join("trainer-data").join(f).is_file());
        }
    }
    // Killed once iteration 1's model is committed, then resumed: the same last model.
    let killed = dir.path().join("killed");
    let mut child = Command::new(env!("CARGO_BIN_EXE_rivernav"))
        .args(dagger_args(killed.to_str().unwrap(), &trainer))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let marker = killed.join("weights/iter-1/model.onnx");
    let ended_by_itself = loop {
        if marker.exists() {
            let _ = child.kill();
            break child.wait().unwrap().success();
        }
        if let Some(status) = child.try_wait().unwrap() {
            break status.success();
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    let mut resumed = dagger_args(killed.to_str().unwrap(), &trainer);
    resumed.push("--resume");
    let (ok, _, err) = rivernav(&resumed);
    assert!(
        ok,
        "resumed (the first run ended by itself: {ended_by_itself}): {err}"
    );
    let last = |run: &Path| std::fs::read(run.join("weights/iter-3/model.onnx")).unwrap();
    assert_eq!(
        last(&whole),
        last(&killed),
        "the resumed run's last model differs"
    );
    // A trainer that fails stops the run with its exit status and last lines.
    let failing = dir.path().join("failing");
    let (ok, _, err) = rivernav(&dagger_args(
        failing.to_str().unwrap(),
        "echo 'cannot train today' >&2; exit 7",
    ));
    assert!(
        !ok && err.contains("exit status: 7") && err.contains("cannot train today"),
        "{err}"
    );
    let (ok, _, err) = rivernav(&[
        "dagger",
        "--controller",
        "onnx:m.onnx",
        "--pilot",
        "expert",
        "--out",
        failing.to_str().unwrap(),
    ]);
    assert!(!ok && err.contains("--train-cmd"), "{err}");
}
