#include "pom/memory/clip_tokenizer.hpp"

#include <zlib.h>

#include <algorithm>
#include <climits>
#include <filesystem>
#include <limits>
#include <memory>
#include <string_view>

#include "pom/memory/errors.hpp"

// A port of OpenAI's simple_tokenizer.py (CLIP). What differs is only the text cleaning, which
// there relies on ftfy and Python's Unicode tables; what is done instead is described at clean()
// and in docs/models.md. For ASCII text the ids are CLIP's exactly.

namespace pom {
namespace {

constexpr std::string_view kSot = "<|startoftext|>";
constexpr std::string_view kEot = "<|endoftext|>";
constexpr std::string_view kEndOfWord = "</w>";
//! The BPE cache keeps at most this many words, then starts afresh: a long-running query server
//! must not grow without bound (simple_tokenizer's dict does), and 2^16 distinct words cover
//! any working set of queries.
constexpr size_t kMaxCachedWords = size_t(1) << 16;
//! Unicode's largest code point.
constexpr char32_t kMaxCodePoint = 0x10FFFF;

// ---------------------------------------------------------------------------------------------
// UTF-8

void append_utf8(std::string& out, char32_t c) {
  if (c < 0x80) {
    out += char(c);
  } else if (c < 0x800) {
    out += char(0xC0 | (c >> 6));
    out += char(0x80 | (c & 0x3F));
  } else if (c < 0x10000) {
    out += char(0xE0 | (c >> 12));
    out += char(0x80 | ((c >> 6) & 0x3F));
    out += char(0x80 | (c & 0x3F));
  } else {
    out += char(0xF0 | (c >> 18));
    out += char(0x80 | ((c >> 12) & 0x3F));
    out += char(0x80 | ((c >> 6) & 0x3F));
    out += char(0x80 | (c & 0x3F));
  }
}

//! Decodes the code point at s[i] and advances i; false (i unchanged) on invalid UTF-8
//! (overlong forms, surrogates and values past U+10FFFF are invalid, as for Python's decoder).
bool next_code_point(std::string_view s, size_t& i, char32_t& c) {
  const auto b0 = static_cast<unsigned char>(s[i]);
  int len = 0;
  char32_t min = 0;
  if (b0 < 0x80) {
    c = b0;
    ++i;
    return true;
  } else if ((b0 & 0xE0) == 0xC0) {
    len = 2, c = b0 & 0x1F, min = 0x80;
  } else if ((b0 & 0xF0) == 0xE0) {
    len = 3, c = b0 & 0x0F, min = 0x800;
  } else if ((b0 & 0xF8) == 0xF0) {
    len = 4, c = b0 & 0x07, min = 0x10000;
  } else {
    return false;
  }
  if (i + len > s.size()) return false;
  for (int k = 1; k < len; ++k) {
    const auto b = static_cast<unsigned char>(s[i + k]);
    if ((b & 0xC0) != 0x80) return false;
    c = (c << 6) | (b & 0x3F);
  }
  if (c < min || c > kMaxCodePoint || (c >= 0xD800 && c <= 0xDFFF)) return false;
  i += len;
  return true;
}

//! Code points of `s`; an invalid byte becomes U+FFFD, as Python's errors="replace" would.
std::u32string decode(std::string_view s) {
  std::u32string out;
  out.reserve(s.size());
  size_t i = 0;
  while (i < s.size()) {
    char32_t c;
    if (next_code_point(s, i, c)) {
      out += c;
    } else {
      out += U'\uFFFD';
      ++i;
    }
  }
  return out;
}

std::string encode_utf8(std::u32string_view s) {
  std::string out;
  out.reserve(s.size());
  for (char32_t c : s) append_utf8(out, c);
  return out;
}

bool valid_utf8(std::string_view s) {
  size_t i = 0;
  char32_t c;
  while (i < s.size()) {
    if (!next_code_point(s, i, c)) return false;
  }
  return true;
}

// ---------------------------------------------------------------------------------------------
// Character classes of simple_tokenizer's pattern (\s, \p{L}, \p{N}). ASCII is exact. Beyond
// ASCII these are block-level rules, not the full Unicode tables: letters are the letter
// ranges of the Latin, Greek, Cyrillic, Armenian, Hebrew, Arabic, Devanagari, Thai, Hangul,
// kana and CJK blocks; numbers are superscript/subscript digits, vulgar fractions, Arabic and
// Devanagari digits, number forms, circled numbers and full-width digits. Combining marks
// (\p{M}) are neither, as in Unicode.

struct Range {
  char32_t lo, hi;
};

bool in_ranges(char32_t c, const Range* ranges, size_t n) {
  for (size_t k = 0; k < n; ++k) {
    if (c >= ranges[k].lo && c <= ranges[k].hi) return true;
  }
  return false;
}

bool is_space(char32_t c) {
  // Python's str.isspace / re's \s.
  static constexpr Range kSpace[] = {
      {0x09, 0x0D},     {0x1C, 0x20},     {0x85, 0x85},     {0xA0, 0xA0},     {0x1680, 0x1680},
      {0x2000, 0x200A}, {0x2028, 0x2029}, {0x202F, 0x202F}, {0x205F, 0x205F}, {0x3000, 0x3000}};
  return in_ranges(c, kSpace, std::size(kSpace));
}

bool is_letter(char32_t c) {
  if (c < 0x80) return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z');
  static constexpr Range kLetters[] = {
      {0xAA, 0xAA},     {0xB5, 0xB5},     {0xBA, 0xBA},     {0xC0, 0xD6},      {0xD8, 0xF6},
      {0xF8, 0x2C1},    {0x370, 0x373},   {0x376, 0x377},   {0x37B, 0x37D},    {0x386, 0x386},
      {0x388, 0x3F5},   {0x3F7, 0x481},   {0x48A, 0x52F},   {0x531, 0x556},    {0x561, 0x587},
      {0x5D0, 0x5EA},   {0x620, 0x64A},   {0x904, 0x939},   {0xE01, 0xE30},    {0x1E00, 0x1FBC},
      {0x3041, 0x3096}, {0x30A1, 0x30FA}, {0x3400, 0x4DBF}, {0x4E00, 0x9FFF},  {0xAC00, 0xD7A3},
      {0xF900, 0xFAFF}, {0xFF21, 0xFF3A}, {0xFF41, 0xFF5A}, {0x20000, 0x2FA1F}};
  return in_ranges(c, kLetters, std::size(kLetters));
}

bool is_number(char32_t c) {
  if (c < 0x80) return c >= '0' && c <= '9';
  static constexpr Range kNumbers[] = {
      {0xB2, 0xB3},     {0xB9, 0xB9},     {0xBC, 0xBE},     {0x660, 0x669},   {0x6F0, 0x6F9},
      {0x966, 0x96F},   {0x2070, 0x2070}, {0x2074, 0x2079}, {0x2080, 0x2089}, {0x2150, 0x2189},
      {0x2460, 0x249B}, {0x3007, 0x3007}, {0x3021, 0x3029}, {0xFF10, 0xFF19}};
  return in_ranges(c, kNumbers, std::size(kNumbers));
}

//! str.lower() for ASCII exactly; beyond it the one-to-one pairs of Latin-1, Latin Extended-A,
//! basic Greek and basic Cyrillic. Other scripts are left as they are.
char32_t to_lower(char32_t c) {
  if (c < 0x80) return (c >= 'A' && c <= 'Z') ? c + ('a' - 'A') : c;
  if ((c >= 0xC0 && c <= 0xDE && c != 0xD7) || (c >= 0x391 && c <= 0x3AB && c != 0x3A2) ||
      (c >= 0x410 && c <= 0x42F)) {
    return c + 0x20;
  }
  if (c >= 0x400 && c <= 0x40F) return c + 0x50;
  if (c == 0x178) return 0xFF;  // Ÿ -> ÿ
  // Latin Extended-A alternates capital/small, starting on an even code point in three runs
  // and on an odd one in two (U+0130 İ and U+0131 ı are special in Python too; left alone).
  if ((c >= 0x100 && c <= 0x12F) || (c >= 0x132 && c <= 0x137) || (c >= 0x14A && c <= 0x177)) {
    return (c % 2 == 0) ? c + 1 : c;
  }
  if ((c >= 0x139 && c <= 0x148) || (c >= 0x179 && c <= 0x17E)) return (c % 2 == 1) ? c + 1 : c;
  return c;
}

// ---------------------------------------------------------------------------------------------
// basic_clean

//! html.unescape for the entities that occur in captions: &amp; &lt; &gt; &quot; &apos; &#39;
//! &nbsp; and numeric &#N; / &#xH; (Python knows all 2231 HTML5 names; those are left as is).
std::u32string html_unescape(const std::u32string& s) {
  static const std::pair<std::u32string_view, char32_t> kNamed[] = {
      {U"amp", U'&'},  {U"lt", U'<'},    {U"gt", U'>'},
      {U"quot", U'"'}, {U"apos", U'\''}, {U"nbsp", 0xA0}};
  // Longer references are not entities (Python's longest name is 31 characters).
  constexpr size_t kMaxEntity = 32;
  std::u32string out;
  out.reserve(s.size());
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] != U'&') {
      out += s[i];
      continue;
    }
    const size_t semi = s.find(U';', i + 1);
    if (semi == std::u32string::npos || semi - i > kMaxEntity) {
      out += s[i];
      continue;
    }
    const std::u32string_view body(s.data() + i + 1, semi - i - 1);
    char32_t c = 0;
    bool found = false;
    if (body.size() >= 2 && body[0] == U'#') {
      const bool hex = body[1] == U'x' || body[1] == U'X';
      const std::u32string_view digits = body.substr(hex ? 2 : 1);
      uint64_t v = 0;
      found = !digits.empty();
      for (char32_t d : digits) {
        int dv = -1;
        if (d >= U'0' && d <= U'9') dv = int(d - U'0');
        if (hex && d >= U'a' && d <= U'f') dv = int(d - U'a') + 10;
        if (hex && d >= U'A' && d <= U'F') dv = int(d - U'A') + 10;
        if (dv < 0 || v > kMaxCodePoint) {
          found = false;
          break;
        }
        v = v * (hex ? 16 : 10) + uint64_t(dv);
      }
      found = found && v > 0 && v <= kMaxCodePoint && !(v >= 0xD800 && v <= 0xDFFF);
      c = char32_t(v);
    } else {
      for (const auto& [name, value] : kNamed) {
        if (body == name) {
          c = value;
          found = true;
        }
      }
    }
    if (found) {
      out += c;
      i = semi;
    } else {
      out += s[i];
    }
  }
  return out;
}

