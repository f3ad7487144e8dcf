#!/usr/bin/python3
"""Prepares a torch.onnx.export of CLIP's text tower for OpenCV 4.6 DNN (POM's onnx_clip_text).

Input: the export, with one int64 input of token ids [batch or 1, L] and one output, either the
pooled text feature [.., E] (CLIP's encode_text) or the projected hidden states [.., L, E].

Output (docs/models.md, "CLIP text tower"):
  OUT.onnx            takes the embedded tokens [1, L, W] float32 (token_embedding[ids], the
                      positional embedding NOT added: it stays inside the graph) and gives the
                      hidden states after ln_final and the text projection, [1, L, E], for every
                      position. POM takes the row at argmax(ids) (CLIP's pooling) and normalises.
  OUT.token_embedding.npy   the token embedding table [vocabulary size, W], float32.

What is rewritten, because OpenCV 4.6's ONNX importer cannot load it otherwise: the token-id
input becomes the embedded-token input (the lookup Gather is cut out), the pooling at argmax
is cut out (the projection then applies to every position), every shape is fixed (batch 1),
constant subgraphs (Shape, Gather, Concat, Range, the attention mask, ...) are evaluated with
numpy and replaced by their values, LayerNormalization is decomposed into
ReduceMean/Sub/Pow/Sqrt/Div/Mul/Add, constants of elementwise ops are broadcast to the full
shape of the other operand, and Gemm gets transB=1 (its weight transposed).

Needs only python3, numpy and python3-onnx (Debian: /usr/bin/python3).
"""

import argparse
import math
import sys

import numpy as np

try:
    import onnx
    from onnx import TensorProto, helper, numpy_helper, shape_inference
except ImportError:
    sys.stderr.write("prepare_clip_text.py: the python3 'onnx' module is missing "
                     "(Debian package python3-onnx)\n")
    sys.exit(3)

EMBEDDED_INPUT = "embedded_tokens"


class PrepareError(Exception):
    pass


# ------------------------------------------------------------------------------------------
# Constant folding: a numpy evaluator for the ops torch puts in shape computations and masks.

def _attr(node, name, default=None):
    for a in node.attribute:
        if a.name == name:
            return helper.get_attribute_value(a)
    return default


def _axes(node, inputs, index, opset, attr_until):
    """Axes of Squeeze/Unsqueeze/Reduce*: an attribute before `attr_until`, an input after."""
    if opset < attr_until:
        v = _attr(node, "axes")
        return None if v is None else [int(a) for a in v]
    return None if len(inputs) <= index or inputs[index] is None else [int(a) for a in inputs[index]]


def _slice(x, starts, ends, axes=None, steps=None):
    axes = list(range(len(starts))) if axes is None else [int(a) for a in axes]
    steps = [1] * len(starts) if steps is None else [int(s) for s in steps]
    index = [slice(None)] * x.ndim
    for s, e, ax, st in zip(starts, ends, axes, steps):
        index[ax] = slice(int(s), int(e), st)  # Python slicing clamps as ONNX does
    return x[tuple(index)]


def _reshape(x, shape, allowzero=0):
    shape = [int(s) for s in shape]
    if not allowzero:
        shape = [x.shape[i] if s == 0 else s for i, s in enumerate(shape)]
    return x.reshape(shape)


_ONNX_TO_NP = {
    TensorProto.FLOAT: np.float32, TensorProto.DOUBLE: np.float64, TensorProto.FLOAT16: np.float16,
    TensorProto.INT64: np.int64, TensorProto.INT32: np.int32, TensorProto.INT16: np.int16,
    TensorProto.INT8: np.int8, TensorProto.UINT8: np.uint8, TensorProto.BOOL: np.bool_,
}


