//! rivernav's own networks written as ONNX (opset 17), with the contract in their metadata:
//! the same layers as `resnet8.rs`, `vae.rs` and `mlp_head.rs` in evaluation mode, so that a
//! model exported here and flown as `onnx:` commands what the built-in controller does.

use std::collections::BTreeMap;

use candle_core::Var;
use tract_onnx::pb::{
    AttributeProto, GraphProto, ModelProto, NodeProto, OperatorSetIdProto, StringStringEntryProto,
    TensorProto, TensorShapeProto, TypeProto, ValueInfoProto, attribute_proto::AttributeType,
    tensor_shape_proto, type_proto,
};

use super::contract::{CONTRACT_KEY, Contract, Units};
use crate::nets::weights::sorted_vars;
use crate::nets::{BetaVae, MlpHead, Model, ResNet8};

/// ONNX's code for 32-bit floats.
const FLOAT: i32 = 1;
/// The opset written.
const OPSET: i64 = 17;

/// The ResNet-8 of `model` as ONNX: input `x` (`N × 3 × 64 × 64`, RGB in [0, 1]), output
/// `yaw_dps` (`N × 1`, deg/s).
pub fn resnet8_onnx(model: &Model<ResNet8>, name: &str) -> candle_core::Result<ModelProto> {
    let mut g = Graph::new(sorted_vars(&model.varmap)?);
    let stem = g.conv("x", "stem", 2, 2)?;
    let mut h = g.op(
        "MaxPool",
        &[&stem],
        vec![ints("kernel_shape", &[2, 2]), ints("strides", &[2, 2])],
    );
    for b in ["block1", "block2", "block3"] {
        let pre = g.bn(&h, &format!("{b}.bn1"))?;
        let pre = g.op("Relu", &[&pre], vec![]);
        let mid = g.conv(&pre, &format!("{b}.conv1"), 2, 1)?;
        let mid = g.bn(&mid, &format!("{b}.bn2"))?;
        let mid = g.op("Relu", &[&mid], vec![]);
        let main = g.conv(&mid, &format!("{b}.conv2"), 1, 1)?;
        let short = g.conv(&h, &format!("{b}.shortcut"), 2, 0)?;
        h = g.op("Add", &[&main, &short], vec![]);
    }
    let flat = g.op("Flatten", &[&h], vec![int("axis", 1)]);
    let flat = g.op("Relu", &[&flat], vec![]);
    let y = g.linear(&flat, "fc")?;
    let y = g.scaled(&y, model.config.output_scale_dps);
    Ok(g.model(&y, name))
}

/// The frozen β-VAE encoder's mean and the MLP head as one ONNX graph: input `x`
/// (`N × 3 × 64 × 64`, RGB in [0, 1]), output `yaw_dps` (`N × 1`, deg/s).
pub fn vae_onnx(
    encoder: &Model<BetaVae>,
    head: &Model<MlpHead>,
    name: &str,
) -> candle_core::Result<ModelProto> {
    let mut vars = sorted_vars(&encoder.varmap)?;
    for (k, v) in sorted_vars(&head.varmap)? {
        vars.insert(format!("head.{k}"), v);
    }
    let mut g = Graph::new(vars);
    let mut h = "x".to_string();
    let mut i = 1;
    while g.vars.contains_key(&format!("encoder.conv{i}.weight")) {
        let c = g.conv(&h, &format!("encoder.conv{i}"), 2, 1)?;
        h = g.op("Relu", &[&c], vec![]);
        i += 1;
    }
    let flat = g.op("Flatten", &[&h], vec![int("axis", 1)]);
    let fc = g.linear(&flat, "encoder.fc")?;
    let fc = g.op("Relu", &[&fc], vec![]);
    let mu = g.linear(&fc, "encoder.mu")?;
    let z = g.linear(&mu, "head.fc1")?;
    let z = g.op("Relu", &[&z], vec![]);
    let z = g.linear(&z, "head.fc2")?;
    let z = g.op("Relu", &[&z], vec![]);
    let y = g.linear(&z, "head.out")?;
    let y = g.scaled(&y, head.config.output_scale_dps);
    Ok(g.model(&y, name))
}

/// The contract of rivernav's exported networks: the defaults, with the output in deg/s.
pub fn exported_contract() -> Contract {
    let mut c = Contract::default();
    c.output.units = Units::DegPerS;
    c
}

struct Graph {
    vars: BTreeMap<String, Var>,
    nodes: Vec<NodeProto>,
    initializers: Vec<TensorProto>,
    next: usize,
}

impl Graph {
    fn new(vars: BTreeMap<String, Var>) -> Self {
        Self {
            vars,
            nodes: Vec::new(),
            initializers: Vec::new(),
            next: 0,
        }
    }

    fn constant(&mut self, name: &str, dims: &[usize], values: &[f32]) -> String {
        self.initializers.push(TensorProto {
            name: name.to_string(),
            dims: dims.iter().map(|&d| d as i64).collect(),
            data_type: FLOAT,
            raw_data: values.iter().flat_map(|v| v.to_le_bytes()).collect(),
            ..TensorProto::default()
        });
        name.to_string()
    }

