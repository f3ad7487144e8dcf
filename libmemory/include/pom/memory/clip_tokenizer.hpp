#pragma once
// CLIP's text tokenizer: the byte-level BPE of OpenAI's simple_tokenizer.py (Radford et al.,
// 2021), which open_clip uses unchanged. Given CLIP's merges file bpe_simple_vocab_16e6.txt(.gz)
// it gives the ids CLIP's text tower was trained on; docs/models.md says where the file comes
// from and how the text is cleaned here (ftfy is approximated).

#include <cstdint>
#include <mutex>
#include <string>
#include <unordered_map>
#include <vector>

namespace pom {

//! Text cut into CLIP's fixed-length input: <|startoftext|>, the BPE ids, <|endoftext|>, zeros.
struct ClipTokens {
  std::vector<int64_t> ids;  //!< exactly context_length ids, zero-padded
  //! Where CLIP pools the sequence: the first position of the largest id (CLIP's
  //! `text.argmax(dim=-1)`), which is the <|endoftext|> that closes the text.
  int eot_position = 0;
};

class ClipTokenizer {
 public:
  //! The number of merges CLIP keeps from its file (simple_tokenizer.py:
  //! `merges[1:49152-256-2+1]`); with them the vocabulary has 49408 entries, the rows of CLIP's
  //! token embedding.
  static constexpr int kClipMerges = 49152 - 256 - 2;
  //! CLIP's context length (the text tower's positional embedding has 77 rows).
  static constexpr int kClipContextLength = 77;

  //! Loads a merges file, plain text or gzip (decided by its content, not its name): a header
  //! line, then one merge "a b" per line; lines past `max_merges` merges are ignored, as CLIP
  //! does. Throws InputError naming the file (and the line) when it is missing, unreadable, not
  //! UTF-8, or a merge line is not two space-separated symbols.
  explicit ClipTokenizer(const std::string& merges_path, int max_merges = kClipMerges);

  //! The BPE ids of `text` after CLIP's cleaning (no <|startoftext|> / <|endoftext|> added).
  std::vector<int64_t> encode(const std::string& text) const;
  //! CLIP's `tokenize(text, context_length)`: SOT + encode(text) + EOT, truncated to
  //! context_length with EOT kept last (open_clip's behaviour; OpenAI's raises unless
  //! truncate=True), then zero-padded. Throws InputError when context_length < 2.
  ClipTokens tokenize(const std::string& text, int context_length = kClipContextLength) const;

  //! 256 byte symbols + the same with "</w>" + one per merge + the two special tokens.
  int vocab_size() const { return int(vocab_.size()); }
  int merge_count() const { return int(ranks_.size()); }
  int64_t sot_id() const { return sot_id_; }
  int64_t eot_id() const { return eot_id_; }
  //! Id of a vocabulary entry written in CLIP's byte-to-unicode alphabet ("a", "ab</w>",
  //! "<|endoftext|>"); -1 when absent.
  int64_t id_of(const std::string& symbol) const;
  //! The vocabulary entry of an id (as in CLIP's encoder.json); throws InputError if out of range.
  const std::string& symbol_of(int64_t id) const;

  //! CLIP's bytes_to_unicode(): the UTF-8 text of the symbol standing for each byte.
  static const std::vector<std::string>& byte_symbols();
  //! CLIP's text cleaning as done here: basic_clean (HTML entities unescaped twice, the ftfy
  //! fixes listed in docs/models.md), whitespace collapsed to single spaces and trimmed, then
  //! lower-cased.
  static std::string clean(const std::string& text);
  //! simple_tokenizer's regex split of cleaned text (pieces as UTF-8, before byte encoding).
  static std::vector<std::string> split(const std::string& cleaned);

 private:
  //! The BPE symbols of one pre-token already in the byte alphabet, from the cache or computed.
  std::vector<std::string> bpe(const std::string& token) const;

  std::string path_;
  std::vector<std::string> vocab_;
  std::unordered_map<std::string, int64_t> encoder_;
  std::unordered_map<std::string, int> ranks_;  //!< "first second" -> merge rank
  int64_t sot_id_ = 0, eot_id_ = 0;
  mutable std::mutex cache_mutex_;
  mutable std::unordered_map<std::string, std::vector<std::string>> cache_;
};

}  // namespace pom
