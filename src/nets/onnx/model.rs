//! An ONNX model: loaded and planned by tract, checked against its contract, and run at
//! batch 1 on rivernav's packed kernels where its ops allow (`packed_graph`), else by tract.

use std::path::{Path, PathBuf};

use rayon::prelude::*;
use tract_onnx::pb::{self, ModelProto};
use tract_onnx::prelude::*;

use super::OnnxError;
use super::contract::{CONTRACT_KEY, Contract};
use super::packed_graph::PackedGraph;
use crate::errors::contain_panic;
use crate::files::sha256_hex;
use crate::observation::Frame;

/// The largest ONNX file rivernav reads (rivernav's own networks are a few MB).
pub const MAX_MODEL_BYTES: u64 = 512 << 20;

/// ONNX's code for 32-bit floats.
const FLOAT: i32 = 1;

type Plan = Arc<TypedRunnableModel>;

/// A loaded ONNX controller model.
pub struct OnnxModel {
    path: PathBuf,
    /// How it sees and what it says.
    pub contract: Contract,
    /// SHA-256 of the file.
    pub sha256: String,
    /// The output's name.
    pub output_name: String,
    /// What runs it, and why when tract does.
    pub runtime: OnnxRuntime,
    single: Plan,
    packed: Option<PackedGraph>,
}

/// What runs a model.
#[derive(Debug, Clone, PartialEq)]
pub enum OnnxRuntime {
    /// rivernav's packed kernels (the graph's ops are all ones they run).
    Packed,
    /// tract, for the reason given (an op or shape the packed kernels do not run).
    Tract(String),
}

impl std::fmt::Display for OnnxRuntime {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            OnnxRuntime::Packed => write!(f, "rivernav's packed kernels"),
            OnnxRuntime::Tract(why) => write!(f, "tract ({why})"),
        }
    }
}

/// How far the packed kernels' output may be from tract's, relative to `1 + |tract's|`,
/// before the model is left to tract: float sums in another order differ in their last
/// bits, a wrong packing by far more.
const PACKED_TOLERANCE: f32 = 1e-4;

impl OnnxModel {
    /// Loads `path` (and its sidecar contract `path.json`, if there is one), checks its
    /// inputs and output against the contract, and runs it once on a grey frame.
    pub fn load(path: &Path) -> Result<Self, OnnxError> {
        let bytes = read_model(path)?;
        let bad = |what: &str, reason: String| OnnxError::Model {
            path: path.to_path_buf(),
            what: what.to_string(),
            reason,
        };
        // tract can panic on a graph it does not expect (a name no node defines): that is
        // a broken model, as an error naming it.
        let proto = contain_panic(|| tract_onnx::onnx().proto_model_for_read(&mut &bytes[..]))
            .map_err(|p| {
                bad(
                    "is not a readable ONNX model",
                    format!("tract failed on it: {p}"),
                )
            })?
            .map_err(|e| bad("is not a readable ONNX model", format!("{e:#}")))?;
        let contract = find_contract(path, &proto)?;
        let inputs = graph_inputs(&proto);
        let expected_inputs = 1 + usize::from(contract.input.previous_command);
        if inputs.len() != expected_inputs {
            return Err(bad(
                "has the wrong inputs",
                format!(
                    "expected {expected_inputs} ({}), found {}: {}",
                    if contract.input.previous_command {
                        "the image, then the previous command"
                    } else {
                        "the image"
                    },
                    inputs.len(),
                    describe_inputs(&inputs)
                ),
            ));
        }
        check_input(inputs[0], &contract.input_shape(1))
            .map_err(|r| bad("has the wrong input", r))?;
        if contract.input.previous_command {
            check_input(inputs[1], &[1, 1]).map_err(|r| bad("has the wrong input", r))?;
        }
        let output_name = proto
            .graph
            .as_ref()
            .and_then(|g| g.output.first())
            .map(|o| o.name.clone())
            .ok_or_else(|| bad("has no output", "a controller returns one value".into()))?;
        let single = contain_panic(|| plan(&proto, &contract))
            .unwrap_or_else(|p| Err(format!("tract failed on it: {p}")))
            .map_err(|r| bad("cannot be run", r))?;
        let packed = PackedGraph::new(&proto, &contract);
        let mut model = Self {
            path: path.to_path_buf(),
            output_name,
            contract,
            sha256: sha256_hex(&bytes),
            runtime: OnnxRuntime::Tract(String::new()),
            single,
            packed: None,
        };
        let i = &model.contract.input;
        let grey = Frame {
            width: i.width,
            height: i.height,
            rgb: vec![128; (i.width * i.height * 3) as usize],
        };
        let mut sample = Vec::new();
        model
            .contract
            .push_sample(&vec![&grey; i.frames as usize], &mut sample);
        let out = model.run(&sample, 1, Some(0.0))?;
        if let Some(v) = out.iter().find(|v| !v.is_finite()) {
            return Err(bad(
                "gives no usable command",
                format!("its output '{}' is {v} for a grey frame", model.output_name),
            ));
        }
        model.runtime = match packed {
            Ok(graph) => match model.agreement(&graph, &sample)? {
                None => {
                    model.packed = Some(graph);
                    OnnxRuntime::Packed
                }
                Some(why) => OnnxRuntime::Tract(why),
            },
            Err(why) => OnnxRuntime::Tract(why),
        };
        Ok(model)
    }