def evaluate(node, inputs, opset):
    """Outputs of `node` for constant `inputs` (None for an absent optional input), or None
    when the op is not one this folder knows (then it is left in the graph)."""
    t = node.op_type
    x = inputs[0] if inputs else None
    binary = {"Add": np.add, "Sub": np.subtract, "Mul": np.multiply, "Equal": np.equal,
              "Less": np.less, "Greater": np.greater, "LessOrEqual": np.less_equal,
              "GreaterOrEqual": np.greater_equal, "And": np.logical_and, "Or": np.logical_or,
              "Pow": np.power, "Max": np.maximum, "Min": np.minimum}
    unary = {"Neg": np.negative, "Abs": np.abs, "Sqrt": np.sqrt, "Exp": np.exp, "Log": np.log,
             "Floor": np.floor, "Ceil": np.ceil, "Not": np.logical_not, "Reciprocal": np.reciprocal,
             "Identity": lambda v: v, "Tanh": np.tanh, "Relu": lambda v: np.maximum(v, 0),
             "Sigmoid": lambda v: 1 / (1 + np.exp(-v))}
    if t in binary:
        r = binary[t](inputs[0], inputs[1])
        return [np.asarray(r).astype(np.result_type(inputs[0]) if t == "Pow" else r.dtype)]
    if t == "Div":
        a, b = inputs
        if np.issubdtype(a.dtype, np.integer):
            return [np.asarray(np.trunc(a / b)).astype(a.dtype)]
        return [np.asarray(a / b).astype(a.dtype)]
    if t in unary:
        return [np.asarray(unary[t](x)).astype(x.dtype)]
    if t == "Cast":
        return [x.astype(_ONNX_TO_NP[_attr(node, "to")])]
    if t == "Shape":
        s = np.array(x.shape, dtype=np.int64)
        return [s[_attr(node, "start", 0):_attr(node, "end", None)]]
    if t == "Size":
        return [np.array(x.size, dtype=np.int64)]
    if t == "Gather":
        return [np.take(x, inputs[1].astype(np.int64), axis=_attr(node, "axis", 0))]
    if t == "Unsqueeze":
        axes = _axes(node, inputs, 1, opset, 13)
        r = x
        for ax in sorted(a % (x.ndim + len(axes)) for a in axes):
            r = np.expand_dims(r, ax)
        return [r]
    if t == "Squeeze":
        axes = _axes(node, inputs, 1, opset, 13)
        return [np.squeeze(x) if axes is None else np.squeeze(x, axis=tuple(axes))]
    if t == "Concat":
        return [np.concatenate([np.atleast_1d(v) for v in inputs], axis=_attr(node, "axis"))]
    if t == "Slice":
        if opset < 10:
            return [_slice(x, _attr(node, "starts"), _attr(node, "ends"), _attr(node, "axes"))]
        return [_slice(x, inputs[1], inputs[2], *(list(inputs[3:5]) + [None] * 2)[:2])]
    if t == "Reshape":
        return [_reshape(x, inputs[1], _attr(node, "allowzero", 0))]
    if t == "Flatten":
        ax = _attr(node, "axis", 1) % max(x.ndim, 1)
        return [x.reshape(int(np.prod(x.shape[:ax])), -1)]
    if t == "Transpose":
        return [np.transpose(x, _attr(node, "perm"))]
    if t == "Expand":
        return [x * np.ones([int(s) for s in inputs[1]], dtype=x.dtype)]
    if t == "Tile":
        return [np.tile(x, [int(r) for r in inputs[1]])]
    if t == "ConstantOfShape":
        v = _attr(node, "value")
        fill = numpy_helper.to_array(v) if v is not None else np.zeros(1, np.float32)
        return [np.full([int(s) for s in x], fill.reshape(-1)[0], dtype=fill.dtype)]
    if t == "Range":
        return [np.arange(inputs[0], inputs[1], inputs[2]).astype(inputs[0].dtype)]
    if t == "Where":
        return [np.where(inputs[0], inputs[1], inputs[2])]
    if t == "MatMul":
        return [np.matmul(inputs[0], inputs[1])]
    if t == "Trilu":
        k = int(inputs[1]) if len(inputs) > 1 and inputs[1] is not None else 0
        return [np.triu(x, k) if _attr(node, "upper", 1) else np.tril(x, k)]
    if t in ("ReduceProd", "ReduceSum", "ReduceMean", "ReduceMax", "ReduceMin"):
        axes = _axes(node, inputs, 1, opset, 18 if t != "ReduceSum" else 13)
        f = {"ReduceProd": np.prod, "ReduceSum": np.sum, "ReduceMean": np.mean,
             "ReduceMax": np.max, "ReduceMin": np.min}[t]
        keep = bool(_attr(node, "keepdims", 1))
        return [np.asarray(f(x, axis=None if not axes else tuple(axes), keepdims=keep))
                .astype(x.dtype)]
    if t == "ArgMax":
        r = np.argmax(x, axis=_attr(node, "axis", 0))
        if _attr(node, "keepdims", 1):
            r = np.expand_dims(r, _attr(node, "axis", 0))
        return [r.astype(np.int64)]
    if t == "Split":
        axis = _attr(node, "axis", 0)
        split = _attr(node, "split") if opset < 13 else (inputs[1] if len(inputs) > 1 else None)
        if split is None:
            return list(np.split(x, len(node.output), axis=axis))
        return list(np.split(x, np.cumsum([int(s) for s in split])[:-1], axis=axis))
    if t == "Gemm":
        a = inputs[0].T if _attr(node, "transA", 0) else inputs[0]
        b = inputs[1].T if _attr(node, "transB", 0) else inputs[1]
        r = _attr(node, "alpha", 1.0) * (a @ b)
        if len(inputs) > 2 and inputs[2] is not None:
            r = r + _attr(node, "beta", 1.0) * inputs[2]
        return [r.astype(inputs[0].dtype)]
    if t == "LayerNormalization":
        ax = _attr(node, "axis", -1) % x.ndim
        axes = tuple(range(ax, x.ndim))
        m = x.mean(axis=axes, keepdims=True)
        d = x - m
        y = d / np.sqrt((d * d).mean(axis=axes, keepdims=True) + _attr(node, "epsilon", 1e-5))
        if len(inputs) > 1 and inputs[1] is not None:
            y = y * inputs[1]
        if len(inputs) > 2 and inputs[2] is not None:
            y = y + inputs[2]
        return [y.astype(x.dtype)]
    if t == "Erf":
        return [np.vectorize(math.erf, otypes=[np.float64])(x).astype(x.dtype)]
    if t == "Softmax":
        ax = _attr(node, "axis", -1)
        e = np.exp(x - x.max(axis=ax, keepdims=True))
        return [(e / e.sum(axis=ax, keepdims=True)).astype(x.dtype)]
    return None


