#pragma once
// Text features for retrieval: a query's feature in the space of the image encoder's OBJ / CTX
// features (Appendix A), so that tools can rank objects by cosine(text, OBJ feature). The one
// backend is CLIP's text tower, prepared for OpenCV DNN by tools/models/prepare_clip_text.py
// (docs/models.md, "CLIP text tower").

#include <memory>
#include <string>
#include <vector>

#include "pom/memory/feature.hpp"

namespace pom {

class TextEncoder {
 public:
  virtual ~TextEncoder() = default;
  //! The name stamped on its features: the name of the IMAGE model whose space it encodes into
  //! (e.g. "onnx:clip_vit_b32"), so that cosine(text feature, OBJ feature) is allowed.
  virtual const std::string& model_name() const = 0;
  virtual int dimension() const = 0;
  //! Feature of a text (the prompt template applied first). Throws InputError on empty text.
  //! The feature is L2-normalised.
  virtual Feature encode(const std::string& text) const = 0;
};

struct TextEncoderConfig {
  //! "none" (no model: retrieval uses the built-in matcher) or "onnx_clip_text".
  std::string type = "none";
  std::string model_path;            //!< prepared ONNX graph (see docs/models.md)
  std::string token_embedding_path;  //!< the token embedding table split out of the export
  std::string vocab_path;            //!< CLIP's bpe_simple_vocab_16e6.txt(.gz)
  //! Model name stamped on features; must equal the image encoder's feature model name.
  std::string name;
  //! "{}" replaced by the query (VideoAgent's CLIP prompt); "" uses the query as it is.
  std::string prompt = "a photo of a {}.";
  int context_length = 77;  //!< CLIP's; must match the prepared graph's input
  //! Expected feature size (the image encoder's, e.g. 512 for CLIP ViT-B/32); 0 accepts what the
  //! model gives.
  int dimension = 0;
};

//! nullptr for type "none"; throws InputError naming the file and the expected shape when a
//! file is missing, unreadable or the wrong shape, and naming the key for a bad config value.
std::unique_ptr<TextEncoder> make_text_encoder(const TextEncoderConfig& config);

//! Names accepted by make_text_encoder.
std::vector<std::string> text_encoder_types();

//! The token embedding table as stored by prepare_clip_text.py: a NumPy .npy file holding a
//! little-endian float32, C-ordered 2-D array [vocabulary size, width].
struct TokenEmbedding {
  int rows = 0, width = 0;
  std::vector<float> values;  //!< row-major, rows * width
};
//! Strict .npy reader (format versions 1.0-3.0, dtype '<f4', fortran_order False, 2-D). Throws
//! InputError naming the file and what differs from that.
TokenEmbedding read_token_embedding(const std::string& path);

}  // namespace pom