    /// `None` when `graph` gives tract's outputs (within `PACKED_TOLERANCE`) for the grey
    /// `sample` and for a patterned one, else what differed.
    fn agreement(&self, graph: &PackedGraph, grey: &[f32]) -> Result<Option<String>, OnnxError> {
        let patterned: Vec<f32> = grey
            .iter()
            .enumerate()
            .map(|(i, v)| v * (0.5 + (i * 7919 % 1000) as f32 / 1000.0))
            .collect();
        for sample in [grey, &patterned[..]] {
            let tract = self.run_tract(sample, None)?[0];
            let packed = graph.run(sample);
            if (packed - tract).abs() > PACKED_TOLERANCE * (1.0 + tract.abs()) {
                return Ok(Some(format!(
                    "the packed kernels gave {packed} where tract gives {tract}"
                )));
            }
        }
        Ok(None)
    }

    /// The model file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Runs `batch` samples (`data`, laid out as the contract says) with the previous
    /// command `previous` (model units; used when the contract asks for it): one output
    /// per sample. Several samples run one by one on the batch-1 plan, spread over the
    /// cores: tract runs a batch of 48 slower per sample than 48 single runs.
    pub fn run(
        &self,
        data: &[f32],
        batch: usize,
        previous: Option<f32>,
    ) -> Result<Vec<f32>, OnnxError> {
        if batch <= 1 {
            return self.run_one(data, previous);
        }
        let per = data.len() / batch;
        let outputs: Vec<Vec<f32>> = data
            .par_chunks(per.max(1))
            .map(|sample| self.run_one(sample, previous))
            .collect::<Result<_, _>>()?;
        Ok(outputs.concat())
    }

    /// One sample through the packed graph, else tract's batch-1 plan.
    fn run_one(&self, data: &[f32], previous: Option<f32>) -> Result<Vec<f32>, OnnxError> {
        match &self.packed {
            Some(graph) => Ok(vec![graph.run(data)]),
            None => self.run_tract(data, previous),
        }
    }

    /// One sample through tract's batch-1 plan.
    fn run_tract(&self, data: &[f32], previous: Option<f32>) -> Result<Vec<f32>, OnnxError> {
        let fail = |reason: String| OnnxError::Run {
            path: self.path.clone(),
            reason,
        };
        let image = Tensor::from_shape(&self.contract.input_shape(1), data)
            .map_err(|e| fail(format!("{e:#}")))?;
        let mut inputs: TVec<TValue> = tvec!(image.into_tvalue());
        if self.contract.input.previous_command {
            let t = Tensor::from_shape(&[1, 1], &[previous.unwrap_or(0.0)])
                .map_err(|e| fail(format!("{e:#}")))?;
            inputs.push(t.into_tvalue());
        }
        let out = contain_panic(|| self.single.run(inputs))
            .map_err(|p| fail(format!("tract failed on it: {p}")))?
            .map_err(|e| fail(format!("{e:#}")))?;
        let values = out[0]
            .cast_to::<f32>()
            .map_err(|e| fail(format!("{e:#}")))?
            .to_plain_array_view::<f32>()
            .map_err(|e| fail(format!("{e:#}")))?
            .iter()
            .copied()
            .collect::<Vec<f32>>();
        if values.len() != 1 {
            return Err(fail(format!(
                "output '{}' holds {} values for one frame; a controller returns one value per frame",
                self.output_name,
                values.len()
            )));
        }
        Ok(values)
    }
}

/// The file's bytes, refusing what is missing or larger than `MAX_MODEL_BYTES`.
fn read_model(path: &Path) -> Result<Vec<u8>, OnnxError> {
    let io = |source| OnnxError::Read {
        path: path.to_path_buf(),
        source,
    };
    let len = std::fs::metadata(path).map_err(io)?.len();
    if len > MAX_MODEL_BYTES {
        return Err(OnnxError::Model {
            path: path.to_path_buf(),
            what: "is too large".into(),
            reason: format!("{len} bytes; rivernav reads models of up to {MAX_MODEL_BYTES} bytes"),
        });
    }
    std::fs::read(path).map_err(io)
}

