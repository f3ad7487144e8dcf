#include "pom/memory/clip_tokenizer.hpp"

#include <gtest/gtest.h>
#include <zlib.h>

#include <fstream>
#include <string>
#include <vector>

#include "pom/memory/errors.hpp"
#include "temp_dir.hpp"

// The ids below are worked out by hand from simple_tokenizer.py's rules, not taken from CLIP's
// real vocabulary (which is not on this machine): the byte symbols come in bytes_to_unicode()
// order, so the printable byte c has id c - '!' (0..93), the Latin-1 bytes 0xA1..0xAC ids
// 94..105 and 0xAE..0xFF ids 106..187, the remaining 68 bytes ids 188..255; the same symbols
// with "</w>" follow at +256; merge k (0-based) is id 512 + k; then <|startoftext|> and
// <|endoftext|>.

namespace pom {
namespace {

using Ids = std::vector<int64_t>;

int64_t byte_id(unsigned char c) {
  if (c >= '!' && c <= '~') return c - '!';
  if (c >= 0xA1 && c <= 0xAC) return 94 + (c - 0xA1);
  if (c >= 0xAE) return 106 + (c - 0xAE);
  return -1;  // not needed by these tests
}
int64_t end_id(unsigned char c) { return byte_id(c) + 256; }

//! Merges 0..5 are ids 512..517; the vocabulary has 512 + 6 + 2 entries.
const char* const kMerges =
    "#version: 0.2\n"
    "a b</w>\n"
    "r e\n"
    "re d</w>\n"
    "m u\n"
    "mu g</w>\n"
    "h o\n";

class ClipTokenizerTest : public ::testing::Test {
 protected:
  test::TempDir dir_{"clip_tok"};
  std::string write(const std::string& name, const std::string& text) {
    const std::string path = dir_ / name;
    std::ofstream(path, std::ios::binary) << text;
    return path;
  }
  std::string write_gz(const std::string& name, const std::string& text) {
    const std::string path = dir_ / name;
    gzFile f = gzopen(path.c_str(), "wb");
    EXPECT_NE(f, nullptr);
    EXPECT_EQ(gzwrite(f, text.data(), unsigned(text.size())), int(text.size()));
    gzclose(f);
    return path;
  }
  std::string error_of(const std::string& path) {
    try {
      ClipTokenizer t(path);
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  }
};

TEST_F(ClipTokenizerTest, ByteSymbolsFollowBytesToUnicode) {
  const auto& b = ClipTokenizer::byte_symbols();
  ASSERT_EQ(b.size(), 256u);
  EXPECT_EQ(b['a'], "a");
  EXPECT_EQ(b[0xE9], "\xC3\xA9");  // é stands for itself
  EXPECT_EQ(b[0], "\xC4\x80");     // U+0100: the first non-printable byte
  EXPECT_EQ(b[' '], "\xC4\xA0");   // U+0120 'Ġ': space is the 33rd non-printable byte
  EXPECT_EQ(b[0xAD], "\xC5\x83");  // U+0143: the soft hyphen is the 68th and last
}

TEST_F(ClipTokenizerTest, VocabularyLayoutIsBytesThenEndOfWordThenMergesThenSpecials) {
  const ClipTokenizer t(write("bpe.txt", kMerges));
  EXPECT_EQ(t.merge_count(), 6);
  EXPECT_EQ(t.vocab_size(), 512 + 6 + 2);
  EXPECT_EQ(t.id_of("!"), 0);
  EXPECT_EQ(t.id_of("a"), 64);
  EXPECT_EQ(t.id_of("a</w>"), 320);
  EXPECT_EQ(t.id_of("\xC4\xA0"), 188 + ' ');  // the space symbol, among the remapped bytes
  EXPECT_EQ(t.id_of("ab</w>"), 512);
  EXPECT_EQ(t.id_of("red</w>"), 514);
  EXPECT_EQ(t.id_of("ho"), 517);
  EXPECT_EQ(t.sot_id(), 518);
  EXPECT_EQ(t.eot_id(), 519);
  EXPECT_EQ(t.id_of("<|startoftext|>"), 518);
  EXPECT_EQ(t.symbol_of(516), "mug</w>");
  EXPECT_EQ(t.id_of("zz"), -1);
  EXPECT_THROW(t.symbol_of(520), InputError);
}

TEST_F(ClipTokenizerTest, BpeMergesByRankAndMarksTheWordEnd) {
  const ClipTokenizer t(write("bpe.txt", kMerges));
  EXPECT_EQ(t.encode("ab"), Ids({512}));
  EXPECT_EQ(t.encode("ba"), Ids({byte_id('b'), end_id('a')}));
  // "a b</w>" only merges at the word's end.
  EXPECT_EQ(t.encode("abab"), Ids({byte_id('a'), byte_id('b'), 512}));
  // r+e first (rank 1), then re+d</w> (rank 2).
  EXPECT_EQ(t.encode("red"), Ids({514}));
  EXPECT_EQ(t.encode("reds"), Ids({513, byte_id('d'), end_id('s')}));
  // "ho" is a merge but "hot" ends in "t</w>".
  EXPECT_EQ(t.encode("hot"), Ids({517, end_id('t')}));
  // The cache gives the same answer the second time.
  EXPECT_EQ(t.encode("red red"), Ids({514, 514}));
}

TEST_F(ClipTokenizerTest, TextIsCleanedAndSplitAsSimpleTokenizer) {
  const ClipTokenizer t(write("bpe.txt", kMerges));
  // Lower-cased, whitespace collapsed; punctuation runs are one piece, digits one each.
  EXPECT_EQ(t.encode("  Red \t\n MUG!  "), Ids({514, 516, end_id('!')}));
  EXPECT_EQ(t.encode("?!"), Ids({byte_id('?'), end_id('!')}));
  EXPECT_EQ(t.encode("42"), Ids({end_id('4'), end_id('2')}));
  EXPECT_EQ(t.encode("it's"), Ids({byte_id('i'), end_id('t'), byte_id('\''), end_id('s')}));
  // HTML entities are unescaped (twice, as CLIP does); curly quotes straightened (ftfy).
  EXPECT_EQ(t.encode("a&amp;b"), Ids({end_id('a'), end_id('&'), end_id('b')}));
  EXPECT_EQ(t.encode("a&amp;amp;b"), t.encode("a&b"));
  EXPECT_EQ(t.encode("it\xE2\x80\x99s"), t.encode("it's"));
  // Special tokens written in the text are their ids.
  EXPECT_EQ(t.encode("<|endoftext|>"), Ids({519}));
  // A non-ASCII letter stays in its word, and as UTF-8 bytes: é = C3 A9.
  EXPECT_EQ(t.encode("caf\xC3\xA9"),
            Ids({byte_id('c'), byte_id('a'), byte_id('f'), byte_id(0xC3), end_id(0xA9)}));
  EXPECT_EQ(t.encode("CAF\xC3\x89"), t.encode("caf\xC3\xA9"));  // É lower-cases to é
  EXPECT_EQ(ClipTokenizer::split("a photo of a red mug."),
            std::vector<std::string>({"a", "photo", "of", "a", "red", "mug", "."}));
  EXPECT_TRUE(t.encode(" \t ").empty());
}

TEST_F(ClipTokenizerTest, TokenizeAddsSotEotPadsAndTruncatesKeepingEot) {
  const ClipTokenizer t(write("bpe.txt", kMerges));
  const ClipTokens a = t.tokenize("ab");
  ASSERT_EQ(a.ids.size(), 77u);
  EXPECT_EQ(Ids(a.ids.begin(), a.ids.begin() + 4), Ids({518, 512, 519, 0}));
  EXPECT_EQ(a.eot_position, 2);
  const ClipTokens b = t.tokenize("red mug ! ab", 4);
  EXPECT_EQ(b.ids, Ids({518, 514, 516, 519}));
  EXPECT_EQ(b.eot_position, 3);
  EXPECT_EQ(t.tokenize("").ids[1], 519);
  EXPECT_THROW(t.tokenize("ab", 1), InputError);
}

TEST_F(ClipTokenizerTest, GzipFileGivesTheSameIds) {
  const ClipTokenizer plain(write("bpe.txt", kMerges));
  const ClipTokenizer gz(write_gz("bpe.txt.gz", kMerges));
  EXPECT_EQ(gz.vocab_size(), plain.vocab_size());
  EXPECT_EQ(gz.encode("a red mug"), plain.encode("a red mug"));
}

TEST_F(ClipTokenizerTest, BadFilesAreInputErrorsNamingFileAndLine) {
  const std::string missing = dir_ / "nope.txt";
  EXPECT_NE(error_of(missing).find(missing), std::string::npos);
  EXPECT_NE(error_of(missing).find("no such file"), std::string::npos);
  EXPECT_NE(error_of(dir_.str()).find("not a regular file"), std::string::npos);
  const std::string empty = write("empty.txt", "");
  EXPECT_NE(error_of(empty).find("empty"), std::string::npos);
  const std::string three = write("three.txt", "#version: 0.2\na b\nr e d\n");
  EXPECT_NE(error_of(three).find(three + "' line 3"), std::string::npos);
  EXPECT_NE(error_of(three).find("got 3 field(s)"), std::string::npos);
  const std::string latin1 = write("latin1.txt", "#version: 0.2\n\xE9 a\n");
  EXPECT_NE(error_of(latin1).find("line 2: not valid UTF-8"), std::string::npos);
  // A gzip header followed by garbage.
  const std::string corrupt =
      write("corrupt.txt.gz", std::string("\x1f\x8b\x08\x00", 4) + std::string(64, '\x55'));
  EXPECT_NE(error_of(corrupt).find("cannot be read"), std::string::npos) << error_of(corrupt);
  // Lines past the kept merges are not parsed, as CLIP ignores them.
  EXPECT_EQ(ClipTokenizer(three, 1).merge_count(), 1);
}

TEST_F(ClipTokenizerTest, RealVocabularyLayoutWithCLIPsMergeCount) {
  // CLIP's file has more merge lines than it uses; a synthetic one of that form (distinct
  // merges, a few extra lines) gives CLIP's documented layout: 49408 entries, SOT 49406,
  // EOT 49407.
  std::string text = "#version: 0.2\n";
  const int extra = 10;
  for (int k = 0; k < ClipTokenizer::kClipMerges + extra; ++k) {
    text += "q" + std::to_string(k) + " z\n";
  }
  const ClipTokenizer t(write_gz("bpe_simple_vocab_16e6.txt.gz", text));
  EXPECT_EQ(ClipTokenizer::kClipMerges, 48894);
  EXPECT_EQ(t.merge_count(), 48894);
  EXPECT_EQ(t.vocab_size(), 49408);
  EXPECT_EQ(t.sot_id(), 49406);
  EXPECT_EQ(t.eot_id(), 49407);
  EXPECT_EQ(t.id_of("q0z"), 512);
  EXPECT_EQ(t.id_of("q48893z"), 49405);
  EXPECT_EQ(t.id_of("q48894z"), -1);
  const ClipTokens tokens = t.tokenize("a");
  EXPECT_EQ(Ids(tokens.ids.begin(), tokens.ids.begin() + 4), Ids({49406, 320, 49407, 0}));
}

}  // namespace
}  // namespace pom