# ------------------------------------------------------------------------------------------

class Graph:
    """The model's graph with constants as numpy arrays (initializers and Constant nodes)."""

    def __init__(self, model):
        self.model = model
        self.g = model.graph
        self.opset = next((o.version for o in model.opset_import if o.domain in ("", "ai.onnx")),
                          None)
        if self.opset is None:
            raise PrepareError("the model imports no default ONNX opset")
        self.consts = {i.name: numpy_helper.to_array(i) for i in self.g.initializer}
        del self.g.initializer[:]
        self.nodes = []
        for n in self.g.node:
            if n.op_type == "Constant":
                self.consts[n.output[0]] = self._constant_value(n)
            else:
                self.nodes.append(n)
        self.fresh = 0

    @staticmethod
    def _constant_value(n):
        a = n.attribute[0]
        if a.name == "value":
            return numpy_helper.to_array(a.t)
        if a.name == "value_float":
            return np.array(a.f, np.float32)
        if a.name == "value_floats":
            return np.array(list(a.floats), np.float32)
        if a.name == "value_int":
            return np.array(a.i, np.int64)
        if a.name == "value_ints":
            return np.array(list(a.ints), np.int64)
        raise PrepareError(f"Constant node {n.name!r}: unsupported attribute {a.name}")

    def name(self, base):
        self.fresh += 1
        return f"{base}__prep{self.fresh}"

    def add_const(self, value, base):
        name = self.name(base)
        self.consts[name] = np.asarray(value)
        return name

    def real_inputs(self):
        return [i for i in self.g.input if i.name not in self.consts]

    def to_model(self):
        """A ModelProto of the current state (the constants in use as initializers)."""
        g = helper.make_graph(
            self.nodes, self.g.name or "clip_text", list(self.real_inputs()), list(self.g.output),
            [numpy_helper.from_array(np.ascontiguousarray(v), k) for k, v in self.consts.items()
             if self._used(k)])
        m = helper.make_model(g, opset_imports=list(self.model.opset_import),
                              producer_name="pom prepare_clip_text.py")
        m.ir_version = self.model.ir_version
        return m

    def _used(self, name):
        return any(name in n.input for n in self.nodes) or any(o.name == name
                                                              for o in self.g.output)

    def shapes(self):
        """name -> static shape (tuple) for every tensor shape inference can fix."""
        m = shape_inference.infer_shapes(self.to_model())
        out = {}
        for vi in list(m.graph.value_info) + list(m.graph.input) + list(m.graph.output):
            tt = vi.type.tensor_type
            if not tt.HasField("shape"):
                continue
            dims = []
            for d in tt.shape.dim:
                if not d.HasField("dim_value"):
                    dims = None
                    break
                dims.append(d.dim_value)
            if dims is not None:
                out[vi.name] = tuple(dims)
        for k, v in self.consts.items():
            out[k] = tuple(v.shape)
        return out

    def fold(self):
        """Evaluates every node whose inputs are constant (and Shape/Size of static tensors)
        until nothing changes. Returns the number of nodes removed."""
        removed = 0
        while True:
            shapes = self.shapes()
            changed = False
            kept = []
            for n in self.nodes:
                values = None
                if n.op_type in ("Shape", "Size") and n.input[0] in shapes:
                    # Only the shape matters: a zero-strided array costs no memory.
                    shape = shapes[n.input[0]]
                    values = evaluate(n, [np.broadcast_to(np.float32(0), shape)], self.opset)
                elif all(i == "" or i in self.consts for i in n.input):
                    values = evaluate(n, [self.consts[i] if i else None for i in n.input],
                                      self.opset)
                if values is None:
                    kept.append(n)
                    continue
                for o, v in zip(n.output, values):
                    self.consts[o] = np.asarray(v)
                changed = True
                removed += 1
            self.nodes = kept
            if not changed:
                return removed

    def producers(self):
        return {o: n for n in self.nodes for o in n.output}

    def consumers(self, name):
        return [n for n in self.nodes if name in n.input]

    def prune(self):
        """Drops the nodes that no graph output depends on."""
        prod = self.producers()
        live, stack = set(), [o.name for o in self.g.output]
        while stack:
            t = stack.pop()
            n = prod.get(t)
            if n is None or id(n) in live:
                continue
            live.add(id(n))
            stack.extend(i for i in n.input if i)
        self.nodes = [n for n in self.nodes if id(n) in live]

    def set_input(self, name, elem_type, dims):
        keep = [i for i in self.g.input if i.name != name and i.name not in self.consts]
        del self.g.input[:]
        self.g.input.extend(keep + [helper.make_tensor_value_info(name, elem_type, dims)])

    def remove_input(self, name):
        keep = [i for i in self.g.input if i.name != name]
        del self.g.input[:]
        self.g.input.extend(keep)

    def set_output(self, name, elem_type, dims):
        del self.g.output[:]
        self.g.output.extend([helper.make_tensor_value_info(name, elem_type, dims)])


