//! The policy as ONNX: writing it from trained weights, and running it through tract, the same
//! inference path as the companion.
//!
//! The file has one input `depth`, float32 `[N, 4, 24, 32]` (the observation stack, oldest frame
//! first, depths normalised by the contract's pipeline), and one output `q`, float32 `[N, 10]`
//! (Q-values in the order of the contract's action table). The graph is
//! `Conv→Relu→Conv→Relu→Conv→Relu→Flatten→Gemm→Relu→Gemm`, opset 13 (an ensemble: one such chain
//! per member, names prefixed `m0.`, `m1.`, …, and a `Mean` of their Q-values): the dueling head
//! `V + A − mean(A)` is linear in the hidden layer and leaves as one `Gemm` (see
//! [`NetWeights::folded_q_head`]). It is built directly as ONNX protobuf with tract's generated
//! message types, so no exporter version decides which operators appear.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use depthnav_contract::{NUM_ACTIONS, ObservationSpec};
use prost::Message;
use tract_onnx::pb;
use tract_onnx::prelude::*;

use crate::net::{CONVS, DenseWeights, NetWeights};

/// Name of the graph's input.
pub const INPUT_NAME: &str = "depth";
/// Name of the graph's output.
pub const OUTPUT_NAME: &str = "q";
/// ONNX operator set the graph is written for.
pub const OPSET: i64 = 13;

fn tensor(name: &str, dims: &[usize], data: &[f32]) -> pb::TensorProto {
    assert_eq!(
        dims.iter().product::<usize>(),
        data.len(),
        "tensor {name} has the wrong number of values"
    );
    pb::TensorProto {
        name: name.into(),
        dims: dims.iter().map(|&d| d as i64).collect(),
        data_type: pb::tensor_proto::DataType::Float as i32,
        raw_data: data.iter().flat_map(|v| v.to_le_bytes()).collect(),
        ..Default::default()
    }
}

fn ints(name: &str, values: &[i64]) -> pb::AttributeProto {
    pb::AttributeProto {
        name: name.into(),
        r#type: pb::attribute_proto::AttributeType::Ints as i32,
        ints: values.to_vec(),
        ..Default::default()
    }
}

fn int(name: &str, value: i64) -> pb::AttributeProto {
    pb::AttributeProto {
        name: name.into(),
        r#type: pb::attribute_proto::AttributeType::Int as i32,
        i: value,
        ..Default::default()
    }
}

fn node(
    op: &str,
    inputs: &[&str],
    output: &str,
    attribute: Vec<pb::AttributeProto>,
) -> pb::NodeProto {
    pb::NodeProto {
        op_type: op.into(),
        name: output.into(),
        input: inputs.iter().map(|s| s.to_string()).collect(),
        output: vec![output.into()],
        attribute,
        ..Default::default()
    }
}

fn value_info(name: &str, dims: &[Option<usize>]) -> pb::ValueInfoProto {
    use pb::tensor_shape_proto::{Dimension, dimension::Value};
    let dim = dims
        .iter()
        .map(|d| Dimension {
            value: Some(match d {
                Some(n) => Value::DimValue(*n as i64),
                None => Value::DimParam("N".into()),
            }),
            ..Default::default()
        })
        .collect();
    pb::ValueInfoProto {
        name: name.into(),
        r#type: Some(pb::TypeProto {
            value: Some(pb::type_proto::Value::TensorType(pb::type_proto::Tensor {
                elem_type: pb::tensor_proto::DataType::Float as i32,
                shape: Some(pb::TensorShapeProto { dim }),
            })),
            ..Default::default()
        }),
        ..Default::default()
    }
}

/// A `Gemm` node `output = input · W + b` with its two initializers.
fn dense(
    nodes: &mut Vec<pb::NodeProto>,
    init: &mut Vec<pb::TensorProto>,
    name: &str,
    input: &str,
    output: &str,
    d: &DenseWeights,
    [d_in, d_out]: [usize; 2],
) {
    let (w, b) = (format!("{name}.weight"), format!("{name}.bias"));
    init.push(tensor(&w, &[d_in, d_out], &d.weight));
    init.push(tensor(&b, &[d_out], &d.bias));
    nodes.push(node("Gemm", &[input, &w, &b], output, vec![]));
}

