#include "pom/memory/text_encoder.hpp"

#include <climits>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <opencv2/dnn.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "pom/memory/clip_tokenizer.hpp"
#include "pom/memory/errors.hpp"

// onnx_clip_text: CLIP's text tower in three files made by tools/models/prepare_clip_text.py
// from a user's torch.onnx.export (docs/models.md). OpenCV 4.6 cannot run the export itself
// (the token lookup is a Gather with a non-constant index, the pooling gathers at an ArgMax),
// so those two steps are done here and the net keeps the rest:
//   ids = tokenize(prompt(text))                     [L]      (ClipTokenizer)
//   x   = token_embedding[ids]                       [1,L,W]  (the .npy table)
//   h   = net(x)                                     [1,L,E]  (+ positional embedding,
//                                                              transformer, ln_final, projection)
//   f   = h[0, argmax(ids)] / |h[0, argmax(ids)]|    [E]      (CLIP's pooling at <|endoftext|>)
// The projection is applied to every position inside the net, which costs L times one row's
// matrix product and keeps the graph free of gathers.

namespace pom {
namespace {

// -----------------------------------------------------------------------------------------------
// .npy

//! NumPy's format: 6 magic bytes, 2 version bytes, a little-endian header length (2 bytes in
//! version 1, 4 in versions 2 and 3), then a Python dict literal describing the array.
constexpr char kNpyMagic[] = "\x93NUMPY";
constexpr size_t kNpyMagicSize = 6;

[[noreturn]] void npy_error(const std::string& path, const std::string& what) {
  throw InputError("token embedding '" + path + "': " + what +
                   " (expected a .npy float32 array [vocabulary size, width], as written by "
                   "tools/models/prepare_clip_text.py)");
}

//! The value after `'key':` in the header dict, up to the next top-level ',' or '}'.
std::string npy_field(const std::string& header, const std::string& key, const std::string& path) {
  const std::string quoted = "'" + key + "'";
  const size_t k = header.find(quoted);
  if (k == std::string::npos) npy_error(path, "header has no " + quoted);
  size_t i = header.find(':', k + quoted.size());
  if (i == std::string::npos) npy_error(path, "header field " + quoted + " has no value");
  ++i;
  while (i < header.size() && header[i] == ' ') ++i;
  size_t j = i;
  int depth = 0;
  while (j < header.size()) {
    const char c = header[j];
    if (c == '(') ++depth;
    if (c == ')') --depth;
    if (depth == 0 && (c == ',' || c == '}')) break;
    ++j;
  }
  std::string v = header.substr(i, j - i);
  while (!v.empty() && v.back() == ' ') v.pop_back();
  return v;
}

// -----------------------------------------------------------------------------------------------
// The prepared graph's declared input and output shapes, read from the ONNX protobuf directly
// (OpenCV has no getter for them): ModelProto.graph = 7, GraphProto.input = 11 / output = 12,
// ValueInfoProto.name = 1 / type = 2, TypeProto.tensor_type = 1, Tensor.elem_type = 1 /
// shape = 2, TensorShapeProto.dim = 1, Dimension.dim_value = 1 / dim_param = 2. Large fields
// (the weights) are skipped with seekg, not read.

struct TensorInfo {
  std::string name;
  int elem_type = 0;          //!< onnx.TensorProto.DataType; 1 is FLOAT
  std::vector<int64_t> dims;  //!< -1 for a symbolic or missing dimension
};

constexpr int kOnnxFloat = 1;
constexpr int kWireVarint = 0, kWire64 = 1, kWireLen = 2, kWire32 = 5;

class ProtoReader {
 public:
  ProtoReader(std::istream& in, uint64_t end) : in_(in), end_(end) {}
  bool done() { return uint64_t(in_.tellg()) >= end_; }
  uint64_t varint() {
    uint64_t v = 0;
    for (int shift = 0; shift < 64; shift += 7) {
      const int b = in_.get();
      if (b < 0) throw std::runtime_error("truncated varint");
      v |= uint64_t(b & 0x7F) << shift;
      if (!(b & 0x80)) return v;
    }
    throw std::runtime_error("varint too long");
  }
  //! Next field's number and wire type.
  std::pair<uint64_t, int> key() {
    const uint64_t k = varint();
    return {k >> 3, int(k & 7)};
  }
  void skip(int wire) {
    switch (wire) {
      case kWireVarint:
        varint();
        break;
      case kWire64:
        seek_by(8);
        break;
      case kWire32:
        seek_by(4);
        break;
      case kWireLen:
        seek_by(varint());
        break;
      default:
        throw std::runtime_error("unsupported wire type " + std::to_string(wire));
    }
  }
  //! The end offset of a length-delimited field whose key was just read.
  uint64_t sub_end() {
    const uint64_t n = varint();
    const uint64_t e = uint64_t(in_.tellg()) + n;
    if (e > end_) throw std::runtime_error("field runs past its message");
    return e;
  }
  std::string bytes() {
    const uint64_t e = sub_end();
    std::string s(size_t(e - uint64_t(in_.tellg())), '\0');
    in_.read(s.data(), std::streamsize(s.size()));
    if (!in_) throw std::runtime_error("truncated string");
    return s;
  }
  std::istream& in() { return in_; }

