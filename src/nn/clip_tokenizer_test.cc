// The CLIP tokenizer against tests/fixtures/pe_core/tokens.json (the official
// SimpleTokenizer with ftfy 6.3 and regex 2026.12, context length 32; README):
// the cleaned text, the BPE ids and the padded, truncated rows, exactly.
#include "vggt_slam/nn/clip_tokenizer.h"

#include <gtest/gtest.h>
#include <zlib.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

const ClipTokenizer& Tokenizer() {
  static const ClipTokenizer tokenizer;
  return tokenizer;
}

nlohmann::json TokenFixture() {
  std::ifstream in(testing::SourceDir() / "tests/fixtures/pe_core/tokens.json");
  return nlohmann::json::parse(in);
}

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

// A gzip file holding `text`.
std::filesystem::path WriteGzip(const std::string& name,
                                const std::string& text) {
  const auto path = testing::MakeTempDir("clip_vocab") / name;
  gzFile file = gzopen(path.c_str(), "wb");
  gzwrite(file, text.data(), static_cast<unsigned>(text.size()));
  gzclose(file);
  return path;
}

TEST(ClipTokenizerTest, MatchesTheReferenceOnEveryFixtureText) {
  const nlohmann::json fixture = TokenFixture();
  ASSERT_EQ(fixture["context_length"], Tokenizer().context_length());
  ASSERT_GE(fixture["cases"].size(), 20u);
  for (const auto& c : fixture["cases"]) {
    const std::string text = c["text"];
    EXPECT_EQ(CleanClipText(text), c["cleaned"].get<std::string>()) << text;
    EXPECT_EQ(Tokenizer().Encode(text), c["ids"].get<std::vector<int>>())
        << text;
    EXPECT_EQ(Tokenizer().Tokenize(text),
              c["tokens"].get<std::vector<int64_t>>())
        << text;
  }
}

TEST(ClipTokenizerTest, SpecialTokensAndTruncation) {
  const ClipTokenizer& t = Tokenizer();
  EXPECT_EQ(t.vocab_size(), 49408);
  EXPECT_EQ(t.start_token(), 49406);
  EXPECT_EQ(t.end_token(), 49407);
  const std::vector<int64_t> empty = t.Tokenize("");
  ASSERT_EQ(empty.size(), 32u);
  EXPECT_EQ(empty[0], 49406);
  EXPECT_EQ(empty[1], 49407);
  EXPECT_EQ(empty[2], 0);
  std::string words;
  for (int i = 0; i < 100; ++i) words += "cat ";
  const std::vector<int64_t> cut = t.Tokenize(words);
  ASSERT_EQ(cut.size(), 32u);
  EXPECT_EQ(cut.front(), 49406);
  EXPECT_EQ(cut.back(), 49407);
  EXPECT_EQ(cut[30], t.Encode("cat")[0]);
}

TEST(ClipTokenizerTest, DecodeUndoesEncode) {
  const ClipTokenizer& t = Tokenizer();
  EXPECT_EQ(t.Decode(t.Encode("A photo of a backpack!")),
            "a photo of a backpack ! ");
  EXPECT_EQ(t.Decode(t.Encode("caf\xc3\xa9 \xf0\x9f\x8e\x92")),
            "caf\xc3\xa9 \xf0\x9f\x8e\x92 ");
  EXPECT_THROW(t.Decode({49408}), InputError);
}

TEST(ClipTokenizerTest, RefusesInvalidUtf8AndBadOptions) {
  EXPECT_NE(ErrorOf([] { Tokenizer().Encode("ab\xff"); }).find("UTF-8"),
            std::string::npos);
  ClipTokenizerOptions options;
  options.context_length = 1;
  EXPECT_NE(ErrorOf([&] { ClipTokenizer{options}; }).find("context_length"),
            std::string::npos);
}

TEST(ClipTokenizerTest, RefusesBrokenVocabularies) {
  ClipTokenizerOptions options;
  options.vocab_path = "/nonexistent/vocab.txt.gz";
  EXPECT_NE(ErrorOf([&] { ClipTokenizer{options}; }).find("/nonexistent/vocab"),
            std::string::npos);
  options.vocab_path = WriteGzip("short.txt.gz", "#version: 0.2\ni n\nt h");
  EXPECT_NE(ErrorOf([&] { ClipTokenizer{options}; }).find("has 2 merges"),
            std::string::npos);
  options.vocab_path = WriteGzip("bad.txt.gz", "#version: 0.2\nin\n");
  EXPECT_NE(ErrorOf([&] { ClipTokenizer{options}; }).find("line 2"),
            std::string::npos);
  // Not gzip: a truncated copy of the real file.
  std::ifstream real(DefaultClipVocabPath(), std::ios::binary);
  std::string bytes(4096, '\0');
  real.read(bytes.data(), bytes.size());
  const auto truncated = testing::MakeTempDir("clip_vocab") / "cut.txt.gz";
  std::ofstream(truncated, std::ios::binary) << bytes;
  options.vocab_path = truncated;
  EXPECT_NE(ErrorOf([&] { ClipTokenizer{options}; }).find(truncated.string()),
            std::string::npos);
}

}  // namespace
}  // namespace vggt_slam