    /// Variable `name` as an initializer.
    fn var(&mut self, name: &str) -> candle_core::Result<String> {
        let var = self.vars.get(name).ok_or_else(|| {
            candle_core::Error::Msg(format!("the network has no tensor '{name}'"))
        })?;
        let dims = var.dims().to_vec();
        let values = var.as_tensor().flatten_all()?.to_vec1::<f32>()?;
        Ok(self.constant(name, &dims, &values))
    }

    fn op(&mut self, kind: &str, inputs: &[&str], attribute: Vec<AttributeProto>) -> String {
        self.next += 1;
        let out = format!("t{}", self.next);
        self.nodes.push(NodeProto {
            op_type: kind.to_string(),
            name: format!("{kind}_{}", self.next),
            input: inputs.iter().map(|s| s.to_string()).collect(),
            output: vec![out.clone()],
            attribute,
            ..NodeProto::default()
        });
        out
    }

    /// A square convolution with its bias; the kernel size is the weight's.
    fn conv(&mut self, x: &str, name: &str, stride: i64, pad: i64) -> candle_core::Result<String> {
        let w = self.var(&format!("{name}.weight"))?;
        let b = self.var(&format!("{name}.bias"))?;
        let k = self.vars[&format!("{name}.weight")].dims()[2] as i64;
        Ok(self.op(
            "Conv",
            &[x, &w, &b],
            vec![
                ints("kernel_shape", &[k, k]),
                ints("strides", &[stride, stride]),
                ints("pads", &[pad; 4]),
            ],
        ))
    }

    /// Batch norm with its running statistics (evaluation mode; candle's epsilon, 1e-5).
    fn bn(&mut self, x: &str, name: &str) -> candle_core::Result<String> {
        let mut inputs = vec![x.to_string()];
        for p in ["weight", "bias", "running_mean", "running_var"] {
            inputs.push(self.var(&format!("{name}.{p}"))?);
        }
        let refs: Vec<&str> = inputs.iter().map(String::as_str).collect();
        Ok(self.op("BatchNormalization", &refs, vec![float("epsilon", 1e-5)]))
    }

    /// `x · Wᵀ + b`.
    fn linear(&mut self, x: &str, name: &str) -> candle_core::Result<String> {
        let w = self.var(&format!("{name}.weight"))?;
        let b = self.var(&format!("{name}.bias"))?;
        Ok(self.op("Gemm", &[x, &w, &b], vec![int("transB", 1)]))
    }

    fn scaled(&mut self, x: &str, scale: f32) -> String {
        let s = self.constant("output_scale_dps", &[1], &[scale]);
        self.op("Mul", &[x, &s], vec![])
    }

    fn model(self, output: &str, name: &str) -> ModelProto {
        let contract = serde_json::to_string(&exported_contract()).expect("a contract serialises");
        let mut nodes = self.nodes;
        // The output under a name of its own.
        nodes.push(NodeProto {
            op_type: "Identity".into(),
            name: "output".into(),
            input: vec![output.to_string()],
            output: vec!["yaw_dps".into()],
            ..NodeProto::default()
        });
        ModelProto {
            ir_version: 8,
            opset_import: vec![OperatorSetIdProto {
                domain: String::new(),
                version: OPSET,
            }],
            producer_name: "rivernav".into(),
            producer_version: crate::VERSION.into(),
            doc_string: format!("rivernav's {name} controller network"),
            graph: Some(GraphProto {
                name: name.to_string(),
                node: nodes,
                initializer: self.initializers,
                input: vec![value_info("x", &[None, Some(3), Some(64), Some(64)])],
                output: vec![value_info("yaw_dps", &[None, Some(1)])],
                ..GraphProto::default()
            }),
            metadata_props: vec![
                StringStringEntryProto {
                    key: CONTRACT_KEY.into(),
                    value: contract,
                },
                StringStringEntryProto {
                    key: "rivernav.controller".into(),
                    value: name.to_string(),
                },
            ],
            ..ModelProto::default()
        }
    }
}

/// A float tensor's name and shape (`None`: the batch, named `N`).
fn value_info(name: &str, dims: &[Option<i64>]) -> ValueInfoProto {
    use tensor_shape_proto::{Dimension, dimension::Value};
    ValueInfoProto {
        name: name.to_string(),
        r#type: Some(TypeProto {
            value: Some(type_proto::Value::TensorType(type_proto::Tensor {
                elem_type: FLOAT,
                shape: Some(TensorShapeProto {
                    dim: dims
                        .iter()
                        .map(|d| Dimension {
                            value: Some(match d {
                                Some(v) => Value::DimValue(*v),
                                None => Value::DimParam("N".into()),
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

fn ints(name: &str, values: &[i64]) -> AttributeProto {
    AttributeProto {
        name: name.into(),
        r#type: AttributeType::Ints as i32,
        ints: values.to_vec(),
        ..AttributeProto::default()
    }
}

fn int(name: &str, value: i64) -> AttributeProto {
    AttributeProto {
        name: name.into(),
        r#type: AttributeType::Int as i32,
        i: value,
        ..AttributeProto::default()
    }
}

fn float(name: &str, value: f32) -> AttributeProto {
    AttributeProto {
        name: name.into(),
        r#type: AttributeType::Float as i32,
        f: value,
        ..AttributeProto::default()
    }
}