 private:
  void seek_by(uint64_t n) {
    const uint64_t pos = uint64_t(in_.tellg()) + n;
    if (pos > end_) throw std::runtime_error("field runs past its message");
    in_.seekg(std::streamoff(pos));
  }
  std::istream& in_;
  uint64_t end_;
};

TensorInfo read_value_info(std::istream& in, uint64_t end) {
  TensorInfo t;
  ProtoReader r(in, end);
  while (!r.done()) {
    auto [field, wire] = r.key();
    if (field == 1 && wire == kWireLen) {
      t.name = r.bytes();
    } else if (field == 2 && wire == kWireLen) {  // TypeProto
      ProtoReader type(in, r.sub_end());
      while (!type.done()) {
        auto [tf, tw] = type.key();
        if (tf != 1 || tw != kWireLen) {
          type.skip(tw);
          continue;
        }
        ProtoReader tensor(in, type.sub_end());
        while (!tensor.done()) {
          auto [nf, nw] = tensor.key();
          if (nf == 1 && nw == kWireVarint) {
            t.elem_type = int(tensor.varint());
          } else if (nf == 2 && nw == kWireLen) {
            ProtoReader shape(in, tensor.sub_end());
            while (!shape.done()) {
              auto [sf, sw] = shape.key();
              if (sf != 1 || sw != kWireLen) {
                shape.skip(sw);
                continue;
              }
              ProtoReader dim(in, shape.sub_end());
              int64_t value = -1;
              while (!dim.done()) {
                auto [df, dw] = dim.key();
                if (df == 1 && dw == kWireVarint) {
                  value = int64_t(dim.varint());
                } else {
                  dim.skip(dw);
                }
              }
              t.dims.push_back(value);
            }
          } else {
            tensor.skip(nw);
          }
        }
      }
    } else {
      r.skip(wire);
    }
  }
  return t;
}

struct GraphSignature {
  std::vector<TensorInfo> inputs, outputs;
};

GraphSignature read_graph_signature(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("text encoder: model '" + path + "' cannot be read");
  in.seekg(0, std::ios::end);
  const auto size = uint64_t(in.tellg());
  in.seekg(0);
  GraphSignature g;
  try {
    ProtoReader model(in, size);
    bool has_graph = false;
    while (!model.done()) {
      auto [field, wire] = model.key();
      if (field != 7 || wire != kWireLen) {
        model.skip(wire);
        continue;
      }
      has_graph = true;
      ProtoReader graph(in, model.sub_end());
      while (!graph.done()) {
        auto [gf, gw] = graph.key();
        if ((gf == 11 || gf == 12) && gw == kWireLen) {
          const uint64_t e = graph.sub_end();
          (gf == 11 ? g.inputs : g.outputs).push_back(read_value_info(in, e));
          in.seekg(std::streamoff(e));
        } else {
          graph.skip(gw);
        }
      }
    }
    if (!has_graph) throw std::runtime_error("no graph");
  } catch (const std::runtime_error& e) {
    throw InputError("text encoder: model '" + path + "' is not an ONNX model (" + e.what() + ")");
  }
  return g;
}

std::string shape_string(const std::vector<int64_t>& dims) {
  std::string s = "[";
  for (size_t i = 0; i < dims.size(); ++i) {
    s += (i ? "," : "") + (dims[i] < 0 ? std::string("?") : std::to_string(dims[i]));
  }
  return s + "]";
}

// -----------------------------------------------------------------------------------------------

void check_file(const std::string& path, const std::string& key, const std::string& what) {
  if (path.empty()) throw InputError("text encoder: " + key + " (" + what + ") is required");
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw InputError("text encoder: " + key + " '" + path + "' (" + what +
                     ") does not exist or is not a regular file");
  }
}

class ClipTextEncoder final : public TextEncoder {
 public:
  explicit ClipTextEncoder(const TextEncoderConfig& config) : config_(config) {
    validate();
    name_ = config_.name;
    tokenizer_ = std::make_unique<ClipTokenizer>(config_.vocab_path);
    embedding_ = read_token_embedding(config_.token_embedding_path);
    const std::string expected_table = "[" + std::to_string(tokenizer_->vocab_size()) + ", W]";
    if (embedding_.rows != tokenizer_->vocab_size()) {
      throw InputError("text encoder: token embedding '" + config_.token_embedding_path + "' has " +
                       std::to_string(embedding_.rows) + " rows, expected shape " + expected_table +
                       " (the vocabulary of '" + config_.vocab_path + "' has " +
                       std::to_string(tokenizer_->vocab_size()) + " entries)");
    }
    check_signature();
    load_net();
  }

