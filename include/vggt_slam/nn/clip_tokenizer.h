// The CLIP byte-level BPE tokenizer (OpenAI CLIP's SimpleTokenizer, as
// vendored by facebookresearch/perception_models for PE-Core) in plain C++:
// text -> cleaning -> pre-tokenisation -> BPE merges -> token ids.
//
// Cleaning follows the reference's "lower" mode: a subset of ftfy.fix_text
// (see CleanClipText), html.unescape twice, whitespace runs collapsed to one
// space, leading and trailing whitespace stripped, full Unicode lower-casing.
// Pre-tokenisation reproduces the reference pattern
//   <start_of_text>|<end_of_text>|'s|'t|'re|'ve|'m|'ll|'d|[\p{L}]+|[\p{N}]|
//   [^\s\p{L}\p{N}]+            (case-insensitive)
// with ICU's Unicode 15.0 properties: a run of letters, a single digit, or a
// run of anything else that is not whitespace. Each piece's UTF-8 bytes are
// mapped to printable characters (CLIP's bytes_to_unicode) and merged by the
// ranks of the vocabulary file. docs/pe_core.md lists what differs from the
// Python tokenizer (the ftfy steps left out, Unicode versions).
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace vggt_slam {

struct ClipTokenizerOptions {
  // bpe_simple_vocab_16e6.txt.gz (OpenAI CLIP, MIT); empty =
  // DefaultClipVocabPath().
  std::filesystem::path vocab_path;
  // Ids per text, start and end tokens included (PE-Core: 32).
  int context_length = 32;

  bool Check(std::string* why) const;
};

// $VGGT_SLAM_CLIP_VOCAB if set; else the copy `cmake --install` puts in
// <prefix>/share/vggt-slam/clip, when the running executable is in
// <prefix>/bin; else models/clip/bpe_simple_vocab_16e6.txt.gz of the source
// tree this library was built from.
std::filesystem::path DefaultClipVocabPath();

// The reference's cleaning of one UTF-8 text, before pre-tokenisation: the
// ftfy steps kept here (while the text has no '<': ';'-terminated HTML
// references; ANSI terminal escapes and control characters removed; Latin
// ligatures split; full- and half-width forms to normal width; curly quotes
// straightened; NFC; repeated until nothing changes), then html.unescape
// twice, whitespace collapsed and stripped, lower-cased. Throws InputError for
// text that is not valid UTF-8.
std::string CleanClipText(const std::string& utf8);

class ClipTokenizer {
 public:
  // Reads and checks the vocabulary (48 894 merges, 49 408 tokens). Throws
  // InputError naming the file when it is missing, not gzip or malformed.
  explicit ClipTokenizer(const ClipTokenizerOptions& options = {});
  ~ClipTokenizer();
  ClipTokenizer(const ClipTokenizer&) = delete;
  ClipTokenizer& operator=(const ClipTokenizer&) = delete;

  // The BPE ids of a text, without start/end tokens or truncation.
  std::vector<int> Encode(const std::string& utf8) const;
  // context_length() ids: start, Encode(text), end, then 0s. A longer
  // sequence is cut to context_length() ids whose last is the end token.
  std::vector<int64_t> Tokenize(const std::string& utf8) const;
  // Ids back to text: each token's bytes, "</w>" as a space, invalid UTF-8
  // replaced by U+FFFD (the reference's decode()).
  std::string Decode(const std::vector<int>& ids) const;

  int context_length() const;
  int vocab_size() const;   // 49 408
  int start_token() const;  // 49 406, <start_of_text>
  int end_token() const;    // 49 407, <end_of_text>
  const std::filesystem::path& vocab_path() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vggt_slam
