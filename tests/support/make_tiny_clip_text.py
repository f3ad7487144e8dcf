#!/usr/bin/python3
"""Writes a tiny CLIP-like text tower as an "export-like" ONNX graph, for text_encoder_test.

The graph has what torch.onnx.export makes of CLIP's encode_text (OpenAI's model.py) and what
OpenCV 4.6 cannot run as is: an int64 token-id input with a dynamic batch axis, the token
embedding as a Gather on it, the positional embedding Add, the NLD -> LND permutes, one
residual attention block (LayerNormalization, fused q/k/v projection sliced apart, head
reshapes computed from Shape at run time, the causal mask as a broadcast -inf constant, Softmax,
an out-projection Gemm with transB=0, QuickGELU MLP), ln_final, and the pooling at
argmax(token ids) through a flattened Gather followed by the text projection.

It also writes, for each token sequence given with --ids, CLIP's text feature computed in numpy
(the pooled, projected and L2-normalised vector), one line of floats per sequence, to
expected.txt. Only python3, numpy and python3-onnx are needed.
"""

import argparse
import os
import sys

import numpy as np

try:
    import onnx
    from onnx import TensorProto, helper, numpy_helper
except ImportError:  # the test reports this as a failure with the reason
    sys.stderr.write("make_tiny_clip_text.py: the python3 'onnx' module is missing "
                     "(Debian package python3-onnx, see launch_scripts/setup.sh)\n")
    sys.exit(3)

EPS = 1e-5  # CLIP's LayerNorm epsilon
QUICK_GELU = 1.702  # CLIP's QuickGELU: x * sigmoid(1.702 x)


def layer_norm(x, g, b):
    m = x.mean(-1, keepdims=True)
    v = ((x - m) ** 2).mean(-1, keepdims=True)
    return (x - m) / np.sqrt(v + EPS) * g + b