def _tainted(graph, source):
    """Tensors computed from `source`."""
    out = {source}
    for n in graph.nodes:  # ONNX nodes are in topological order
        if any(i in out for i in n.input):
            out.update(n.output)
    return out


# ------------------------------------------------------------------------------------------
# The steps

def fix_input(graph, context_length):
    ins = graph.real_inputs()
    if len(ins) != 1:
        raise PrepareError(f"expected one input (the token ids), found {len(ins)}: "
                           f"{[i.name for i in ins]}")
    ids = ins[0]
    tt = ids.type.tensor_type
    if tt.elem_type not in (TensorProto.INT64, TensorProto.INT32):
        raise PrepareError(f"input {ids.name!r} is not an integer tensor of token ids")
    dims = [d.dim_value if d.HasField("dim_value") else None for d in tt.shape.dim]
    if len(dims) != 2:
        raise PrepareError(f"input {ids.name!r} has rank {len(dims)}, expected [batch, L]")
    if dims[1] is not None and dims[1] != context_length:
        raise PrepareError(f"input {ids.name!r} has length {dims[1]}, but --context-length is "
                           f"{context_length}")
    if dims[0] not in (None, 1):
        raise PrepareError(f"input {ids.name!r} has a fixed batch of {dims[0]}; export with "
                           "batch 1 or a dynamic batch axis")
    graph.set_input(ids.name, tt.elem_type, [1, context_length])
    out = graph.g.output
    if len(out) != 1:
        raise PrepareError(f"expected one output (the text feature), found {len(out)}")
    # The output's declared shape may carry the dynamic batch: let inference fill it in again.
    graph.set_output(out[0].name, out[0].type.tensor_type.elem_type, None)
    return ids.name


