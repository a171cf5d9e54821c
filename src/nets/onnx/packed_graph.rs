//! An ONNX graph of the common vision layers run on rivernav's packed kernels (`nets::packed`,
//! the path its own networks fly on) instead of tract: convolutions, batch norms, ReLU,
//! 2×2 max pooling, global average pooling, flatten, fully connected layers, residual adds
//! and elementwise activations, at batch 1. A graph with any other op, attribute or shape
//! is left to tract; `OnnxModel` also checks this path's outputs against tract's on load.
//!
//! Images are kept channels last (HWC) whatever the graph's layout. A flattened map stays in
//! HWC order, and the fully connected layer that reads it is packed to read that order.

use std::collections::HashMap;
use std::sync::Mutex;

use candle_core::{Device, Tensor};
use gemm::Parallelism;
use tract_onnx::pb::{self, ModelProto, NodeProto};

use super::contract::{Contract, Layout};
use crate::nets::packed::{ChannelAffine, PackedConv, PackedLinear, max_pool2};

/// ONNX's code for 32-bit floats.
const FLOAT: i32 = 1;
/// ONNX's code for 64-bit integers.
const INT64: i32 = 7;

/// What a value of the graph is: a map (`c × h × w`, stored HWC) or a vector (stored in
/// the HWC order of the map it was flattened from, if any).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    /// The graph's NHWC input before its transpose to NCHW.
    Nhwc {
        c: usize,
        h: usize,
        w: usize,
    },
    Map {
        c: usize,
        h: usize,
        w: usize,
    },
    Vector {
        n: usize,
        from: Option<(usize, usize, usize)>,
    },
}

impl Kind {
    fn len(self) -> usize {
        match self {
            Kind::Nhwc { c, h, w } | Kind::Map { c, h, w } => c * h * w,
            Kind::Vector { n, .. } => n,
        }
    }
}

/// An elementwise function.
#[derive(Debug, Clone, Copy)]
enum Unary {
    Relu,
    Tanh,
    Sigmoid,
    /// `x · scale + shift`.
    Affine(f32, f32),
}

impl Unary {
    fn apply(self, v: f32) -> f32 {
        match self {
            Unary::Relu => v.max(0.0),
            Unary::Tanh => v.tanh(),
            Unary::Sigmoid => 1.0 / (1.0 + (-v).exp()),
            Unary::Affine(s, t) => v * s + t,
        }
    }
}

/// One step, reading and writing values by index.
enum Step {
    /// A convolution, added to the value `add_to` when it feeds a residual sum.
    Conv {
        conv: PackedConv,
        hw: (usize, usize),
        x: usize,
        add_to: Option<usize>,
        out: usize,
    },
    Affine {
        affine: ChannelAffine,
        relu: bool,
        x: usize,
        out: usize,
    },
    MaxPool {
        hwc: (usize, usize, usize),
        x: usize,
        out: usize,
    },
    GlobalAveragePool {
        c: usize,
        x: usize,
        out: usize,
    },
    Linear {
        linear: PackedLinear,
        x: usize,
        out: usize,
    },
    Add {
        a: usize,
        b: usize,
        out: usize,
    },
    /// Elementwise `out = x + bias` with a constant vector.
    AddConst {
        bias: Vec<f32>,
        x: usize,
        out: usize,
    },
    Unary {
        f: Unary,
        x: usize,
        out: usize,
    },
}

/// A graph packed for rivernav's kernels, with buffers kept between runs.
pub(crate) struct PackedGraph {
    steps: Vec<Step>,
    /// Values, of which 0 is the input.
    values: usize,
    output: usize,
    /// Whether the input arrives NCHW (and is made HWC first).
    nchw_input: Option<(usize, usize, usize)>,
    scratch: Mutex<Vec<Scratch>>,
}

#[derive(Default)]
struct Scratch {
    values: Vec<Vec<f32>>,
    col: Vec<f32>,
}

/// A constant tensor: its dims, its values as floats (FLOAT tensors) and as integers (INT64
/// tensors).
#[derive(Clone)]
struct Constant {
    dims: Vec<i64>,
    floats: Vec<f32>,
    ints: Vec<i64>,
}