/// The nodes and initializers of one network, names prefixed with `prefix`, from the graph
/// input to `output`.
fn network(
    nodes: &mut Vec<pb::NodeProto>,
    init: &mut Vec<pb::TensorProto>,
    weights: &NetWeights,
    prefix: &str,
    output: &str,
) {
    let s = &weights.shape;
    let mut x = INPUT_NAME.to_string();
    let mut c_in = s.in_channels;
    for (i, (conv, g)) in weights.convs.iter().zip(CONVS).enumerate() {
        let c_out = s.conv_channels[i];
        let (w, b) =
            (format!("{prefix}conv{}.weight", i + 1), format!("{prefix}conv{}.bias", i + 1));
        init.push(tensor(&w, &[c_out, c_in, g.kernel, g.kernel], &conv.weight));
        init.push(tensor(&b, &[c_out], &conv.bias));
        let (k, st, p) = (g.kernel as i64, g.stride as i64, g.padding as i64);
        let out = format!("{prefix}conv{}", i + 1);
        let attrs = vec![
            ints("kernel_shape", &[k, k]),
            ints("strides", &[st, st]),
            ints("pads", &[p, p, p, p]),
            ints("dilations", &[1, 1]),
            int("group", 1),
        ];
        nodes.push(node("Conv", &[&x, &w, &b], &out, attrs));
        let relu = format!("{prefix}relu{}", i + 1);
        nodes.push(node("Relu", &[&out], &relu, vec![]));
        x = relu;
        c_in = c_out;
    }
    let (flat, hidden, hidden_relu) =
        (format!("{prefix}flat"), format!("{prefix}hidden"), format!("{prefix}hidden_relu"));
    nodes.push(node("Flatten", &[&x], &flat, vec![int("axis", 1)]));
    dense(nodes, init, &hidden, &flat, &hidden, &weights.hidden, [s.flat_features(), s.hidden]);
    nodes.push(node("Relu", &[&hidden], &hidden_relu, vec![]));
    let q_head = weights.folded_q_head();
    let head = format!("{prefix}q_head");
    dense(nodes, init, &head, &hidden_relu, output, &q_head, [s.hidden, NUM_ACTIONS]);
}

/// The ONNX model of `weights`, serialised.
pub fn onnx_bytes(weights: &NetWeights) -> Vec<u8> {
    ensemble_bytes(std::slice::from_ref(weights))
}

/// The ONNX model whose Q-values are the mean of `members`' (one member: that network alone,
/// with the same node names as [`onnx_bytes`]). Averaging the Q-estimates of several learned
/// networks lowers the variance of the greedy policy (Averaged-DQN, Anschel et al. 2017).
///
/// # Panics
/// If `members` is empty or their shapes differ.
pub fn ensemble_bytes(members: &[NetWeights]) -> Vec<u8> {
    let s = &members[0].shape;
    assert!(members.iter().all(|m| m.shape == *s), "ensemble members differ in shape");
    let mut nodes = Vec::new();
    let mut init = Vec::new();
    if let [one] = members {
        network(&mut nodes, &mut init, one, "", OUTPUT_NAME);
    } else {
        let outputs: Vec<String> =
            (0..members.len()).map(|i| format!("m{i}.{OUTPUT_NAME}")).collect();
        for (i, (member, output)) in members.iter().zip(&outputs).enumerate() {
            network(&mut nodes, &mut init, member, &format!("m{i}."), output);
        }
        let inputs: Vec<&str> = outputs.iter().map(String::as_str).collect();
        nodes.push(node("Mean", &inputs, OUTPUT_NAME, vec![]));
    }

    let graph = pb::GraphProto {
        name: "d3qn".into(),
        node: nodes,
        initializer: init,
        input: vec![value_info(
            INPUT_NAME,
            &[None, Some(s.in_channels), Some(s.height), Some(s.width)],
        )],
        output: vec![value_info(OUTPUT_NAME, &[None, Some(NUM_ACTIONS)])],
        doc_string: "D3QN depth policy: input normalised depth stack, output Q-values per action"
            .into(),
        ..Default::default()
    };
    let meta = |k: &str, v: String| pb::StringStringEntryProto { key: k.into(), value: v };
    let model = pb::ModelProto {
        ir_version: 8,
        opset_import: vec![pb::OperatorSetIdProto { domain: String::new(), version: OPSET }],
        producer_name: "depthnav-train".into(),
        producer_version: env!("CARGO_PKG_VERSION").into(),
        graph: Some(graph),
        metadata_props: vec![
            meta(
                "depthnav.input",
                format!("{INPUT_NAME} float32 [N,{},{},{}]", s.in_channels, s.height, s.width),
            ),
            meta(
                "depthnav.output",
                format!(
                    "{OUTPUT_NAME} float32 [N,{NUM_ACTIONS}], depthnav_contract::ACTIONS order"
                ),
            ),
        ],
        ..Default::default()
    };
    model.encode_to_vec()
}