/// The sidecar `MODEL.json`, else the metadata entry, else the defaults.
fn find_contract(path: &Path, proto: &ModelProto) -> Result<Contract, OnnxError> {
    let sidecar = path.with_extension("json");
    let bad = |origin: String, reason: String| OnnxError::Contract {
        path: path.to_path_buf(),
        origin,
        reason,
    };
    if sidecar.is_file() {
        let origin = sidecar.display().to_string();
        let text =
            std::fs::read_to_string(&sidecar).map_err(|e| bad(origin.clone(), e.to_string()))?;
        return Contract::parse(&text).map_err(|r| bad(origin, r));
    }
    if let Some(entry) = proto.metadata_props.iter().find(|e| e.key == CONTRACT_KEY) {
        return Contract::parse(&entry.value)
            .map_err(|r| bad(format!("its metadata '{CONTRACT_KEY}'"), r));
    }
    Ok(Contract::default())
}

/// The graph's real inputs: its inputs less its initializers (older exporters list both).
fn graph_inputs(proto: &ModelProto) -> Vec<&pb::ValueInfoProto> {
    let Some(g) = proto.graph.as_ref() else {
        return Vec::new();
    };
    g.input
        .iter()
        .filter(|i| !g.initializer.iter().any(|t| t.name == i.name))
        .collect()
}

/// The declared element type and dimensions of an input (`None` for a free dimension).
fn declared(input: &pb::ValueInfoProto) -> Option<(i32, Vec<Option<i64>>)> {
    use pb::tensor_shape_proto::dimension::Value;
    let Some(pb::type_proto::Value::TensorType(t)) = input.r#type.as_ref()?.value.as_ref() else {
        return None;
    };
    let dims = t
        .shape
        .as_ref()?
        .dim
        .iter()
        .map(|d| match d.value {
            Some(Value::DimValue(v)) if v > 0 => Some(v),
            _ => None,
        })
        .collect();
    Some((t.elem_type, dims))
}

fn describe_inputs(inputs: &[&pb::ValueInfoProto]) -> String {
    inputs
        .iter()
        .map(|i| match declared(i) {
            Some((_, dims)) => format!("'{}' {}", i.name, shape_text(&dims)),
            None => format!("'{}'", i.name),
        })
        .collect::<Vec<_>>()
        .join(", ")
}

fn shape_text(dims: &[Option<i64>]) -> String {
    let d: Vec<String> = dims
        .iter()
        .map(|d| d.map_or("?".to_string(), |v| v.to_string()))
        .collect();
    format!("[{}]", d.join(", "))
}

/// Checks a declared input against the shape the contract feeds (free dimensions are fixed
/// to it; the batch may be declared 1 or free).
fn check_input(input: &pb::ValueInfoProto, want: &[usize]) -> Result<(), String> {
    let Some((elem_type, dims)) = declared(input) else {
        return Ok(());
    };
    if elem_type != FLOAT {
        return Err(format!(
            "input '{}' has ONNX element type {elem_type}; rivernav feeds float32 (type {FLOAT})",
            input.name
        ));
    }
    let want_text = format!("{want:?}");
    if dims.len() != want.len() {
        return Err(format!(
            "input '{}' has rank {} {}; the contract feeds rank {} {want_text}",
            input.name,
            dims.len(),
            shape_text(&dims),
            want.len()
        ));
    }
    let clash =
        dims.iter().zip(want).enumerate().any(
            |(axis, (d, &w))| matches!(d, Some(v) if *v as usize != w && !(axis == 0 && *v == 1)),
        );
    if clash {
        return Err(format!(
            "input '{}' is {}; the contract feeds {want_text} (set the contract's input size, layout or frames to match, docs/onnx.md)",
            input.name,
            shape_text(&dims)
        ));
    }
    Ok(())
}

/// The graph optimised for one sample; `Err` names what tract could not do.
fn plan(proto: &ModelProto, contract: &Contract) -> Result<Plan, String> {
    let text = |e: TractError| format!("{e:#}");
    let mut model = tract_onnx::onnx()
        .model_for_proto_model(proto)
        .map_err(text)?;
    model
        .set_input_fact(0, f32::fact(contract.input_shape(1)).into())
        .map_err(text)?;
    if contract.input.previous_command {
        model
            .set_input_fact(1, f32::fact([1, 1]).into())
            .map_err(text)?;
    }
    let typed = model.into_optimized().map_err(text)?;
    let out = typed.output_fact(0).map_err(text)?;
    if out.shape.as_concrete().is_none() {
        return Err(format!(
            "its output's shape {:?} has a dimension that the input's shape does not fix",
            out.shape
        ));
    }
    typed.into_runnable().map_err(text)
}