//! The parts of ftfy.fix_text (default settings) that matter for typed queries: curly quotes
//! to straight ones (uncurl_quotes), the Latin ligatures ﬀ..ﬆ split (fix_latin_ligatures),
//! full-width ASCII to ASCII (fix_character_width) and C0 control characters other than
//! whitespace removed (remove_control_chars). Not done: mojibake repair and NFC normalisation.
std::u32string ftfy_approx(const std::u32string& s) {
  static const std::u32string_view kLigatures[] = {U"ff",  U"fi",      U"fl", U"ffi",
                                                   U"ffl", U"\u017Ft", U"st"};
  std::u32string out;
  out.reserve(s.size());
  for (char32_t c : s) {
    if (c == 0x2BC || (c >= 0x2018 && c <= 0x201B)) {
      out += U'\'';
    } else if (c >= 0x201C && c <= 0x201F) {
      out += U'"';
    } else if (c >= 0xFB00 && c <= 0xFB06) {
      out += kLigatures[c - 0xFB00];
    } else if (c >= 0xFF01 && c <= 0xFF5E) {
      out += c - 0xFEE0;  // full-width forms sit 0xFEE0 above ASCII
    } else if (c == 0x3000) {
      out += U' ';
    } else if ((c < 0x20 && !is_space(c)) || c == 0x7F) {
      // dropped
    } else {
      out += c;
    }
  }
  return out;
}