/// Builds values and steps from the nodes, in graph order.
struct Builder<'a> {
    constants: HashMap<&'a str, Constant>,
    /// Each computed name's buffer and what it holds (a flatten or an identity names the
    /// buffer of its input anew).
    ids: HashMap<&'a str, (usize, Kind)>,
    /// Buffers so far.
    values: usize,
    /// How many nodes read each value (a value read once may be fused into its reader).
    readers: HashMap<&'a str, usize>,
    steps: Vec<Step>,
}

impl PackedGraph {
    /// Packs `proto` for the input `contract` feeds; `Err` says which op or attribute
    /// keeps it on tract.
    pub(crate) fn new(proto: &ModelProto, contract: &Contract) -> Result<Self, String> {
        let g = proto.graph.as_ref().ok_or("no graph")?;
        if contract.input.previous_command {
            return Err("the previous command is a second input".into());
        }
        let inputs: Vec<&pb::ValueInfoProto> = g
            .input
            .iter()
            .filter(|i| !g.initializer.iter().any(|t| t.name == i.name))
            .collect();
        let [input] = inputs[..] else {
            return Err("more than one input".into());
        };
        let [_, a, b, c] = contract.input_shape(1);
        let (kind, nchw_input) = match contract.input.layout {
            Layout::Nchw => (Kind::Map { c: a, h: b, w: c }, Some((a, b, c))),
            Layout::Nhwc => (Kind::Nhwc { c, h: a, w: b }, None),
        };
        let mut builder = Builder {
            constants: HashMap::new(),
            ids: HashMap::from([(input.name.as_str(), (0, kind))]),
            values: 1,
            readers: HashMap::new(),
            steps: Vec::new(),
        };
        for t in &g.initializer {
            builder.constants.insert(&t.name, tensor(t)?);
        }
        for node in &g.node {
            for i in node.input.iter().filter(|i| !i.is_empty()) {
                *builder.readers.entry(i.as_str()).or_default() += 1;
            }
        }
        let mut fused = 0;
        for (at, node) in g.node.iter().enumerate() {
            if fused > 0 {
                fused -= 1;
                continue;
            }
            fused = builder.node(node, &g.node[at + 1..])?;
        }
        let [out] = &g.output[..] else {
            return Err("more than one output".into());
        };
        let (output, kind) = *builder
            .ids
            .get(out.name.as_str())
            .ok_or("the output is not computed")?;
        if kind.len() != 1 {
            return Err("the output holds more than one value".into());
        }
        Ok(Self {
            values: builder.values,
            steps: builder.steps,
            output,
            nchw_input,
            scratch: Mutex::new(Vec::new()),
        })
    }

    /// The output for one sample laid out as the contract says.
    pub(crate) fn run(&self, data: &[f32]) -> f32 {
        let mut s = self
            .scratch
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .pop()
            .unwrap_or_default();
        s.values.resize_with(self.values, Vec::new);
        let input = &mut s.values[0];
        input.clear();
        match self.nchw_input {
            Some((c, h, w)) => {
                let px = h * w;
                input.resize(px * c, 0.0);
                for (ch, plane) in data.chunks_exact(px).take(c).enumerate() {
                    for (dst, &v) in input[ch..].iter_mut().step_by(c).zip(plane) {
                        *dst = v;
                    }
                }
            }
            None => input.extend_from_slice(data),
        }
        for step in &self.steps {
            run_step(step, &mut s);
        }
        let y = s.values[self.output][0];
        self.scratch
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .push(s);
        y
    }
}

