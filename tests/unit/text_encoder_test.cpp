#include "pom/memory/text_encoder.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "pom/memory/clip_tokenizer.hpp"
#include "pom/memory/errors.hpp"
#include "temp_dir.hpp"

// The whole path a user takes, on a tiny CLIP-like text tower made at test time: the generator
// (tests/support/make_tiny_clip_text.py) writes an export-like ONNX graph and numpy's answer,
// tools/models/prepare_clip_text.py prepares it, and the C++ encoder must agree with numpy.
// Needs /usr/bin/python3 with numpy and python3-onnx (launch_scripts/setup.sh installs them):
// without them these tests fail, saying so.

namespace pom {
namespace {

const char* const kPython = "/usr/bin/python3";
const char* const kMerges =
    "#version: 0.2\n"
    "a b</w>\n"
    "r e\n"
    "re d</w>\n"
    "m u\n"
    "mu g</w>\n"
    "h o\n";
constexpr int kVocab = 512 + 6 + 2;  // bytes, bytes + </w>, the 6 merges, SOT and EOT
constexpr int kWidth = 8, kDim = 6;  // the generator's defaults
constexpr double kTolerance = 1e-4;
const char* const kName = "onnx:tiny_clip";

struct CommandResult {
  int status = -1;
  std::string output;
};

CommandResult run(const std::string& cmd) {
  CommandResult r;
  FILE* p = ::popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf{};
  size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) r.output.append(buf.data(), n);
  r.status = ::pclose(p);
  return r;
}

std::string join(const std::vector<int64_t>& ids) {
  std::string s;
  for (int64_t id : ids) s += (s.empty() ? "" : ",") + std::to_string(id);
  return s;
}

std::vector<std::vector<float>> read_expected(const std::string& path) {
  std::vector<std::vector<float>> rows;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ss(line);
    std::vector<float> row;
    float v;
    while (ss >> v) row.push_back(v);
    rows.push_back(row);
  }
  return rows;
}

//! A .npy float32 [rows, width] of zeros (format 1.0: header padded to 64 bytes).
void write_npy(const std::string& path, int rows, int width, const std::string& descr = "<f4") {
  std::string header = "{'descr': '" + descr + "', 'fortran_order': False, 'shape': (" +
                       std::to_string(rows) + ", " + std::to_string(width) + "), }";
  const size_t preamble = 10;  // magic 6 + version 2 + length 2
  while ((preamble + header.size() + 1) % 64 != 0) header += ' ';
  header += '\n';
  std::ofstream out(path, std::ios::binary);
  out.write("\x93NUMPY\x01\x00", 8);
  const uint16_t len = uint16_t(header.size());
  out.put(char(len & 0xFF)).put(char(len >> 8));
  out << header;
  const std::vector<float> zeros(size_t(rows) * size_t(width), 0.f);
  out.write(reinterpret_cast<const char*>(zeros.data()), std::streamsize(zeros.size() * 4));
}

class TextEncoderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_EQ(::access(kPython, X_OK), 0)
        << kPython << " is missing: install python3, numpy and python3-onnx "
        << "(sudo launch_scripts/setup.sh)";
    const CommandResult check = run(std::string(kPython) + " -c 'import numpy, onnx'");
    ASSERT_EQ(check.status, 0) << "python3 cannot import numpy and onnx (Debian packages "
                                  "python3-numpy, python3-onnx; sudo launch_scripts/setup.sh): "
                               << check.output;
    vocab_ = dir_ / "bpe.txt";
    std::ofstream(vocab_) << kMerges;
  }

  //! Generates the tiny export (pooled or hidden-state output) with numpy's features of
  //! `texts` (prompt applied), prepares it, and returns the config that loads it.
  TextEncoderConfig make_model(const std::string& output, const std::vector<std::string>& texts) {
    const ClipTokenizer tokenizer(vocab_);
    const std::string out = dir_ / output;
    std::string cmd = std::string(kPython) + " " + POM_SOURCE_DIR +
                      "/tests/support/make_tiny_clip_text.py --out-dir " + out + " --vocab-size " +
                      std::to_string(kVocab) + " --output " + output;
    TextEncoderConfig c;
    for (const std::string& t : texts) {
      std::string prompted = c.prompt;
      prompted.replace(prompted.find("{}"), 2, t);
      cmd += " --ids " + join(tokenizer.tokenize(prompted).ids);
    }
    const CommandResult gen = run(cmd);
    EXPECT_EQ(gen.status, 0) << cmd << "\n" << gen.output;
    const CommandResult prep =
        run(std::string(kPython) + " " + POM_SOURCE_DIR + "/tools/models/prepare_clip_text.py " +
            out + "/export.onnx " + out + "/prepared");
    EXPECT_EQ(prep.status, 0) << prep.output;
    c.type = "onnx_clip_text";
    c.model_path = out + "/prepared.onnx";
    c.token_embedding_path = out + "/prepared.token_embedding.npy";
    c.vocab_path = vocab_;
    c.name = kName;
    expected_ = read_expected(out + "/expected.txt");
    return c;
  }

  static std::string error_of(const TextEncoderConfig& c) {
    try {
      make_text_encoder(c);
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  }

  test::TempDir dir_{"text_enc"};
  std::string vocab_;
  std::vector<std::vector<float>> expected_;
};