std::u32string whitespace_clean(const std::u32string& s) {
  std::u32string out;
  out.reserve(s.size());
  bool pending_space = false;
  for (char32_t c : s) {
    if (is_space(c)) {
      pending_space = !out.empty();
      continue;
    }
    if (pending_space) out += U' ';
    pending_space = false;
    out += c;
  }
  return out;
}

bool starts_with(std::u32string_view s, size_t i, std::string_view ascii) {
  if (i + ascii.size() > s.size()) return false;
  for (size_t k = 0; k < ascii.size(); ++k) {
    if (s[i + k] != char32_t(static_cast<unsigned char>(ascii[k]))) return false;
  }
  return true;
}

// ---------------------------------------------------------------------------------------------
// The merges file

std::string read_maybe_gzip(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    throw InputError("CLIP vocabulary '" + path + "': no such file");
  }
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw InputError("CLIP vocabulary '" + path + "': not a regular file");
  }
  // gzread reads a file that is not gzip as is, so one path serves .txt and .txt.gz.
  std::unique_ptr<gzFile_s, int (*)(gzFile)> f(gzopen(path.c_str(), "rb"), &gzclose);
  if (!f) throw InputError("CLIP vocabulary '" + path + "': cannot be opened");
  std::string text;
  constexpr unsigned kChunk = 1 << 16;
  std::vector<char> buf(kChunk);
  for (;;) {
    const int n = gzread(f.get(), buf.data(), kChunk);
    if (n < 0) {
      int code = 0;
      const char* msg = gzerror(f.get(), &code);
      throw InputError("CLIP vocabulary '" + path + "': cannot be read (" +
                       (msg ? std::string(msg) : "zlib error " + std::to_string(code)) + ")");
    }
    if (n == 0) break;
    text.append(buf.data(), size_t(n));
  }
  return text;
}

