#!/usr/bin/python3
"""Writes tiny ONNX detectors and encoders with the real output layouts, for onnx_detector_test.

Every model reads its input through the same first steps: Reshape to [1, 3, H*W] (so an input
of another size fails, as a fixed-shape export does), ReduceMean over the pixels (the mean of
each channel of the preprocessed image, R G B), then a Gemm (transB=1, what torch.nn.Linear
exports) whose weights and bias place chosen values into the output. So the outputs are known
numbers, and one of them is the mean red of the network input: a test that feeds a known image
checks the preprocessing (letterbox padding, channel order, scaling) through it.

  yolo_world.onnx  [1, 3, 320, 320] -> [1, 4 + 3, 5]: YOLO-World / YOLOv8 detection layout
                   (cx, cy, w, h in input pixels, then the class scores), vocabulary of 3.
  yolo_seg.onnx    [1, 3, 320, 320] -> [1, 4 + 3 + 2, 3] and prototypes [1, 2, 80, 80]
                   (YOLOv8-seg).
  nan.onnx         yolo_world.onnx with NaN box values.
  vit.onnx         [1, 3, 224, 224] -> [1, 5, 4]: a ViT-style encoder output (a CLS token and
                   4 patch tokens of width 4); the CLS token is the normalised channel means and
                   their sum, the patch tokens are 7.

Only python3 and python3-onnx (with numpy) are needed.
"""

import argparse
import os
import sys

import numpy as np

try:
    import onnx
    from onnx import TensorProto, helper, numpy_helper
except ImportError:
    sys.stderr.write("make_tiny_detectors.py: the python3 'onnx' module is missing "
                     "(Debian package python3-onnx, see launch_scripts/setup.sh)\n")
    sys.exit(3)

OPSET = 13


def linear_model(path, size, outputs):
    """outputs: list of (name, shape, weight [K, 3], bias [K]) with K = prod(shape)."""
    h, w = size
    nodes = [
        helper.make_node("Reshape", ["input", "flat_shape"], ["flat"]),
        helper.make_node("ReduceMean", ["flat"], ["mean"], axes=[2], keepdims=0),
    ]
    inits = [numpy_helper.from_array(np.array([1, 3, h * w], np.int64), "flat_shape")]
    graph_outputs = []
    for name, shape, weight, bias in outputs:
        k = int(np.prod(shape))
        assert weight.shape == (k, 3) and bias.shape == (k,)
        inits += [numpy_helper.from_array(weight.astype(np.float32), name + "_w"),
                  numpy_helper.from_array(bias.astype(np.float32), name + "_b"),
                  numpy_helper.from_array(np.array(shape, np.int64), name + "_shape")]
        nodes += [helper.make_node("Gemm", ["mean", name + "_w", name + "_b"], [name + "_lin"],
                                   transB=1),
                  helper.make_node("Reshape", [name + "_lin", name + "_shape"], [name])]
        graph_outputs.append(helper.make_tensor_value_info(name, TensorProto.FLOAT, shape))
    graph = helper.make_graph(
        nodes, "tiny", [helper.make_tensor_value_info("input", TensorProto.FLOAT, [1, 3, h, w])],
        graph_outputs, inits)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)])
    model.ir_version = 7
    onnx.checker.check_model(model)
    onnx.save(model, path)


def head(rows, anchors):
    """anchors: list of (cx, cy, w, h, {row: value}, red_row or None)."""
    n = len(anchors)
    bias = np.zeros((rows, n), np.float32)
    weight = np.zeros((rows, n, 3), np.float32)
    for i, (cx, cy, w, h, values, red_row) in enumerate(anchors):
        bias[0:4, i] = [cx, cy, w, h]
        for r, v in values.items():
            bias[r, i] = v
        if red_row is not None:
            weight[red_row, i, 0] = 1.0  # the mean red of the input
    return weight.reshape(rows * n, 3), bias.reshape(rows * n)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out-dir", required=True)
    a = p.parse_args()
    os.makedirs(a.out_dir, exist_ok=True)
    out = lambda name: os.path.join(a.out_dir, name)

    # YOLO-World: 3 classes, rows 4..6 are their scores.
    anchors = [
        (160, 160, 100, 50, {}, 4),           # class 0, score = mean red of the input
        (165, 162, 100, 50, {4: 0.6}, None),  # class 0 again, overlapping: NMS drops it
        (80, 120, 40, 40, {6: 0.9}, None),    # class 2
        (250, 200, 30, 30, {5: 0.1}, None),   # class 1 below the threshold
        (165, 162, 100, 50, {5: 0.7}, None),  # class 1 where a class-0 box is: kept
    ]
    w, b = head(7, anchors)
    linear_model(out("yolo_world.onnx"), (320, 320), [("output0", [1, 7, 5], w, b)])
    b_nan = b.copy().reshape(7, 5)
    b_nan[0, :] = np.nan
    linear_model(out("nan.onnx"), (320, 320), [("output0", [1, 7, 5], w, b_nan.reshape(-1))])

    # YOLOv8-seg: 3 classes, 2 mask coefficients (rows 7, 8), prototypes at 80x80.
    seg = [
        (160, 160, 160, 80, {7: 1.0}, 4),              # class 0: mask = sigmoid(proto 0)
        (160, 160, 160, 80, {5: 0.8, 7: -1.0}, None),  # class 1: mask = sigmoid(-proto 0)
        (40, 40, 20, 20, {6: 0.2}, None),              # below the threshold
    ]
    w, b = head(9, seg)
    proto = np.zeros((2, 80, 80), np.float32)
    proto[0, :, :] = -8.0
    proto[0, 30:50, 20:40] = 8.0  # the left half of the boxes above (x 20..60, y 30..50)
    linear_model(out("yolo_seg.onnx"), (320, 320),
                 [("output0", [1, 9, 3], w, b),
                  ("output1", [1, 2, 80, 80], np.zeros((2 * 80 * 80, 3), np.float32),
                   proto.reshape(-1))])

    # A ViT-style encoder: [1, 1 + 4 patches, 4]; the CLS token is (mean R, mean G, mean B,
    # their sum) of the normalised input, every patch token is 7.
    weight = np.zeros((5, 4, 3), np.float32)
    bias = np.zeros((5, 4), np.float32)
    for c in range(3):
        weight[0, c, c] = 1.0
        weight[0, 3, c] = 1.0
    bias[1:, :] = 7.0
    linear_model(out("vit.onnx"), (224, 224),
                 [("last_hidden_state", [1, 5, 4], weight.reshape(20, 3), bias.reshape(20))])

    with open(out("vocabulary.txt"), "w") as f:
        f.write("mug\nbook\nchair\n")
    with open(out("vocabulary_short.txt"), "w") as f:
        f.write("mug\nbook\n")
    data = open(out("yolo_world.onnx"), "rb").read()
    with open(out("truncated.onnx"), "wb") as f:
        f.write(data[: len(data) // 2])
    with open(out("not_onnx.onnx"), "w") as f:
        f.write("this is a text file, not an ONNX model\n")


if __name__ == "__main__":
    main()