/// Runs `step`, taking its output buffer out of `s` while it reads the inputs.
fn run_step(step: &Step, s: &mut Scratch) {
    let none = Parallelism::None;
    let out_id = match step {
        Step::Conv { out, .. }
        | Step::Affine { out, .. }
        | Step::MaxPool { out, .. }
        | Step::GlobalAveragePool { out, .. }
        | Step::Linear { out, .. }
        | Step::Add { out, .. }
        | Step::AddConst { out, .. }
        | Step::Unary { out, .. } => *out,
    };
    let mut out = std::mem::take(&mut s.values[out_id]);
    let v = &s.values;
    match step {
        Step::Conv {
            conv,
            hw,
            x,
            add_to,
            ..
        } => {
            if let Some(other) = add_to {
                out.clear();
                out.extend_from_slice(&v[*other]);
            }
            conv.run(&v[*x], *hw, &mut s.col, &mut out, add_to.is_some(), none);
        }
        Step::Affine {
            affine, relu, x, ..
        } => affine.apply_into(&v[*x], &mut out, *relu),
        Step::MaxPool { hwc, x, .. } => max_pool2(&v[*x], *hwc, &mut out),
        Step::GlobalAveragePool { c, x, .. } => {
            out.clear();
            out.resize(*c, 0.0);
            for px in v[*x].chunks_exact(*c) {
                out.iter_mut().zip(px).for_each(|(o, p)| *o += p);
            }
            let n = (v[*x].len() / c) as f32;
            out.iter_mut().for_each(|o| *o /= n);
        }
        Step::Linear { linear, x, .. } => linear.run(&v[*x], &mut out, none),
        Step::Add { a, b, .. } => {
            out.clear();
            out.extend(v[*a].iter().zip(&v[*b]).map(|(a, b)| a + b));
        }
        Step::AddConst { bias, x, .. } => {
            out.clear();
            out.extend(v[*x].iter().zip(bias).map(|(a, b)| a + b));
        }
        Step::Unary { f, x, .. } => {
            out.clear();
            out.extend(v[*x].iter().map(|&e| f.apply(e)));
        }
    }
    s.values[out_id] = out;
}

impl<'a> Builder<'a> {
    /// Adds `node` (and the nodes of `next` fused into it); returns how many of `next` it
    /// took.
    fn node(&mut self, node: &'a NodeProto, next: &'a [NodeProto]) -> Result<usize, String> {
        let op = node.op_type.as_str();
        let unsupported = |what: String| format!("{op} '{}': {what}", node.name);
        if !node.domain.is_empty() && node.domain != "ai.onnx" {
            return Err(unsupported(format!("domain '{}'", node.domain)));
        }
        let [out_name] = &node.output[..] else {
            if op == "MaxPool" && node.output.len() == 2 && node.output[1].is_empty() {
                return self.node_with_output(node, &node.output[0], next);
            }
            return Err(unsupported("more than one output".into()));
        };
        self.node_with_output(node, out_name, next)
    }