//! The bytes bytes_to_unicode() keeps as their own Latin-1 character.
bool printable_byte(int b) {
  return (b >= '!' && b <= '~') || (b >= 0xA1 && b <= 0xAC) || (b >= 0xAE && b <= 0xFF);
}

std::vector<std::string_view> split_ascii_whitespace(std::string_view line) {
  std::vector<std::string_view> parts;
  size_t i = 0;
  auto space = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; };
  while (i < line.size()) {
    while (i < line.size() && space(line[i])) ++i;
    const size_t start = i;
    while (i < line.size() && !space(line[i])) ++i;
    if (i > start) parts.push_back(line.substr(start, i - start));
  }
  return parts;
}

}  // namespace

// -----------------------------------------------------------------------------------------------

const std::vector<std::string>& ClipTokenizer::byte_symbols() {
  // bytes_to_unicode(): printable Latin-1 bytes stand for themselves, the other 68 bytes (space,
  // controls, 0x7F-0xA0, 0xAD) map in order to U+0100 onwards, so that no symbol is whitespace.
  static const std::vector<std::string> table = [] {
    std::vector<std::string> t(256);
    int n = 0;
    for (int b = 0; b < 256; ++b) {
      std::string s;
      append_utf8(s, printable_byte(b) ? char32_t(b) : char32_t(256 + n++));
      t[size_t(b)] = s;
    }
    return t;
  }();
  return table;
}