def softmax(x):
    e = np.exp(x - x.max(-1, keepdims=True))
    return e / e.sum(-1, keepdims=True)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out-dir", required=True)
    p.add_argument("--vocab-size", type=int, required=True)
    p.add_argument("--width", type=int, default=8)
    p.add_argument("--heads", type=int, default=2)
    p.add_argument("--dim", type=int, default=6, help="output (projection) dimension")
    p.add_argument("--context-length", type=int, default=77)
    p.add_argument("--output", choices=["pooled", "hidden"], default="pooled",
                   help="pooled: [B,E] at argmax(ids) as CLIP's encode_text; hidden: [B,L,E]")
    p.add_argument("--ids", action="append", default=[],
                   help="comma-separated token ids (context-length of them) for expected.txt")
    p.add_argument("--opset", type=int, default=17)
    p.add_argument("--seed", type=int, default=7)
    a = p.parse_args()

    V, W, H, E, L = a.vocab_size, a.width, a.heads, a.dim, a.context_length
    hd = W // H
    rng = np.random.default_rng(a.seed)

    def rand(*shape, scale=0.5):
        return (rng.standard_normal(shape) * scale).astype(np.float32)

    w = {
        "token_embedding.weight": rand(V, W),
        "positional_embedding": rand(L, W, scale=0.1),
        "ln_1.weight": (1 + rand(W, scale=0.1)), "ln_1.bias": rand(W, scale=0.1),
        "attn.in_proj_weight_t": rand(W, 3 * W), "attn.in_proj_bias": rand(3 * W, scale=0.1),
        "attn.out_proj.weight_t": rand(W, W), "attn.out_proj.bias": rand(W, scale=0.1),
        "ln_2.weight": (1 + rand(W, scale=0.1)), "ln_2.bias": rand(W, scale=0.1),
        "mlp.c_fc.weight_t": rand(W, 4 * W), "mlp.c_fc.bias": rand(4 * W, scale=0.1),
        "mlp.c_proj.weight_t": rand(4 * W, W), "mlp.c_proj.bias": rand(W, scale=0.1),
        "ln_final.weight": (1 + rand(W, scale=0.1)), "ln_final.bias": rand(W, scale=0.1),
        "text_projection": rand(W, E),
    }
    mask = np.triu(np.full((L, L), -np.inf, dtype=np.float32), 1)  # CLIP's build_attention_mask

    # ---- numpy reference (batch of one, CLIP's encode_text) ----
    def reference(ids):
        x = w["token_embedding.weight"][ids] + w["positional_embedding"]  # [L, W]
        h = layer_norm(x, w["ln_1.weight"], w["ln_1.bias"])
        qkv = h @ w["attn.in_proj_weight_t"] + w["attn.in_proj_bias"]
        q, k, v = qkv[:, :W], qkv[:, W:2 * W], qkv[:, 2 * W:]
        heads = []
        for i in range(H):
            s = slice(i * hd, (i + 1) * hd)
            att = softmax(q[:, s] @ k[:, s].T * (1.0 / np.sqrt(hd)) + mask)
            heads.append(att @ v[:, s])
        x = x + np.concatenate(heads, -1) @ w["attn.out_proj.weight_t"] + w["attn.out_proj.bias"]
        h = layer_norm(x, w["ln_2.weight"], w["ln_2.bias"])
        h = h @ w["mlp.c_fc.weight_t"] + w["mlp.c_fc.bias"]
        h = h * (1 / (1 + np.exp(-QUICK_GELU * h)))
        x = x + h @ w["mlp.c_proj.weight_t"] + w["mlp.c_proj.bias"]
        x = layer_norm(x, w["ln_final.weight"], w["ln_final.bias"])
        f = x[int(np.argmax(ids))] @ w["text_projection"]
        return f / np.linalg.norm(f)

    # ---- the export-like graph ----
    nodes, inits = [], []
    counter = [0]

    def const(value, dtype=np.int64, name=None):
        counter[0] += 1
        name = name or f"const_{counter[0]}"
        inits.append(numpy_helper.from_array(np.asarray(value, dtype=dtype), name))
        return name

    def op(kind, inputs, **attrs):
        counter[0] += 1
        out = f"{kind.lower()}_{counter[0]}"
        nodes.append(helper.make_node(kind, inputs, [out], name=f"/{kind}_{counter[0]}", **attrs))
        return out

    for name, value in w.items():
        inits.append(numpy_helper.from_array(value, name))
    inits.append(numpy_helper.from_array(mask, "attn_mask"))

    def layer_norm_op(x, prefix):
        return op("LayerNormalization", [x, prefix + ".weight", prefix + ".bias"], axis=-1,
                  epsilon=EPS)

    def dim_of(x, i):  # Shape -> Gather: the run-time size of axis i, as [1]
        return op("Unsqueeze", [op("Gather", [op("Shape", [x]), const(i)], axis=0), const([0])])

    x = op("Gather", ["token_embedding.weight", "text"], axis=0)  # [B, L, W]
    x = op("Add", [x, "positional_embedding"])
    x = op("Transpose", [x], perm=[1, 0, 2])  # NLD -> LND, as CLIP's transformer runs
    # --- attention ---
    h = layer_norm_op(x, "ln_1")
    qkv = op("Add", [op("MatMul", [h, "attn.in_proj_weight_t"]), "attn.in_proj_bias"])
    seq, batch = dim_of(x, 0), dim_of(x, 1)
    bh = op("Mul", [batch, const([H])])
    head_shape = op("Concat", [seq, bh, const([hd])], axis=0)

    def heads(t):  # [L, B, W] -> [B*H, L, hd]
        return op("Transpose", [op("Reshape", [t, head_shape])], perm=[1, 0, 2])

    q = heads(op("Slice", [qkv, const([0]), const([W]), const([2])]))
    k = heads(op("Slice", [qkv, const([W]), const([2 * W]), const([2])]))
    v = heads(op("Slice", [qkv, const([2 * W]), const([3 * W]), const([2])]))
    s = op("MatMul", [op("Mul", [q, const(1.0 / np.sqrt(hd), np.float32)]),
                      op("Transpose", [k], perm=[0, 2, 1])])
    att = op("Softmax", [op("Add", [s, "attn_mask"])], axis=-1)
    o = op("Transpose", [op("MatMul", [att, v])], perm=[1, 0, 2])  # [L, B*H, hd]
    flat_shape = op("Concat", [op("Mul", [seq, batch]), const([W])], axis=0)
    o = op("Reshape", [o, flat_shape])  # [L*B, W]
    o = op("Gemm", [o, "attn.out_proj.weight_t", "attn.out_proj.bias"], transB=0)
    o = op("Reshape", [o, op("Shape", [x])])
    x = op("Add", [x, o])
    # --- MLP ---
    h = layer_norm_op(x, "ln_2")
    h = op("Add", [op("MatMul", [h, "mlp.c_fc.weight_t"]), "mlp.c_fc.bias"])
    h = op("Mul", [h, op("Sigmoid", [op("Mul", [h, const(QUICK_GELU, np.float32)])])])
    h = op("Add", [op("MatMul", [h, "mlp.c_proj.weight_t"]), "mlp.c_proj.bias"])
    x = op("Add", [x, h])
    x = op("Transpose", [x], perm=[1, 0, 2])  # LND -> NLD
    x = layer_norm_op(x, "ln_final")
    if a.output == "pooled":
        # x[arange(B), text.argmax(-1)] as torch exports it: flatten, linear index, Gather.
        eot = op("ArgMax", ["text"], axis=-1, keepdims=0)
        b = op("Squeeze", [dim_of(x, 0), const([0])])
        rows = op("Range", [const(0), b, const(1)])
        lin = op("Add", [op("Mul", [rows, op("Squeeze", [dim_of(x, 1), const([0])])]), eot])
        pooled = op("Gather", [op("Reshape", [x, const([-1, W])]), lin], axis=0)  # [B, W]
        out = op("MatMul", [pooled, "text_projection"])
        out_shape = ["batch", E]
    else:
        out = op("MatMul", [x, "text_projection"])
        out_shape = ["batch", L, E]
    nodes.append(helper.make_node("Identity", [out], ["text_features"]))

    graph = helper.make_graph(
        nodes, "tiny_clip_text",
        [helper.make_tensor_value_info("text", TensorProto.INT64, ["batch", L])],
        [helper.make_tensor_value_info("text_features", TensorProto.FLOAT, out_shape)], inits)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", a.opset)],
                              producer_name="make_tiny_clip_text")
    onnx.checker.check_model(model)
    os.makedirs(a.out_dir, exist_ok=True)
    onnx.save(model, os.path.join(a.out_dir, "export.onnx"))

    with open(os.path.join(a.out_dir, "expected.txt"), "w") as f:
        for spec in a.ids:
            ids = np.array([int(t) for t in spec.split(",")], dtype=np.int64)
            if ids.shape != (L,) or ids.min() < 0 or ids.max() >= V:
                sys.exit(f"make_tiny_clip_text.py: --ids needs {L} ids in 0..{V - 1}")
            f.write(" ".join(f"{v:.9g}" for v in reference(ids)) + "\n")


if __name__ == "__main__":
    main()