    fn node_with_output(
        &mut self,
        node: &'a NodeProto,
        out_name: &'a str,
        next: &'a [NodeProto],
    ) -> Result<usize, String> {
        let op = node.op_type.as_str();
        let bad = |what: &str| format!("{op} '{}': {what}", node.name);
        if op == "Constant" {
            let t = attr(node, "value")
                .and_then(|a| a.t.as_ref())
                .ok_or_else(|| bad("a constant other than a tensor"))?;
            self.constants.insert(out_name, tensor(t)?);
            return Ok(0);
        }
        let (x, kind) = self.value(node, 0)?;
        // Node `at` of `next`, when it is the only reader of `name` and reads it first.
        let sole_reader = |name: &str, at: usize| {
            next.get(at).filter(|n| {
                self.readers.get(name) == Some(&1)
                    && n.input.first().map(String::as_str) == Some(name)
            })
        };
        let mut fused = 0;
        let (step_kind, step) = match op {
            "Conv" => {
                let Kind::Map { c, h, w } = kind else {
                    return Err(bad("input is not an NCHW map"));
                };
                let Constant {
                    dims: wdims,
                    floats: weights,
                    ..
                } = self.constant(node, 1)?;
                let [co, ci, k, k2] = dims4(&wdims).ok_or_else(|| bad("weight is not 4-D"))?;
                if ci != c || k != k2 {
                    return Err(bad("grouped or non-square kernel"));
                }
                check_ints(node, "kernel_shape", &[k as i64, k as i64])?;
                check_ints(node, "dilations", &[1, 1])?;
                if attr(node, "group").is_some_and(|a| a.i != 1) {
                    return Err(bad("grouped convolution"));
                }
                if attr(node, "auto_pad").is_some_and(|a| !a.s.is_empty() && a.s != b"NOTSET") {
                    return Err(bad("auto_pad"));
                }
                let stride = uniform(node, "strides", 2, 1)?;
                let pad = uniform(node, "pads", 4, 0)?;
                let bias = match node.input.get(2).filter(|b| !b.is_empty()) {
                    Some(_) => self.constant(node, 2)?.floats,
                    None => vec![0.0; co],
                };
                if h + 2 * pad < k || w + 2 * pad < k {
                    return Err(bad("kernel larger than its padded input"));
                }
                let out_kind = Kind::Map {
                    c: co,
                    h: (h + 2 * pad - k) / stride + 1,
                    w: (w + 2 * pad - k) / stride + 1,
                };
                // Fused into it, in this order: a batch norm, a residual sum, a ReLU.
                let mut affine = None;
                let mut add_to = None;
                let mut relu = false;
                let mut last = out_name;
                if let Some(bn) = sole_reader(last, 0).filter(|n| n.op_type == "BatchNormalization")
                {
                    affine = Some(self.batch_norm(bn, co)?);
                    last = single_output(bn)?;
                    fused += 1;
                }
                let add = next.get(fused).filter(|n| {
                    n.op_type == "Add"
                        && n.input.len() == 2
                        && n.input.iter().any(|i| i == last)
                        && self.readers.get(last) == Some(&1)
                });
                if let Some(add) = add {
                    let other = add.input.iter().find(|i| *i != last);
                    if let Some(&(other, other_kind)) = other.and_then(|o| self.ids.get(o.as_str()))
                        && other_kind == out_kind
                    {
                        add_to = Some(other);
                        last = single_output(add)?;
                        fused += 1;
                    }
                }
                if let Some(r) = sole_reader(last, fused).filter(|n| n.op_type == "Relu") {
                    last = single_output(r)?;
                    relu = true;
                    fused += 1;
                }
                let conv = candle_conv(&weights, [co, ci, k], &bias, stride, pad)
                    .and_then(|conv| PackedConv::new(&conv, affine.as_ref(), relu))
                    .map_err(|e| bad(&e.to_string()))?;
                let out = self.define(last, out_kind);
                let step = Step::Conv {
                    conv,
                    hw: (h, w),
                    x,
                    add_to,
                    out,
                };
                (None, step)
            }
            "BatchNormalization" => {
                let Kind::Map { c, .. } = kind else {
                    return Err(bad("input is not a map"));
                };
                let affine = self.batch_norm(node, c)?;
                let mut last = out_name;
                if let Some(r) = sole_reader(last, 0).filter(|n| n.op_type == "Relu") {
                    last = single_output(r)?;
                    fused += 1;
                }
                let relu = fused == 1;
                let out = self.define(last, kind);
                (
                    None,
                    Step::Affine {
                        affine,
                        relu,
                        x,
                        out,
                    },
                )
            }
            "MaxPool" => {
                let Kind::Map { c, h, w } = kind else {
                    return Err(bad("input is not a map"));
                };
                check_ints(node, "kernel_shape", &[2, 2])?;
                check_ints(node, "strides", &[2, 2])?;
                check_ints(node, "dilations", &[1, 1])?;
                if uniform(node, "pads", 4, 0)? != 0
                    || attr(node, "ceil_mode").is_some_and(|a| a.i != 0)
                    || attr(node, "storage_order").is_some_and(|a| a.i != 0)
                    || attr(node, "auto_pad").is_some_and(|a| !a.s.is_empty() && a.s != b"NOTSET")
                {
                    return Err(bad("padding, ceil mode or another storage order"));
                }
                let out_kind = Kind::Map {
                    c,
                    h: h / 2,
                    w: w / 2,
                };
                (
                    Some(out_kind),
                    Step::MaxPool {
                        hwc: (h, w, c),
                        x,
                        out: 0,
                    },
                )
            }
            "GlobalAveragePool" => {
                let Kind::Map { c, .. } = kind else {
                    return Err(bad("input is not a map"));
                };
                (
                    Some(Kind::Map { c, h: 1, w: 1 }),
                    Step::GlobalAveragePool { c, x, out: 0 },
                )
            }
            "Flatten" | "Reshape" => {
                let Kind::Map { c, h, w } = kind else {
                    return Err(bad("input is not a map"));
                };
                if op == "Flatten" && attr(node, "axis").is_some_and(|a| a.i != 1) {
                    return Err(bad("axis other than 1"));
                }
                if op == "Reshape" {
                    let shape = self.constant(node, 1)?.ints;
                    let n = (c * h * w) as i64;
                    let to_row = match shape[..] {
                        [a, b] => matches!(a, -1..=1) && (b == n || (b == -1 && a != -1)),
                        _ => false,
                    };
                    if !to_row {
                        return Err(bad("a reshape other than to [1, n]"));
                    }
                }
                let out_kind = Kind::Vector {
                    n: c * h * w,
                    from: Some((c, h, w)),
                };
                return self.alias(out_name, x, out_kind);
            }
            "Transpose" => {
                let Kind::Nhwc { c, h, w } = kind else {
                    return Err(bad("a transpose of anything but the NHWC input"));
                };
                check_ints(node, "perm", &[0, 3, 1, 2])?;
                return self.alias(out_name, x, Kind::Map { c, h, w });
            }
            "Gemm" | "MatMul" => {
                let Kind::Vector { n, from } = kind else {
                    return Err(bad("input is not a vector"));
                };
                let trans_b = op == "Gemm" && attr(node, "transB").is_some_and(|a| a.i == 1);
                if op == "Gemm" && attr(node, "transA").is_some_and(|a| a.i != 0) {
                    return Err(bad("transA"));
                }
                let alpha = attr(node, "alpha").map_or(1.0, |a| a.f);
                let beta = attr(node, "beta").map_or(1.0, |a| a.f);
                let Constant {
                    dims: bdims,
                    floats: b,
                    ..
                } = self.constant(node, 1)?;
                let [r, s] = bdims[..] else {
                    return Err(bad("weight is not 2-D"));
                };
                let (n_out, n_in) = if trans_b {
                    (r as usize, s as usize)
                } else {
                    (s as usize, r as usize)
                };
                if n_in != n {
                    return Err(bad("weight does not fit its input"));
                }
                // Row-major `out × in`.
                let weight: Vec<f32> = (0..n_out * n_in)
                    .map(|i| {
                        let (o, k) = (i / n_in, i % n_in);
                        alpha
                            * if trans_b {
                                b[o * n_in + k]
                            } else {
                                b[k * n_out + o]
                            }
                    })
                    .collect();
                let mut bias = vec![0.0; n_out];
                if op == "Gemm" && node.input.get(2).is_some_and(|c| !c.is_empty()) {
                    let c = self.constant(node, 2)?.floats;
                    match c.len() {
                        1 => bias.iter_mut().for_each(|v| *v = beta * c[0]),
                        l if l == n_out => bias.iter_mut().zip(&c).for_each(|(v, c)| *v = beta * c),
                        _ => return Err(bad("bias does not fit")),
                    }
                }
                let mut last = out_name;
                if let Some(r) = sole_reader(last, 0).filter(|n| n.op_type == "Relu") {
                    last = single_output(r)?;
                    fused += 1;
                }
                let relu = fused == 1;
                let linear = candle_linear(&weight, n_out, n_in, &bias)
                    .and_then(|l| PackedLinear::new(&l, from.filter(|&(_, h, w)| h * w > 1), relu))
                    .map_err(|e| bad(&e.to_string()))?;
                let out = self.define(
                    last,
                    Kind::Vector {
                        n: n_out,
                        from: None,
                    },
                );
                (None, Step::Linear { linear, x, out })
            }
            "Add" | "Sub" | "Mul" | "Div" => {
                if let Some(&(b, b_kind)) = node.input.get(1).and_then(|b| self.ids.get(b.as_str()))
                {
                    if op != "Add" || b_kind != kind {
                        return Err(bad(
                            "two computed operands of different shapes, or not added",
                        ));
                    }
                    (Some(kind), Step::Add { a: x, b, out: 0 })
                } else {
                    let c = self.constant(node, 1)?.floats;
                    match (op, c.len()) {
                        (_, 1) => {
                            let f = match op {
                                "Add" => Unary::Affine(1.0, c[0]),
                                "Sub" => Unary::Affine(1.0, -c[0]),
                                "Mul" => Unary::Affine(c[0], 0.0),
                                _ => Unary::Affine(1.0 / c[0], 0.0),
                            };
                            (Some(kind), Step::Unary { f, x, out: 0 })
                        }
                        ("Add", l) if matches!(kind, Kind::Vector { n, from: None } if n == l) => {
                            (Some(kind), Step::AddConst { bias: c, x, out: 0 })
                        }
                        _ => return Err(bad("a constant operand other than a scalar")),
                    }
                }
            }
            "Relu" => (
                Some(kind),
                Step::Unary {
                    f: Unary::Relu,
                    x,
                    out: 0,
                },
            ),
            "Tanh" => (
                Some(kind),
                Step::Unary {
                    f: Unary::Tanh,
                    x,
                    out: 0,
                },
            ),
            "Sigmoid" => (
                Some(kind),
                Step::Unary {
                    f: Unary::Sigmoid,
                    x,
                    out: 0,
                },
            ),
            "Identity" | "Dropout" => return self.alias(out_name, x, kind),
            _ => return Err(bad("not an op rivernav's kernels run")),
        };
        let step = match step_kind {
            Some(k) => with_output(step, self.define(out_name, k)),
            None => step,
        };
        self.steps.push(step);
        Ok(fused)
    }