  const std::string& model_name() const override { return name_; }
  int dimension() const override { return dimension_; }

  Feature encode(const std::string& text) const override {
    if (text.find_first_not_of(" \t\r\n\v\f") == std::string::npos) {
      throw InputError("text encoder '" + name_ + "': the text is empty");
    }
    const ClipTokens tokens = tokenizer_->tokenize(apply_prompt(text), config_.context_length);
    Feature f;
    f.model = name_;
    f.values = run(tokens);
    double norm = 0;
    for (float v : f.values) norm += double(v) * v;
    norm = std::sqrt(norm);
    if (!std::isfinite(norm)) {
      throw InputError("text encoder '" + name_ + "': the model gave a non-finite feature");
    }
    if (norm > 0) {
      for (float& v : f.values) v = float(v / norm);
    }
    return f;
  }

 private:
  void validate() const {
    auto bad = [](const std::string& key, const std::string& rule) {
      throw InputError("text encoder: " + key + " " + rule);
    };
    if (config_.name.empty()) {
      bad("name", "is required: the image encoder's feature model name, e.g. onnx:clip_vit_b32");
    }
    if (config_.context_length < 2) bad("context_length", "must be >= 2");
    if (config_.dimension < 0) bad("dimension", "must be >= 0 (0: any)");
    const size_t first = config_.prompt.find("{}");
    if (!config_.prompt.empty() &&
        (first == std::string::npos || config_.prompt.find("{}", first + 2) != std::string::npos)) {
      bad("prompt", "must contain \"{}\" exactly once (or be empty), got '" + config_.prompt + "'");
    }
    check_file(config_.model_path, "model", "the prepared ONNX graph");
    check_file(config_.token_embedding_path, "token_embedding", "the .npy token embedding table");
    check_file(config_.vocab_path, "vocab", "CLIP's bpe_simple_vocab_16e6.txt(.gz)");
  }

  std::string apply_prompt(const std::string& text) const {
    if (config_.prompt.empty()) return text;
    std::string s = config_.prompt;
    s.replace(s.find("{}"), 2, text);
    return s;
  }