ClipTokenizer::ClipTokenizer(const std::string& merges_path, int max_merges) : path_(merges_path) {
  if (max_merges < 0) {
    throw InputError("CLIP vocabulary '" + path_ + "': max_merges must be >= 0");
  }
  const std::string text = read_maybe_gzip(path_);
  std::vector<std::string_view> lines;
  for (size_t start = 0; start <= text.size();) {
    size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    lines.emplace_back(text.data() + start, end - start);
    start = end + 1;
  }
  // Blank lines at the end (the final newline) are not merges.
  while (!lines.empty() && split_ascii_whitespace(lines.back()).empty()) lines.pop_back();
  if (lines.empty()) {
    throw InputError("CLIP vocabulary '" + path_ +
                     "': empty, expected a header line then merges \"a b\"");
  }

  // The vocabulary in simple_tokenizer's order: bytes, bytes + "</w>", merges, specials. The
  // byte order is that of bytes_to_unicode()'s dict: the printable bytes, then the others.
  std::vector<int> byte_order;
  for (int b = 0; b < 256; ++b) {
    if (printable_byte(b)) byte_order.push_back(b);
  }
  for (int b = 0; b < 256; ++b) {
    if (!printable_byte(b)) byte_order.push_back(b);
  }
  for (int b : byte_order) vocab_.push_back(byte_symbols()[size_t(b)]);
  for (int b : byte_order) vocab_.push_back(byte_symbols()[size_t(b)] + std::string(kEndOfWord));

  const size_t n_merges = std::min(lines.size() - 1, size_t(max_merges));
  for (size_t k = 1; k <= n_merges; ++k) {
    const std::string where = "CLIP vocabulary '" + path_ + "' line " + std::to_string(k + 1);
    if (!valid_utf8(lines[k])) throw InputError(where + ": not valid UTF-8");
    const auto parts = split_ascii_whitespace(lines[k]);
    if (parts.size() != 2) {
      throw InputError(where + ": expected a merge of two symbols \"a b\", got " +
                       std::to_string(parts.size()) + " field(s)");
    }
    std::string key(parts[0]);
    key += ' ';
    key += parts[1];
    // A repeated merge keeps its first rank (Python's dict(zip(...)) keeps the last; the real
    // file has none).
    ranks_.emplace(std::move(key), int(k - 1));
    vocab_.push_back(std::string(parts[0]) + std::string(parts[1]));
  }
  vocab_.emplace_back(kSot);
  vocab_.emplace_back(kEot);
  // Later entries win on a repeated string, as in Python's dict(zip(vocab, range(...))).
  for (size_t id = 0; id < vocab_.size(); ++id) encoder_[vocab_[id]] = int64_t(id);
  sot_id_ = int64_t(vocab_.size()) - 2;
  eot_id_ = int64_t(vocab_.size()) - 1;
}

int64_t ClipTokenizer::id_of(const std::string& symbol) const {
  const auto it = encoder_.find(symbol);
  return it == encoder_.end() ? -1 : it->second;
}

const std::string& ClipTokenizer::symbol_of(int64_t id) const {
  if (id < 0 || id >= int64_t(vocab_.size())) {
    throw InputError("CLIP vocabulary '" + path_ + "': id " + std::to_string(id) +
                     " is outside 0.." + std::to_string(vocab_.size() - 1));
  }
  return vocab_[size_t(id)];
}

std::string ClipTokenizer::clean(const std::string& text) {
  // basic_clean: ftfy, html.unescape twice, strip; whitespace_clean; then .lower().
  std::u32string s = ftfy_approx(decode(text));
  s = html_unescape(html_unescape(s));
  s = whitespace_clean(s);
  for (char32_t& c : s) c = to_lower(c);
  return encode_utf8(s);
}

std::vector<std::string> ClipTokenizer::split(const std::string& cleaned) {
  // re.findall of simple_tokenizer's pattern, alternatives tried in its order at each position:
  // <|startoftext|> | <|endoftext|> | 's|'t|'re|'ve|'m|'ll|'d | [\p{L}]+ | [\p{N}] |
  // [^\s\p{L}\p{N}]+ ; a position where none matches (whitespace) is skipped.
  static constexpr std::string_view kContractions[] = {"'s", "'t", "'re", "'ve", "'m", "'ll", "'d"};
  const std::u32string s = decode(cleaned);
  std::vector<std::string> out;
  size_t i = 0;
  while (i < s.size()) {
    size_t len = 0;
    if (starts_with(s, i, kSot)) {
      len = kSot.size();
    } else if (starts_with(s, i, kEot)) {
      len = kEot.size();
    } else {
      for (std::string_view c : kContractions) {
        if (starts_with(s, i, c)) {
          len = c.size();
          break;
        }
      }
    }
    if (len == 0) {
      const char32_t c = s[i];
      if (is_letter(c)) {
        while (i + len < s.size() && is_letter(s[i + len])) ++len;
      } else if (is_number(c)) {
        len = 1;
      } else if (!is_space(c)) {
        while (i + len < s.size() && !is_space(s[i + len]) && !is_letter(s[i + len]) &&
               !is_number(s[i + len])) {
          ++len;
        }
      }
    }
    if (len == 0) {
      ++i;
      continue;
    }
    out.push_back(encode_utf8(std::u32string_view(s.data() + i, len)));
    i += len;
  }
  return out;
}