def cut_token_embedding(graph, ids, context_length):
    users = graph.consumers(ids)
    lookups = [n for n in users if n.op_type == "Gather" and n.input[1] == ids
               and n.input[0] in graph.consts and graph.consts[n.input[0]].ndim == 2]
    if len(lookups) != 1:
        raise PrepareError(f"expected one Gather of a 2-D constant (the token embedding) at the "
                           f"token ids, found {len(lookups)}")
    lookup = lookups[0]
    if _attr(lookup, "axis", 0) != 0:
        raise PrepareError("the token-embedding Gather is not on axis 0")
    table = graph.consts[lookup.input[0]].astype(np.float32)
    graph.nodes.remove(lookup)
    # The Gather's output becomes the input; renaming it keeps the graph's meaning.
    for n in graph.nodes:
        for k, i in enumerate(n.input):
            if i == lookup.output[0]:
                n.input[k] = EMBEDDED_INPUT
    return table


def cut_pooling(graph, ids, shapes, context_length):
    """Replaces the gather at argmax(ids) and what follows it (the projection) by the same
    per-row ops on every position. Returns the new output's name."""
    from_ids = _tainted(graph, ids)
    from_text = _tainted(graph, EMBEDDED_INPUT)
    pool = next((n for n in graph.nodes
                 if any(i in from_text for i in n.input)
                 and any(i in from_ids and i not in from_text for i in n.input)), None)
    if pool is None:
        raise PrepareError("the output is pooled but no node combines the hidden states with "
                           "an index computed from the token ids")
    if pool.op_type not in ("Gather", "GatherND", "GatherElements"):
        raise PrepareError(f"the pooling node {pool.name!r} is {pool.op_type}, expected a Gather")
    hidden = next(i for i in pool.input if i in from_text)
    hshape = shapes.get(hidden)
    if hshape is None or int(np.prod(hshape)) % context_length != 0:
        raise PrepareError(f"cannot tell the shape of the pooled hidden states {hidden!r}")
    width = int(np.prod(hshape)) // context_length
    cur = graph.name("hidden_rows")
    graph.nodes.append(helper.make_node("Reshape", [hidden, graph.add_const(
        np.array([context_length, width], np.int64), "rows_shape")], [cur]))
    # Walk from the pooled tensor to the output, re-applying its per-row ops to all rows.
    prod_out = graph.g.output[0].name
    t = pool.output[0]
    while t != prod_out:
        users = graph.consumers(t)
        if len(users) != 1:
            raise PrepareError(f"the pooled tensor {t!r} has {len(users)} users, expected a "
                               "chain of ops down to the output")
        n = users[0]
        others = [i for i in n.input if i != t and i]
        if n.op_type in ("Reshape", "Squeeze", "Unsqueeze", "Flatten", "Identity"):
            pass  # rows stay rows
        elif n.op_type == "MatMul" and n.input[0] == t and all(
                graph.consts.get(i) is not None and graph.consts[i].ndim == 2 for i in others):
            nxt = graph.name("rows_matmul")
            graph.nodes.append(helper.make_node("MatMul", [cur, others[0]], [nxt]))
            cur = nxt
        elif n.op_type in ("Add", "Mul", "Sub", "Div") and all(
                i in graph.consts and graph.consts[i].ndim <= 1 for i in others):
            nxt = graph.name("rows_" + n.op_type.lower())
            ins = [cur if i == t else i for i in n.input]
            graph.nodes.append(helper.make_node(n.op_type, ins, [nxt]))
            cur = nxt
        else:
            raise PrepareError(f"after the pooling, {n.op_type} node {n.name!r} is not a per-row "
                               "op POM can move before it; export the projected hidden states "
                               "[1, L, E] instead (docs/models.md)")
        t = n.output[0]
    out = prod_out
    # Rename the output so that the pooled chain (now dead) does not clash with it.
    final = graph.name("text_hidden")
    graph.nodes.append(helper.make_node("Reshape", [cur, graph.add_const(
        np.array([1, context_length, -1], np.int64), "hidden_shape")], [final]))
    graph.set_output(final, TensorProto.FLOAT, None)
    return out, final