    /// `name` for the buffer `x`, holding `kind`.
    fn alias(&mut self, name: &'a str, x: usize, kind: Kind) -> Result<usize, String> {
        self.ids.insert(name, (x, kind));
        Ok(0)
    }

    /// The computed value read as input `i` of `node`, and what it holds.
    fn value(&self, node: &NodeProto, i: usize) -> Result<(usize, Kind), String> {
        node.input
            .get(i)
            .and_then(|name| self.ids.get(name.as_str()).copied())
            .ok_or_else(|| {
                format!(
                    "{} '{}': input {i} is not computed",
                    node.op_type, node.name
                )
            })
    }

    /// The constant read as input `i` of `node`.
    fn constant(&self, node: &NodeProto, i: usize) -> Result<Constant, String> {
        node.input
            .get(i)
            .and_then(|name| self.constants.get(name.as_str()).cloned())
            .ok_or_else(|| {
                format!(
                    "{} '{}': input {i} is not a constant",
                    node.op_type, node.name
                )
            })
    }

    fn define(&mut self, name: &'a str, kind: Kind) -> usize {
        let id = self.values;
        self.values += 1;
        self.ids.insert(name, (id, kind));
        id
    }

    /// An evaluation-mode batch norm over `c` channels as a per-channel affine map.
    fn batch_norm(&self, node: &NodeProto, c: usize) -> Result<ChannelAffine, String> {
        let bad = |what: &str| format!("BatchNormalization '{}': {what}", node.name);
        if attr(node, "training_mode").is_some_and(|a| a.i != 0) || node.output.len() != 1 {
            return Err(bad("training mode"));
        }
        let eps = attr(node, "epsilon").map_or(1e-5, |a| a.f);
        let mut params = Vec::new();
        for i in 1..=4 {
            let v = self.constant(node, i)?.floats;
            if v.len() != c {
                return Err(bad("parameters do not fit the channels"));
            }
            params.push(v);
        }
        let [gamma, beta, mean, var] = &params[..] else {
            unreachable!("four parameters were read");
        };
        let scale: Vec<f32> = gamma
            .iter()
            .zip(var)
            .map(|(g, v)| g / (v + eps).sqrt())
            .collect();
        let shift = beta
            .iter()
            .zip(mean)
            .zip(&scale)
            .map(|((b, m), s)| b - s * m)
            .collect();
        Ok(ChannelAffine::new(scale, shift))
    }
}