std::vector<std::string> ClipTokenizer::bpe(const std::string& token) const {
  {
    std::lock_guard<std::mutex> lock(cache_mutex_);
    const auto it = cache_.find(token);
    if (it != cache_.end()) return it->second;
  }
  // The word as its symbols (one per code point of the byte alphabet), "</w>" on the last.
  std::vector<std::string> word;
  for (size_t i = 0; i < token.size();) {
    const size_t start = i;
    char32_t c;
    if (!next_code_point(token, i, c)) ++i;  // cannot happen: the byte alphabet is valid UTF-8
    word.push_back(token.substr(start, i - start));
  }
  if (word.empty()) return word;
  word.back() += kEndOfWord;

  // simple_tokenizer's loop: merge the adjacent pair of lowest rank everywhere (left to right,
  // non-overlapping) until no adjacent pair is a merge.
  while (word.size() > 1) {
    int best_rank = std::numeric_limits<int>::max();
    size_t best = 0;
    for (size_t k = 0; k + 1 < word.size(); ++k) {
      const auto it = ranks_.find(word[k] + ' ' + word[k + 1]);
      if (it != ranks_.end() && it->second < best_rank) {
        best_rank = it->second;
        best = k;
      }
    }
    if (best_rank == std::numeric_limits<int>::max()) break;
    const std::string first = word[best], second = word[best + 1];
    std::vector<std::string> merged;
    merged.reserve(word.size());
    for (size_t k = 0; k < word.size();) {
      if (k + 1 < word.size() && word[k] == first && word[k + 1] == second) {
        merged.push_back(first + second);
        k += 2;
      } else {
        merged.push_back(word[k]);
        ++k;
      }
    }
    word = std::move(merged);
  }
  std::lock_guard<std::mutex> lock(cache_mutex_);
  if (cache_.size() >= kMaxCachedWords) cache_.clear();
  cache_.emplace(token, word);
  return word;
}

std::vector<int64_t> ClipTokenizer::encode(const std::string& text) const {
  std::vector<int64_t> ids;
  const std::vector<std::string>& bytes = byte_symbols();
  for (const std::string& piece : split(clean(text))) {
    // The special tokens are their own ids (simple_tokenizer's cache holds them unchanged).
    if (piece == kSot || piece == kEot) {
      ids.push_back(piece == kSot ? sot_id_ : eot_id_);
      continue;
    }
    std::string token;
    for (char b : piece) token += bytes[static_cast<unsigned char>(b)];
    for (const std::string& symbol : bpe(token)) {
      const auto it = encoder_.find(symbol);
      if (it == encoder_.end()) {
        throw InputError("CLIP vocabulary '" + path_ + "': BPE symbol '" + symbol +
                         "' is not in the vocabulary");
      }
      ids.push_back(it->second);
    }
  }
  return ids;
}

ClipTokens ClipTokenizer::tokenize(const std::string& text, int context_length) const {
  if (context_length < 2) {
    throw InputError("CLIP tokenizer: context_length must be >= 2 (room for SOT and EOT), got " +
                     std::to_string(context_length));
  }
  const std::vector<int64_t> body = encode(text);
  ClipTokens t;
  t.ids.assign(size_t(context_length), 0);
  t.ids[0] = sot_id_;
  const size_t n = std::min(body.size(), size_t(context_length) - 2);
  std::copy(body.begin(), body.begin() + std::ptrdiff_t(n), t.ids.begin() + 1);
  t.ids[n + 1] = eot_id_;
  t.eot_position =
      int(std::max_element(t.ids.begin(), t.ids.end()) - t.ids.begin());  // first maximum
  return t;
}

}  // namespace pom