def decompose_layer_norm(graph, shapes):
    """LayerNormalization -> ReduceMean/Sub/Pow/Sqrt/Div/Mul/Add. OpenCV 4.6 broadcasts the
    [.., 1] mean against its input only when the tensor is [1, N, C] (checked: [77, 1, C], as in
    CLIP's sequence-first transformer, and [77, C] fail), so the normalisation runs on the input
    reshaped to [1, leading elements, normalised elements] and is reshaped back."""
    out = []
    for n in graph.nodes:
        if n.op_type != "LayerNormalization":
            out.append(n)
            continue
        if any(o and graph.consumers(o) for o in n.output[1:]):
            raise PrepareError(f"LayerNormalization {n.name!r}: its Mean/InvStdDev outputs are used")
        x = n.input[0]
        if x not in shapes:
            raise PrepareError(f"LayerNormalization {n.name!r}: the input's shape is not static")
        shape = shapes[x]
        axis = _attr(n, "axis", -1) % len(shape)
        lead, inner = int(np.prod(shape[:axis])), int(np.prod(shape[axis:]))
        flat = (1, lead, inner)
        eps = _attr(n, "epsilon", 1e-5)
        base = (n.name or "ln").strip("/").replace("/", "_")
        nm = lambda s: graph.name(f"{base}_{s}")  # noqa: E731

        def reduce_mean(t, o):
            if graph.opset >= 18:
                return helper.make_node("ReduceMean", [t, graph.add_const(
                    np.array([2], np.int64), "axes")], [o], keepdims=1)
            return helper.make_node("ReduceMean", [t], [o], axes=[2], keepdims=1)

        def affine(i):  # scale or bias, [shape[axis:]] -> the full [1, lead, inner]
            if len(n.input) <= i or not n.input[i]:
                return None
            c = graph.consts.get(n.input[i])
            if c is None:
                raise PrepareError(f"LayerNormalization {n.name!r}: input {i} is not a constant")
            c = np.broadcast_to(c.astype(np.float32), shape[axis:]).reshape(1, 1, inner)
            return graph.add_const(np.ascontiguousarray(np.broadcast_to(c, flat)), "ln_affine")

        xf, mean, d, sq, var, ve, sd, y = (nm(s) for s in
                                          ("flat", "mean", "d", "sq", "var", "ve", "sd", "y"))
        out += [helper.make_node("Reshape", [x, graph.add_const(np.array(flat, np.int64),
                                                                "ln_flat_shape")], [xf]),
                reduce_mean(xf, mean),
                helper.make_node("Sub", [xf, mean], [d]),
                helper.make_node("Pow", [d, graph.add_const(np.array(2.0, np.float32), "two")],
                                 [sq]),
                reduce_mean(sq, var),
                helper.make_node("Add", [var, graph.add_const(np.array(eps, np.float32), "eps")],
                                 [ve]),
                helper.make_node("Sqrt", [ve], [sd]),
                helper.make_node("Div", [d, sd], [y])]
        cur = y
        for i, kind in ((1, "Mul"), (2, "Add")):
            c = affine(i)
            if c is not None:
                nxt = nm(kind.lower())
                out.append(helper.make_node(kind, [cur, c], [nxt]))
                cur = nxt
        out.append(helper.make_node("Reshape", [cur, graph.add_const(
            np.array(shape, np.int64), "ln_shape")], [n.output[0]]))
    graph.nodes = out