/// `step` writing to `out`.
fn with_output(step: Step, out: usize) -> Step {
    match step {
        Step::MaxPool { hwc, x, .. } => Step::MaxPool { hwc, x, out },
        Step::GlobalAveragePool { c, x, .. } => Step::GlobalAveragePool { c, x, out },
        Step::Add { a, b, .. } => Step::Add { a, b, out },
        Step::AddConst { bias, x, .. } => Step::AddConst { bias, x, out },
        Step::Unary { f, x, .. } => Step::Unary { f, x, out },
        other => other,
    }
}

fn single_output(node: &NodeProto) -> Result<&str, String> {
    match &node.output[..] {
        [o] => Ok(o),
        _ => Err(format!(
            "{} '{}': more than one output",
            node.op_type, node.name
        )),
    }
}

fn attr<'n>(node: &'n NodeProto, name: &str) -> Option<&'n pb::AttributeProto> {
    node.attribute.iter().find(|a| a.name == name)
}

/// Checks that the ints attribute `name` is absent or `want`.
fn check_ints(node: &NodeProto, name: &str, want: &[i64]) -> Result<(), String> {
    match attr(node, name) {
        Some(a) if a.ints != want => Err(format!(
            "{} '{}': {name} {:?} (rivernav's kernels run {want:?})",
            node.op_type, node.name, a.ints
        )),
        _ => Ok(()),
    }
}

