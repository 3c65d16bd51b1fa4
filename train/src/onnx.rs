//! The policy as ONNX: writing it from trained weights. It is loaded and run by
//! [`depthnav_policy::QNetwork`], the companion's runtime, which checks this interface.
//!
//! The file has one input `depth`, float32 `[N, 4, 24, 32]` (the observation stack, oldest frame
//! first, depths normalised by the contract's pipeline), and one output `q`, float32 `[N, 10]`
//! (Q-values in the order of the contract's action table). The graph is
//! `Conv→Relu→Conv→Relu→Conv→Relu→Flatten→Gemm→Relu→Gemm`, opset 13 (an ensemble: one such chain
//! per member, names prefixed `m0.`, `m1.`, …, and a `Mean` of their Q-values): the dueling head
//! `V + A − mean(A)` is linear in the hidden layer and leaves as one `Gemm` (see
//! [`NetWeights::folded_q_head`]). It is built directly as ONNX protobuf with tract's generated
//! message types, so no exporter version decides which operators appear.

use std::path::Path;

use depthnav_contract::NUM_ACTIONS;
use prost::Message;
use tract_onnx::pb;

use crate::net::{CONVS, DenseWeights, NetWeights};

pub use depthnav_policy::{INPUT_NAME, OUTPUT_NAME};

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