  //! The graph must take [1, L, W] float (L = context_length, W = the table's width) and give
  //! [1, L, E]; anything else is a graph that was not prepared for this table and length.
  void check_signature() {
    const GraphSignature g = read_graph_signature(config_.model_path);
    const std::string expected_in = "[1," + std::to_string(config_.context_length) + "," +
                                    std::to_string(embedding_.width) + "]";
    if (g.inputs.size() != 1) {
      throw InputError("text encoder: model '" + config_.model_path + "' has " +
                       std::to_string(g.inputs.size()) +
                       " inputs, expected one: the embedded tokens " + expected_in +
                       " float32 (run tools/models/prepare_clip_text.py on the export)");
    }
    const TensorInfo& in = g.inputs[0];
    const std::vector<int64_t> want = {1, config_.context_length, embedding_.width};
    if (in.elem_type != kOnnxFloat || in.dims != want) {
      throw InputError("text encoder: model '" + config_.model_path + "' input '" + in.name +
                       "' is " + shape_string(in.dims) +
                       (in.elem_type != kOnnxFloat ? " (not float32)" : "") + ", expected shape " +
                       expected_in +
                       " float32 (context_length, and the width of token embedding '" +
                       config_.token_embedding_path + "')");
    }
    input_name_ = in.name;
    if (g.outputs.size() != 1 || g.outputs[0].dims.size() != 3 || g.outputs[0].dims[0] != 1 ||
        g.outputs[0].dims[1] != config_.context_length || g.outputs[0].dims[2] <= 0) {
      throw InputError("text encoder: model '" + config_.model_path + "' output is " +
                       (g.outputs.size() == 1 ? shape_string(g.outputs[0].dims)
                                              : std::to_string(g.outputs.size()) + " tensors") +
                       ", expected one of shape [1," + std::to_string(config_.context_length) +
                       ",E] (the projected hidden states)");
    }
    dimension_ = int(g.outputs[0].dims[2]);
    if (config_.dimension > 0 && dimension_ != config_.dimension) {
      throw InputError("text encoder: model '" + config_.model_path + "' output is " +
                       shape_string(g.outputs[0].dims) + ", expected shape [1," +
                       std::to_string(config_.context_length) + "," +
                       std::to_string(config_.dimension) + "] (dimension)");
    }
  }

  void load_net() {
    try {
      net_ = cv::dnn::readNetFromONNX(config_.model_path);
    } catch (const cv::Exception& e) {
      throw InputError("text encoder: cannot load model '" + config_.model_path + "': " + e.what());
    }
    if (net_.empty()) {
      throw InputError("text encoder: model '" + config_.model_path + "' has no layers");
    }
    // A dry run, so that a graph OpenCV cannot run fails now rather than on the first query.
    std::vector<float> out;
    try {
      out = run(tokenizer_->tokenize("", config_.context_length));
    } catch (const InputError& e) {
      throw InputError("text encoder: model '" + config_.model_path +
                       "' fails on a test input: " + e.what());
    }
    if (int(out.size()) != dimension_) {
      throw InputError("text encoder: model '" + config_.model_path + "' gives " +
                       std::to_string(out.size()) + " values per position, expected " +
                       std::to_string(dimension_));
    }
  }

  //! The projected hidden state at the pooling position (not normalised).
  std::vector<float> run(const ClipTokens& tokens) const {
    const int L = config_.context_length, W = embedding_.width;
    const int sizes[] = {1, L, W};
    cv::Mat x(3, sizes, CV_32F);
    float* dst = x.ptr<float>();
    for (int t = 0; t < L; ++t) {
      const int64_t id = tokens.ids[size_t(t)];
      if (id < 0 || id >= embedding_.rows) {
        throw InputError("text encoder '" + name_ + "': token id " + std::to_string(id) +
                         " is outside the embedding table");
      }
      std::memcpy(dst + size_t(t) * W, embedding_.values.data() + size_t(id) * W,
                  sizeof(float) * size_t(W));
    }
    // Net::forward is neither const nor reentrant and its output may alias the net's buffers.
    std::lock_guard<std::mutex> lock(mutex_);
    cv::Mat out;
    try {
      net_.setInput(x, input_name_);
      out = net_.forward();
    } catch (const cv::Exception& e) {
      throw InputError("text encoder '" + name_ + "': forward pass failed: " + e.what());
    }
    if (out.depth() != CV_32F) out.convertTo(out, CV_32F);
    if (!out.isContinuous()) out = out.clone();
    const size_t total = out.total() * size_t(out.channels());
    if (total == 0 || total % size_t(L) != 0) {
      throw InputError("text encoder '" + name_ + "': output has " + std::to_string(total) +
                       " values, not a multiple of context_length " + std::to_string(L));
    }
    const size_t e = total / size_t(L);
    const float* row = out.ptr<float>() + size_t(tokens.eot_position) * e;
    return std::vector<float>(row, row + e);
  }