/// The one value of the ints attribute `name` (`len` equal entries), else `default`.
fn uniform(node: &NodeProto, name: &str, len: usize, default: i64) -> Result<usize, String> {
    let v = match attr(node, name) {
        Some(a) if a.ints.len() == len && a.ints.iter().all(|&v| v == a.ints[0]) => a.ints[0],
        Some(a) => {
            return Err(format!(
                "{} '{}': {name} {:?} not all equal",
                node.op_type, node.name, a.ints
            ));
        }
        None => default,
    };
    usize::try_from(v).map_err(|_| format!("{} '{}': {name} {v}", node.op_type, node.name))
}

fn dims4(dims: &[i64]) -> Option<[usize; 4]> {
    let [a, b, c, d] = dims[..] else {
        return None;
    };
    Some([a, b, c, d].map(|v| v.max(0) as usize))
}

/// An initializer or a `Constant` node's tensor.
fn tensor(t: &pb::TensorProto) -> Result<Constant, String> {
    if t.data_location == Some(1) {
        return Err(format!("tensor '{}' is stored outside the file", t.name));
    }
    let n: i64 = t.dims.iter().product();
    let (floats, ints) = match t.data_type {
        FLOAT if !t.raw_data.is_empty() => (
            t.raw_data
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect(),
            Vec::new(),
        ),
        FLOAT => (t.float_data.clone(), Vec::new()),
        INT64 if !t.raw_data.is_empty() => (
            Vec::new(),
            t.raw_data
                .chunks_exact(8)
                .map(|b| i64::from_le_bytes(b.try_into().expect("8 bytes")))
                .collect(),
        ),
        INT64 => (Vec::new(), t.int64_data.clone()),
        other => return Err(format!("tensor '{}' of ONNX type {other}", t.name)),
    };
    if floats.len().max(ints.len()) as i64 != n {
        return Err(format!(
            "tensor '{}' holds a wrong number of values",
            t.name
        ));
    }
    Ok(Constant {
        dims: t.dims.clone(),
        floats,
        ints,
    })
}

fn candle_conv(
    weights: &[f32],
    [co, ci, k]: [usize; 3],
    bias: &[f32],
    stride: usize,
    pad: usize,
) -> candle_core::Result<candle_nn::Conv2d> {
    let w = Tensor::from_slice(weights, (co, ci, k, k), &Device::Cpu)?;
    let b = Tensor::from_slice(bias, co, &Device::Cpu)?;
    let config = candle_nn::Conv2dConfig {
        padding: pad,
        stride,
        ..Default::default()
    };
    Ok(candle_nn::Conv2d::new(w, Some(b), config))
}

fn candle_linear(
    weights: &[f32],
    n_out: usize,
    n_in: usize,
    bias: &[f32],
) -> candle_core::Result<candle_nn::Linear> {
    let w = Tensor::from_slice(weights, (n_out, n_in), &Device::Cpu)?;
    let b = Tensor::from_slice(bias, n_out, &Device::Cpu)?;
    Ok(candle_nn::Linear::new(w, Some(b)))
}