void expect_near(const Feature& f, const std::vector<float>& want) {
  ASSERT_EQ(f.values.size(), want.size());
  for (size_t i = 0; i < want.size(); ++i) {
    EXPECT_NEAR(f.values[i], want[i], kTolerance) << "component " << i;
  }
}

TEST_F(TextEncoderTest, PreparedTinyTowerMatchesNumpy) {
  const TextEncoderConfig c = make_model("pooled", {"red mug", "hot ab"});
  ASSERT_EQ(expected_.size(), 2u);
  const auto enc = make_text_encoder(c);
  ASSERT_NE(enc, nullptr);
  EXPECT_EQ(enc->model_name(), kName);
  EXPECT_EQ(enc->dimension(), kDim);
  const Feature a = enc->encode("red mug");
  EXPECT_EQ(a.model, kName);
  expect_near(a, expected_[0]);
  expect_near(enc->encode("hot ab"), expected_[1]);
  double norm = 0;
  for (float v : a.values) norm += double(v) * v;
  EXPECT_NEAR(norm, 1.0, 1e-6);
  // Same space as the image encoder of that name: the cosine is allowed, others refused.
  EXPECT_NEAR(cosine(a, Feature{kName, expected_[0]}), 1.0, 1e-4);
  EXPECT_THROW(cosine(a, Feature{"onnx:other", expected_[0]}), FeatureModelMismatch);
  EXPECT_THROW(enc->encode(" \t"), InputError);
}

TEST_F(TextEncoderTest, ExportOfHiddenStatesGivesTheSameFeature) {
  const TextEncoderConfig c = make_model("hidden", {"red mug"});
  ASSERT_EQ(expected_.size(), 1u);
  expect_near(make_text_encoder(c)->encode("red mug"), expected_[0]);
}

TEST_F(TextEncoderTest, TypeNoneIsNoEncoderAndUnknownTypesAreRefused) {
  EXPECT_EQ(make_text_encoder(TextEncoderConfig{}), nullptr);
  TextEncoderConfig c;
  c.type = "clip";
  EXPECT_NE(error_of(c).find("one of none, onnx_clip_text"), std::string::npos);
}

TEST_F(TextEncoderTest, BadFilesAndShapesNameTheFileAndTheExpectedShape) {
  const TextEncoderConfig good = make_model("pooled", {});
  {
    TextEncoderConfig c = good;
    c.model_path = dir_ / "missing.onnx";
    const std::string e = error_of(c);
    EXPECT_NE(e.find(c.model_path), std::string::npos) << e;
    EXPECT_NE(e.find("does not exist"), std::string::npos) << e;
  }
  {  // The export itself, not prepared: token ids in, not embedded tokens.
    TextEncoderConfig c = good;
    c.model_path = dir_ / "pooled/export.onnx";
    const std::string e = error_of(c);
    EXPECT_NE(e.find("expected shape [1,77,8] float32"), std::string::npos) << e;
  }
  {  // A table of the wrong width for the graph.
    TextEncoderConfig c = good;
    c.token_embedding_path = dir_ / "narrow.npy";
    write_npy(c.token_embedding_path, kVocab, kWidth - 1);
    const std::string e = error_of(c);
    EXPECT_NE(e.find(c.model_path), std::string::npos) << e;
    EXPECT_NE(e.find("is [1,77,8]"), std::string::npos) << e;
    EXPECT_NE(e.find("expected shape [1,77,7]"), std::string::npos) << e;
  }
  {  // A vocabulary one merge short of the table.
    TextEncoderConfig c = good;
    c.vocab_path = dir_ / "short.txt";
    std::ofstream(c.vocab_path) << "#version: 0.2\na b</w>\nr e\nre d</w>\nm u\nmu g</w>\n";
    const std::string e = error_of(c);
    EXPECT_NE(e.find(c.token_embedding_path), std::string::npos) << e;
    EXPECT_NE(e.find("has 520 rows, expected shape [519, W]"), std::string::npos) << e;
  }
  {  // Not float32.
    TextEncoderConfig c = good;
    c.token_embedding_path = dir_ / "f8.npy";
    write_npy(c.token_embedding_path, kVocab, kWidth, "<f8");
    EXPECT_NE(error_of(c).find("not '<f4'"), std::string::npos) << error_of(c);
  }
  {  // The image encoder's dimension differs.
    TextEncoderConfig c = good;
    c.dimension = 512;
    EXPECT_NE(error_of(c).find("expected shape [1,77,512]"), std::string::npos) << error_of(c);
  }
  {
    TextEncoderConfig c = good;
    c.name.clear();
    EXPECT_NE(error_of(c).find("name"), std::string::npos);
    c = good;
    c.prompt = "a photo";
    EXPECT_NE(error_of(c).find("prompt"), std::string::npos);
    c = good;
    c.context_length = 16;  // the graph was prepared for 77
    EXPECT_NE(error_of(c).find("expected shape [1,16,8]"), std::string::npos) << error_of(c);
  }
  EXPECT_NE(make_text_encoder(good), nullptr);
}

}  // namespace
}  // namespace pom