  TextEncoderConfig config_;
  std::string name_;
  std::string input_name_;
  int dimension_ = 0;
  std::unique_ptr<ClipTokenizer> tokenizer_;
  TokenEmbedding embedding_;
  mutable std::mutex mutex_;
  mutable cv::dnn::Net net_;
};

}  // namespace

TokenEmbedding read_token_embedding(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) npy_error(path, "cannot be read");
  in.seekg(0, std::ios::end);
  const auto file_size = uint64_t(in.tellg());
  in.seekg(0);
  char magic[kNpyMagicSize + 2] = {};
  if (!in.read(magic, sizeof(magic)) || std::memcmp(magic, kNpyMagic, kNpyMagicSize) != 0) {
    npy_error(path, "not a .npy file (no \\x93NUMPY magic)");
  }
  const int major = static_cast<unsigned char>(magic[kNpyMagicSize]);
  if (major < 1 || major > 3) npy_error(path, "unknown .npy version " + std::to_string(major));
  unsigned char len_bytes[4] = {};
  const int len_size = major == 1 ? 2 : 4;
  if (!in.read(reinterpret_cast<char*>(len_bytes), len_size)) npy_error(path, "truncated header");
  uint64_t header_len = 0;
  for (int i = len_size - 1; i >= 0; --i) header_len = (header_len << 8) | len_bytes[i];
  const uint64_t data_offset = sizeof(magic) + uint64_t(len_size) + header_len;
  if (data_offset > file_size) npy_error(path, "truncated header");
  std::string header(size_t(header_len), '\0');
  in.read(header.data(), std::streamsize(header_len));

  const std::string descr = npy_field(header, "descr", path);
  if (descr != "'<f4'") npy_error(path, "dtype is " + descr + ", not '<f4' (float32)");
  const std::string fortran = npy_field(header, "fortran_order", path);
  if (fortran != "False") npy_error(path, "fortran_order is " + fortran + ", not False");
  const std::string shape = npy_field(header, "shape", path);
  // "(rows, width)" exactly: two positive integers.
  long long rows = 0, width = 0;
  char close = 0;
  if (std::sscanf(shape.c_str(), "(%lld, %lld%c", &rows, &width, &close) != 3 || close != ')' ||
      rows <= 0 || width <= 0 || rows > INT32_MAX || width > INT32_MAX) {
    npy_error(path, "shape is " + shape + ", not 2-D (rows, width)");
  }
  const uint64_t n = uint64_t(rows) * uint64_t(width);
  if (file_size - data_offset != n * sizeof(float)) {
    npy_error(path, "holds " + std::to_string(file_size - data_offset) + " data bytes, shape " +
                        shape + " needs " + std::to_string(n * sizeof(float)));
  }
  TokenEmbedding t;
  t.rows = int(rows);
  t.width = int(width);
  t.values.resize(size_t(n));
  // Little-endian on disk; every platform POM builds for (x86-64, arm64) is little-endian too.
  in.read(reinterpret_cast<char*>(t.values.data()), std::streamsize(n * sizeof(float)));
  if (!in) npy_error(path, "truncated data");
  for (float v : t.values) {
    if (!std::isfinite(v)) npy_error(path, "holds a non-finite value");
  }
  return t;
}

std::unique_ptr<TextEncoder> make_text_encoder(const TextEncoderConfig& config) {
  if (config.type == "none") return nullptr;
  if (config.type == "onnx_clip_text") return std::make_unique<ClipTextEncoder>(config);
  std::string names;
  for (const auto& n : text_encoder_types()) names += (names.empty() ? "" : ", ") + n;
  throw InputError("text encoder: type must be one of " + names + ", got '" + config.type + "'");
}

std::vector<std::string> text_encoder_types() { return {"none", "onnx_clip_text"}; }

}  // namespace pom