/// Writes the ONNX model of `members` (one network, or the mean of several:
/// [`ensemble_bytes`]) to `path`, creating its directory.
pub fn export(members: &[NetWeights], path: &Path) -> std::io::Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    std::fs::write(path, ensemble_bytes(members))
}

/// Why a model cannot be loaded or run.
#[derive(Debug, thiserror::Error)]
pub enum PolicyError {
    /// The file cannot be read.
    #[error("cannot read model {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// tract cannot parse or optimise the file: not ONNX, or damaged.
    #[error("model {path} is not a loadable ONNX model: {message}")]
    Load {
        /// The file.
        path: PathBuf,
        /// tract's explanation.
        message: String,
    },
    /// The model's input or output is not the policy's.
    #[error("model {path} has {what} {got}, expected {expected}")]
    Shape {
        /// The file.
        path: PathBuf,
        /// "input" or "output".
        what: &'static str,
        /// Shape found.
        got: String,
        /// Shape required.
        expected: String,
    },
    /// The observations passed do not make whole inputs.
    #[error("{got} floats are not a whole number of {per} -float observations")]
    BadBatch {
        /// Floats passed.
        got: usize,
        /// Floats per observation.
        per: usize,
    },
    /// Running the graph failed.
    #[error("running the model failed: {0}")]
    Run(String),
}

/// An ONNX policy ready to run: loaded, checked against the observation spec, optimised once.
#[derive(Debug, Clone)]
pub struct Policy {
    plan: Arc<TypedRunnableModel>,
    spec: ObservationSpec,
}

/// Dimensions of a declared graph input or output: `Some(n)` fixed, `None` symbolic or unknown.
fn declared_dims(info: &pb::ValueInfoProto) -> Option<(i32, Vec<Option<i64>>)> {
    use pb::tensor_shape_proto::dimension::Value;
    let Some(pb::type_proto::Value::TensorType(t)) = info.r#type.as_ref()?.value.as_ref() else {
        return None;
    };
    let dims = t.shape.as_ref()?.dim.iter().map(|d| match d.value {
        Some(Value::DimValue(n)) => Some(n),
        _ => None,
    });
    Some((t.elem_type, dims.collect()))
}

fn show_dims(dims: &[Option<i64>]) -> String {
    let d: Vec<String> = dims.iter().map(|d| d.map_or("N".into(), |n| n.to_string())).collect();
    format!("[{}]", d.join(", "))
}

/// Checks the graph's declared input and output against the policy's before tract infers shapes,
/// so a model for another camera or action table is named as such.
fn check_declared_io(
    proto: &pb::ModelProto,
    spec: &ObservationSpec,
    path: &Path,
) -> Result<(), PolicyError> {
    let Some(graph) = proto.graph.as_ref() else {
        return Err(PolicyError::Load {
            path: path.into(),
            message: "the file holds no graph".into(),
        });
    };
    let init: Vec<&str> = graph.initializer.iter().map(|t| t.name.as_str()).collect();
    let inputs: Vec<&pb::ValueInfoProto> =
        graph.input.iter().filter(|i| !init.contains(&i.name.as_str())).collect();
    let float = pb::tensor_proto::DataType::Float as i32;
    let expected_in = format!("F32 [N, {}, {}, {}]", spec.stack, spec.height, spec.width);
    let want_in = [spec.stack, spec.height, spec.width].map(|d| Some(d as i64));
    let input = inputs.first().and_then(|i| declared_dims(i));
    let in_ok = inputs.len() == 1
        && matches!(&input, Some((t, d)) if *t == float && d.len() == 4 && d[1..] == want_in);
    if !in_ok {
        let got = match &input {
            Some((t, d)) => {
                format!("{} input(s), the first of ONNX type {t} {}", inputs.len(), show_dims(d))
            }
            None => format!("{} input(s), the first without a tensor shape", inputs.len()),
        };
        return Err(PolicyError::Shape {
            path: path.into(),
            what: "input",
            got,
            expected: expected_in,
        });
    }
    let output = graph.output.first().and_then(declared_dims);
    let out_ok = graph.output.len() == 1
        && matches!(&output, Some((t, d)) if *t == float && d.len() == 2 && d[1] == Some(NUM_ACTIONS as i64));
    if !out_ok {
        let got = output.map_or("no tensor shape".into(), |(_, d)| show_dims(&d));
        return Err(PolicyError::Shape {
            path: path.into(),
            what: "output",
            got,
            expected: format!("F32 [N, {NUM_ACTIONS}]"),
        });
    }
    Ok(())
}