def fix_gemm(graph):
    for n in graph.nodes:
        if n.op_type != "Gemm":
            continue
        if _attr(n, "transA", 0):
            raise PrepareError(f"Gemm {n.name!r} has transA=1")
        b = n.input[1]
        if b not in graph.consts:
            raise PrepareError(f"Gemm {n.name!r}: the weight is not a constant")
        w = graph.consts[b].astype(np.float32) * np.float32(_attr(n, "alpha", 1.0))
        if not _attr(n, "transB", 0):
            w = w.T
        n.input[1] = graph.add_const(np.ascontiguousarray(w), "gemm_weight_t")
        if len(n.input) > 2 and n.input[2]:
            n.input[2] = graph.add_const(graph.consts[n.input[2]].astype(np.float32)
                                         * np.float32(_attr(n, "beta", 1.0)), "gemm_bias")
        keep = [a for a in n.attribute if a.name not in ("transB", "alpha", "beta")]
        del n.attribute[:]
        n.attribute.extend(keep + [helper.make_attribute("transB", 1)])


def materialise_broadcasts(graph, shapes):
    """OpenCV 4.6 adds/multiplies a constant only when it is a scalar or has the full shape of
    the other operand: broadcast every other constant to that shape."""
    for n in graph.nodes:
        if n.op_type not in ("Add", "Sub", "Mul", "Div"):
            continue
        const = [k for k, i in enumerate(n.input) if i in graph.consts]
        if len(const) != 1:
            continue
        k = const[0]
        c = graph.consts[n.input[k]]
        if c.size == 1:
            continue
        other = n.input[1 - k]
        full = shapes.get(n.output[0])
        if full is None or shapes.get(other) != full:
            raise PrepareError(f"{n.op_type} {n.name!r}: cannot broadcast its constant "
                               f"{c.shape} to the other operand's shape {shapes.get(other)}")
        if tuple(c.shape) != tuple(full):
            n.input[k] = graph.add_const(np.ascontiguousarray(np.broadcast_to(c, full)),
                                         "full")


def bypass_identities(graph):
    outputs = {o.name for o in graph.g.output}
    keep = []
    for n in graph.nodes:
        if n.op_type in ("Identity", "Dropout") and n.output[0] not in outputs:
            for m in graph.nodes:
                for k, i in enumerate(m.input):
                    if i == n.output[0]:
                        m.input[k] = n.input[0]
        else:
            keep.append(n)
    graph.nodes = keep


def run_graph(model, feeds):
    """Evaluates a whole graph with the numpy evaluator (for --check); None when it has an op
    the evaluator does not know."""
    opset = next(o.version for o in model.opset_import if o.domain in ("", "ai.onnx"))
    values = {i.name: numpy_helper.to_array(i) for i in model.graph.initializer}
    values.update(feeds)
    for n in model.graph.node:
        if n.op_type == "Constant":
            values[n.output[0]] = Graph._constant_value(n)
            continue
        outs = evaluate(n, [values[i] if i else None for i in n.input], opset)
        if outs is None:
            print(f"prepare_clip_text.py: --check skipped: no numpy evaluation of {n.op_type}")
            return None
        values.update(zip(n.output, outs))
    return [values[o.name] for o in model.graph.output]


def check(src, prepared, table, context_length, vocab_size):
    """Runs the export and the prepared graph in numpy on one made-up token sequence and
    compares the pooled features (before normalisation)."""
    rng = np.random.default_rng(0)
    n = min(context_length - 2, 10)
    ids = np.zeros((1, context_length), np.int64)
    ids[0, 0] = vocab_size - 2  # CLIP's <|startoftext|>
    ids[0, 1:n + 1] = rng.integers(0, vocab_size - 2, n)
    ids[0, n + 1] = vocab_size - 1  # <|endoftext|>, the largest id: the pooling position
    export = onnx.load(src)
    want = run_graph(export, {export.graph.input[0].name: ids.astype(
        _ONNX_TO_NP[export.graph.input[0].type.tensor_type.elem_type])})
    got = run_graph(prepared, {EMBEDDED_INPUT: table[ids]})
    if want is None or got is None:
        return
    want = want[0].reshape(-1)
    if want.size != got[0].shape[-1]:  # the export gives every position
        want = want.reshape(context_length, -1)[n + 1]
    got = got[0][0, n + 1]
    err = float(np.abs(got - want).max() / max(np.abs(want).max(), 1e-12))
    print(f"prepare_clip_text.py: check: the prepared graph matches the export within {err:.2g} "
          "(relative, numpy)")
    # float32 sums in a different order differ by ~1e-6 relative; 1e-4 is a real difference.
    if err > 1e-4:
        raise PrepareError(f"the prepared graph differs from the export by {err:.3g} (relative)")