fn dims_string(shape: &ShapeFact) -> String {
    format!("{shape:?}")
}

impl Policy {
    /// Loads the model at `path` for observations of `spec`.
    pub fn load(path: &Path, spec: ObservationSpec) -> Result<Self, PolicyError> {
        let bytes =
            std::fs::read(path).map_err(|source| PolicyError::Io { path: path.into(), source })?;
        Self::from_bytes(&bytes, spec, path)
    }

    /// Loads a model from its bytes (`path` only names it in errors).
    pub fn from_bytes(
        bytes: &[u8],
        spec: ObservationSpec,
        path: &Path,
    ) -> Result<Self, PolicyError> {
        let load =
            |e: TractError| PolicyError::Load { path: path.into(), message: format!("{e:#}") };
        let proto = pb::ModelProto::decode(bytes).map_err(|e| PolicyError::Load {
            path: path.into(),
            message: format!("not ONNX protobuf: {e}"),
        })?;
        check_declared_io(&proto, &spec, path)?;
        let model = onnx().model_for_read(&mut &bytes[..]).map_err(load)?;
        let typed = model.into_typed().map_err(load)?;
        let expected_in = [spec.stack, spec.height, spec.width];
        let input = typed.input_fact(0).map_err(load)?.clone();
        let in_ok = input.rank() == 4
            && input
                .shape
                .iter()
                .skip(1)
                .zip(expected_in)
                .all(|(d, e)| d.to_i64().ok() == Some(e as i64));
        if !in_ok || input.datum_type != f32::datum_type() || typed.inputs.len() != 1 {
            return Err(PolicyError::Shape {
                path: path.into(),
                what: "input",
                got: format!("{:?} {}", input.datum_type, dims_string(&input.shape)),
                expected: format!("F32 [N, {}, {}, {}]", spec.stack, spec.height, spec.width),
            });
        }
        let output = typed.output_fact(0).map_err(load)?.clone();
        let out_ok =
            output.rank() == 2 && output.shape[1].to_i64().ok() == Some(NUM_ACTIONS as i64);
        if !out_ok || typed.outputs.len() != 1 {
            return Err(PolicyError::Shape {
                path: path.into(),
                what: "output",
                got: dims_string(&output.shape),
                expected: format!("[N, {NUM_ACTIONS}]"),
            });
        }
        let plan = typed.into_optimized().map_err(load)?.into_runnable().map_err(load)?;
        Ok(Self { plan, spec })
    }

    /// The observation spec the model was checked against.
    pub fn spec(&self) -> &ObservationSpec {
        &self.spec
    }

    /// Q-values `[n, 10]`, row-major, for `obs` holding `n` observations back to back.
    pub fn q_values(&self, obs: &[f32]) -> Result<Vec<f32>, PolicyError> {
        let per = self.spec.observation_len();
        if obs.is_empty() || !obs.len().is_multiple_of(per) {
            return Err(PolicyError::BadBatch { got: obs.len(), per });
        }
        let n = obs.len() / per;
        let input =
            Tensor::from_shape(&[n, self.spec.stack, self.spec.height, self.spec.width], obs)
                .map_err(|e| PolicyError::Run(format!("{e:#}")))?;
        let out =
            self.plan.run(tvec!(input.into())).map_err(|e| PolicyError::Run(format!("{e:#}")))?;
        let q =
            out[0].to_plain_array_view::<f32>().map_err(|e| PolicyError::Run(format!("{e:#}")))?;
        Ok(q.iter().copied().collect())
    }
}