def prepare(src, out_onnx, out_npy, context_length, run_check=True):
    model = onnx.load(src)
    graph = Graph(model)
    ids = fix_input(graph, context_length)
    graph.fold()
    table = cut_token_embedding(graph, ids, context_length)
    width = table.shape[1]
    graph.set_input(EMBEDDED_INPUT, TensorProto.FLOAT, [1, context_length, width])
    graph.fold()
    shapes = graph.shapes()
    out_name = graph.g.output[0].name
    out_shape = shapes.get(out_name)
    if out_shape is None:
        raise PrepareError(f"cannot infer the shape of output {out_name!r}")
    if len(out_shape) == 2:
        cut_pooling(graph, ids, shapes, context_length)
    elif not (len(out_shape) == 3 and out_shape[:2] == (1, context_length)):
        raise PrepareError(f"output {out_name!r} has shape {out_shape}, expected [1, E] (pooled) "
                           f"or [1, {context_length}, E] (hidden states)")
    graph.prune()
    if graph.consumers(ids):
        raise PrepareError(f"the token ids {ids!r} are still used after the cuts")
    graph.remove_input(ids)
    graph.fold()
    shapes = graph.shapes()
    decompose_layer_norm(graph, shapes)
    fix_gemm(graph)
    bypass_identities(graph)
    shapes = graph.shapes()
    materialise_broadcasts(graph, shapes)
    graph.prune()

    final = graph.g.output[0].name
    dim = shapes[final][-1]
    graph.set_output(final, TensorProto.FLOAT, [1, context_length, dim])
    m = graph.to_model()
    m = shape_inference.infer_shapes(m)
    onnx.checker.check_model(m)
    if run_check:
        check(src, m, table, context_length, table.shape[0])
    onnx.save(m, out_onnx)
    np.save(out_npy, np.ascontiguousarray(table, dtype="<f4"))
    ops = sorted({n.op_type for n in m.graph.node})
    print(f"prepare_clip_text.py: wrote {out_onnx} (input {EMBEDDED_INPUT} [1,{context_length},"
          f"{width}] -> [1,{context_length},{dim}], {len(m.graph.node)} nodes: {' '.join(ops)}) "
          f"and {out_npy} ({table.shape[0]} x {width})")


def main():
    p = argparse.ArgumentParser(
        description="Prepares a torch.onnx.export of CLIP's text tower for POM (OpenCV 4.6 DNN).")
    p.add_argument("export", help="the exported text tower (.onnx), token ids [batch, L] in")
    p.add_argument("out", help="output prefix: writes OUT.onnx and OUT.token_embedding.npy")
    p.add_argument("--context-length", type=int, default=77, help="L (CLIP: 77)")
    p.add_argument("--no-check", action="store_true",
                   help="skip running the export and the result in numpy to compare them")
    a = p.parse_args()
    out_onnx, out_npy = a.out + ".onnx", a.out + ".token_embedding.npy"
    try:
        prepare(a.export, out_onnx, out_npy, a.context_length, not a.no_check)
    except PrepareError as e:
        sys.stderr.write(f"prepare_clip_text.py: {a.export}: {e}\n")
        sys.exit(2)
    except (OSError, onnx.checker.ValidationError) as e:
        sys.stderr.write(f"prepare_clip_text.py: {a.export}: {e}\n")
        sys.exit(2)


if __name__ == "__main__":
    main()
