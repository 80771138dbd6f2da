#include "vggt_slam/nn/clip_tokenizer.h"

// ICU supplies the Unicode character properties, case mapping and
// normalisation that the reference gets from Python's str, the `regex`
// module and unicodedata: the tables are large and versioned, and a
// packaged library keeps them exact and current instead of hand-copied. With
// ICU 72 (Unicode 15.0) the letter, number and whitespace classes and
// str.lower() agree with regex 2026.12 / Python 3.11 on every code point
// assigned in Unicode 15.0 (checked exhaustively when this was written).
#include <unicode/locid.h>
#include <unicode/normalizer2.h>
#include <unicode/uchar.h>
#include <unicode/unistr.h>
#include <unicode/utf8.h>
#include <zlib.h>

#include <array>
#include <cstdlib>
#include <limits>
#include <unordered_map>

#include "html_unescape.h"
#include "vggt_slam/util/error.h"
#include "vggt_slam/util/options.h"

#if !defined(VGGT_SLAM_CLIP_VOCAB_DEFAULT) || \
    !defined(VGGT_SLAM_CLIP_VOCAB_FROM_BIN)
#error "VGGT_SLAM_CLIP_VOCAB_DEFAULT and _FROM_BIN must name the vocabulary"
#endif

namespace vggt_slam {
namespace {

using icu::UnicodeString;

// The reference keeps merges[1 : 49152 - 256 - 2 + 1] of the file: line 0 is
// a version header, and the vocabulary is 256 byte tokens, their 256 "</w>"
// forms, 48 894 merges and the two special tokens.
constexpr int kNumMerges = 49152 - 256 - 2;
constexpr int kVocabSize = 2 * 256 + kNumMerges + 2;
constexpr const char* kStartText = "<start_of_text>";
constexpr const char* kEndText = "<end_of_text>";
constexpr const char* kEndOfWord = "</w>";
constexpr size_t kMaxVocabBytes = size_t{64} << 20;

void CheckUtf8(const std::string& text) {
  const auto* s = reinterpret_cast<const uint8_t*>(text.data());
  const int32_t length = static_cast<int32_t>(text.size());
  for (int32_t i = 0; i < length;) {
    UChar32 c;
    const int32_t at = i;
    U8_NEXT(s, i, length, c);
    if (c < 0) {
      VGGT_SLAM_THROW_INPUT("text is not valid UTF-8 (byte " << at << ")");
    }
  }
}

std::string ToUtf8(const UnicodeString& text) {
  std::string out;
  text.toUTF8String(out);
  return out;
}

// Calls f(c) for each code point.
template <typename F>
void ForEachCodePoint(const UnicodeString& text, F&& f) {
  for (int32_t i = 0; i < text.length(); i = text.moveIndex32(i, 1)) {
    f(text.char32At(i));
  }
}

bool IsLetter(UChar32 c) { return (U_GET_GC_MASK(c) & U_GC_L_MASK) != 0; }
bool IsNumber(UChar32 c) { return (U_GET_GC_MASK(c) & U_GC_N_MASK) != 0; }
// The `regex` module's \s: Unicode White_Space.
bool IsRegexSpace(UChar32 c) { return u_isUWhiteSpace(c); }
// Python's str.isspace (and so str.strip()): White_Space plus the
// information separators U+001C..U+001F.
bool IsPythonSpace(UChar32 c) {
  return u_isUWhiteSpace(c) || (c >= 0x1C && c <= 0x1F);
}
// [^\s\p{L}\p{N}] under IGNORECASE: a negated class also refuses characters
// whose simple case folding is in it (U+0345 folds to a Greek letter, so it
// belongs to no piece and is dropped, as in the reference).
bool IsOther(UChar32 c) {
  const UChar32 folded = u_foldCase(c, U_FOLD_CASE_DEFAULT);
  return !IsRegexSpace(c) && !IsLetter(c) && !IsNumber(c) &&
         !IsLetter(folded) && !IsNumber(folded);
}

// ftfy's LIGATURES table (fix_latin_ligatures).
const char* Ligature(UChar32 c) {
  switch (c) {
    case 0x0132:
      return "IJ";
    case 0x0133:
      return "ij";
    case 0x0149:
      return "\xca\xbcn";
    case 0x01F1:
      return "DZ";
    case 0x01F2:
      return "Dz";
    case 0x01F3:
      return "dz";
    case 0x01C4:
      return "D\xc5\xbd";
    case 0x01C5:
      return "D\xc5\xbe";
    case 0x01C6:
      return "d\xc5\xbe";
    case 0x01C7:
      return "LJ";
    case 0x01C8:
      return "Lj";
    case 0x01C9:
      return "lj";
    case 0x01CA:
      return "NJ";
    case 0x01CB:
      return "Nj";
    case 0x01CC:
      return "nj";
    case 0xFB00:
      return "ff";
    case 0xFB01:
      return "fi";
    case 0xFB02:
      return "fl";
    case 0xFB03:
      return "ffi";
    case 0xFB04:
      return "ffl";
    case 0xFB05:
      return "\xc5\xbft";
    case 0xFB06:
      return "st";
    default:
      return nullptr;
  }
}

// ftfy's remove_control_chars set.
bool IsRemovedControl(UChar32 c) {
  return (c <= 0x08) || c == 0x0B || (c >= 0x0E && c <= 0x1F) || c == 0x7F ||
         (c >= 0x206A && c <= 0x206F) || c == 0xFEFF ||
         (c >= 0xFFF9 && c <= 0xFFFC);
}

// ftfy's ANSI_RE, "\x1b\[(\d|;)*[a-zA-Z]", removed.
UnicodeString RemoveTerminalEscapes(const UnicodeString& text) {
  UnicodeString out;
  for (int32_t i = 0; i < text.length();) {
    if (text.charAt(i) == 0x1B && i + 1 < text.length() &&
        text.charAt(i + 1) == '[') {
      int32_t j = i + 2;
      while (j < text.length() &&
             (u_isdigit(text.char32At(j)) || text.charAt(j) == ';')) {
        j = text.moveIndex32(j, 1);
      }
      const UChar c = j < text.length() ? text.charAt(j) : 0;
      if ((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z')) {
        i = j + 1;
        continue;
      }
    }
    out.append(text.charAt(i++));
  }
  return out;
}

// One pass of the ftfy steps kept here, in ftfy's order. fix_line_breaks is
// left out: every line break it rewrites is whitespace that the later
// whitespace clean-up turns into one space anyway.
UnicodeString FtfyPass(const UnicodeString& text, bool unescape_html) {
  UErrorCode status = U_ZERO_ERROR;
  const icu::Normalizer2* nfc = icu::Normalizer2::getNFCInstance(status);
  const icu::Normalizer2* nfkc = icu::Normalizer2::getNFKCInstance(status);
  VGGT_SLAM_CHECK(U_SUCCESS(status),
                  "ICU normalizers: " << u_errorName(status));
  UnicodeString current =
      unescape_html
          ? UnicodeString::fromUTF8(nn::HtmlUnescapeTerminated(ToUtf8(text)))
          : text;
  UnicodeString fixed;
  ForEachCodePoint(current, [&](UChar32 c) {
    if (const char* ligature = Ligature(c)) {
      fixed.append(UnicodeString::fromUTF8(ligature));
    } else if (c == 0x3000) {  // fix_character_width: ideographic space
      fixed.append(UChar(' '));
    } else if (c >= 0xFF01 && c < 0xFFF0) {  // full- and half-width forms
      fixed.append(nfkc->normalize(UnicodeString(c), status));
    } else if (c == 0x02BC || (c >= 0x2018 && c <= 0x201B)) {  // uncurl
      fixed.append(UChar('\''));
    } else if (c >= 0x201C && c <= 0x201F) {
      fixed.append(UChar('"'));
    } else {
      fixed.append(c);
    }
  });
  current.remove();
  ForEachCodePoint(RemoveTerminalEscapes(fixed), [&](UChar32 c) {
    if (!IsRemovedControl(c)) current.append(c);
  });
  UnicodeString normalized = nfc->normalize(current, status);
  VGGT_SLAM_CHECK(U_SUCCESS(status), "NFC: " << u_errorName(status));
  return normalized;
}

// ftfy.fix_text: line by line (each with its '\n'), every line fixed until a
// pass changes nothing; HTML unescaping stops for good at the first line
// holding a '<'.
UnicodeString FtfySubset(const UnicodeString& text) {
  UnicodeString out;
  bool unescape_html = true;
  for (int32_t begin = 0; begin < text.length();) {
    const int32_t newline = text.indexOf(UChar('\n'), begin);
    const int32_t end = newline < 0 ? text.length() : newline + 1;
    UnicodeString segment(text, begin, end - begin);
    if (segment.indexOf(UChar('<')) >= 0) unescape_html = false;
    while (true) {
      UnicodeString fixed = FtfyPass(segment, unescape_html);
      if (fixed == segment) break;
      segment = fixed;
    }
    out.append(segment);
    begin = end;
  }
  return out;
}

UnicodeString StripPythonSpace(const UnicodeString& text) {
  int32_t begin = 0, end = text.length();
  while (begin < end && IsPythonSpace(text.char32At(begin))) {
    begin = text.moveIndex32(begin, 1);
  }
  while (end > begin) {
    const int32_t previous = text.moveIndex32(end, -1);
    if (!IsPythonSpace(text.char32At(previous))) break;
    end = previous;
  }
  return UnicodeString(text, begin, end - begin);
}

// re.sub(r"\s+", " ", text).strip()
UnicodeString CollapseWhitespace(const UnicodeString& text) {
  UnicodeString out;
  bool in_space = false;
  ForEachCodePoint(text, [&](UChar32 c) {
    if (IsRegexSpace(c)) {
      if (!in_space) out.append(UChar(' '));
      in_space = true;
    } else {
      out.append(c);
      in_space = false;
    }
  });
  return StripPythonSpace(out);
}

UnicodeString CleanText(const std::string& utf8) {
  CheckUtf8(utf8);
  std::string text = ToUtf8(FtfySubset(UnicodeString::fromUTF8(utf8)));
  text = nn::HtmlUnescape(nn::HtmlUnescape(text));
  UnicodeString cleaned =
      CollapseWhitespace(StripPythonSpace(UnicodeString::fromUTF8(text)));
  // str.lower(): full, context-sensitive lower-casing (final sigma), which is
  // what ICU's root locale does.
  return cleaned.toLower(icu::Locale::getRoot());
}

// Whether `text` at `i` starts with the ASCII `word` under the pattern's
// IGNORECASE (simple case folding); returns the end index or -1.
int32_t MatchFolded(const UnicodeString& text, int32_t i, const char* word) {
  for (const char* w = word; *w; ++w) {
    if (i >= text.length()) return -1;
    const UChar32 c = text.char32At(i);
    if (u_foldCase(c, U_FOLD_CASE_DEFAULT) !=
        u_foldCase(static_cast<unsigned char>(*w), U_FOLD_CASE_DEFAULT)) {
      return -1;
    }
    i = text.moveIndex32(i, 1);
  }
  return i;
}

// re.findall of the reference pattern, alternatives in order.
std::vector<std::string> PreTokenize(const UnicodeString& text) {
  static constexpr std::array<const char*, 9> kLiterals = {
      kStartText, kEndText, "'s", "'t", "'re", "'ve", "'m", "'ll", "'d"};
  std::vector<std::string> pieces;
  for (int32_t i = 0; i < text.length();) {
    int32_t end = -1;
    for (const char* literal : kLiterals) {
      if ((end = MatchFolded(text, i, literal)) >= 0) break;
    }
    const UChar32 c = text.char32At(i);
    auto run = [&](bool (*in_class)(UChar32)) {
      int32_t j = i;
      while (j < text.length() && in_class(text.char32At(j))) {
        j = text.moveIndex32(j, 1);
      }
      return j;
    };
    if (end < 0) {
      if (IsLetter(c)) {
        end = run(IsLetter);
      } else if (IsNumber(c)) {
        end = text.moveIndex32(i, 1);
      } else if (IsOther(c)) {
        end = run(IsOther);
      }
    }
    if (end < 0) {  // whitespace, or a character no alternative takes
      i = text.moveIndex32(i, 1);
      continue;
    }
    pieces.push_back(ToUtf8(UnicodeString(text, i, end - i)));
    i = end;
  }
  return pieces;
}

// CLIP's bytes_to_unicode(): the printable Latin-1 bytes stand for
// themselves, the other 68 bytes for U+0100 onwards, in byte order.
std::array<std::string, 256> ByteSymbols() {
  std::array<UChar32, 256> code{};
  std::array<bool, 256> printable{};
  for (int b = 0; b < 256; ++b) {
    printable[b] = (b >= '!' && b <= '~') || (b >= 0xA1 && b <= 0xAC) ||
                   (b >= 0xAE && b <= 0xFF);
  }
  int next = 256;
  for (int b = 0; b < 256; ++b) code[b] = printable[b] ? b : next++;
  std::array<std::string, 256> symbols;
  for (int b = 0; b < 256; ++b) symbols[b] = ToUtf8(UnicodeString(code[b]));
  return symbols;
}

// The order of bytes_to_unicode()'s keys: printable bytes first.
std::vector<int> ByteOrder() {
  std::vector<int> order, rest;
  for (int b = 0; b < 256; ++b) {
    const bool printable = (b >= '!' && b <= '~') || (b >= 0xA1 && b <= 0xAC) ||
                           (b >= 0xAE && b <= 0xFF);
    (printable ? order : rest).push_back(b);
  }
  order.insert(order.end(), rest.begin(), rest.end());
  return order;
}

std::string ReadGzip(const std::filesystem::path& path) {
  gzFile file = gzopen(path.c_str(), "rb");
  if (!file) {
    VGGT_SLAM_THROW_INPUT("cannot open the CLIP vocabulary " << path.string());
  }
  std::string text;
  std::array<char, 1 << 16> buffer;
  int n = 0;
  while ((n = gzread(file, buffer.data(), buffer.size())) > 0) {
    text.append(buffer.data(), n);
    if (text.size() > kMaxVocabBytes) break;
  }
  int error = Z_OK;
  const std::string message = n < 0 ? gzerror(file, &error) : "";
  gzclose(file);
  if (n < 0) {
    VGGT_SLAM_THROW_INPUT("the CLIP vocabulary "
                          << path.string() << " is not a valid gzip file ("
                          << message << ")");
  }
  if (text.size() > kMaxVocabBytes) {
    VGGT_SLAM_THROW_INPUT("the CLIP vocabulary "
                          << path.string() << " is larger than "
                          << (kMaxVocabBytes >> 20) << " MiB uncompressed");
  }
  return text;
}

}  // namespace

bool ClipTokenizerOptions::Check(std::string* why) const {
  VGGT_SLAM_CHECK_OPTION(
      context_length >= 2, context_length, ">= 2 (start and end tokens)");
  return true;
}

std::filesystem::path DefaultClipVocabPath() {
  if (const char* env = std::getenv("VGGT_SLAM_CLIP_VOCAB"); env && *env) {
    return env;
  }
  // An installed program finds the installed copy from its own location.
  std::error_code error;
  const std::filesystem::path self =
      std::filesystem::read_symlink("/proc/self/exe", error);
  if (!error) {
    const std::filesystem::path installed =
        (self.parent_path() / VGGT_SLAM_CLIP_VOCAB_FROM_BIN).lexically_normal();
    if (std::filesystem::is_regular_file(installed, error)) return installed;
  }
  return VGGT_SLAM_CLIP_VOCAB_DEFAULT;
}

std::string CleanClipText(const std::string& utf8) {
  return ToUtf8(CleanText(utf8));
}

struct ClipTokenizer::Impl {
  ClipTokenizerOptions options;
  std::array<std::string, 256> byte_symbols;
  std::unordered_map<std::string, int> encoder;  // symbol -> id
  std::vector<std::string> decoder;              // id -> symbol
  // "first second" -> merge rank (symbols never hold a space).
  std::unordered_map<std::string, int> ranks;

  void Load(const std::filesystem::path& path);
  void Bpe(const std::string& piece, std::vector<int>* ids) const;
};

void ClipTokenizer::Impl::Load(const std::filesystem::path& path) {
  const std::string text = ReadGzip(path);
  byte_symbols = ByteSymbols();
  for (const int b : ByteOrder()) decoder.push_back(byte_symbols[b]);
  for (int i = 0; i < 256; ++i) decoder.push_back(decoder[i] + kEndOfWord);
  size_t pos = text.find('\n');  // skips the version line
  for (int rank = 0; rank < kNumMerges; ++rank) {
    if (pos == std::string::npos) {
      VGGT_SLAM_THROW_INPUT("the CLIP vocabulary "
                            << path.string() << " has " << rank << " merges; "
                            << kNumMerges << " are needed");
    }
    const size_t end = std::min(text.find('\n', pos + 1), text.size());
    const std::string line = text.substr(pos + 1, end - pos - 1);
    const size_t space = line.find(' ');
    if (space == std::string::npos || space == 0 ||
        line.find(' ', space + 1) != std::string::npos ||
        space + 1 == line.size()) {
      VGGT_SLAM_THROW_INPUT("the CLIP vocabulary "
                            << path.string() << " line " << rank + 2
                            << " is not a merge \"a b\"");
    }
    ranks.emplace(line, rank);
    decoder.push_back(line.substr(0, space) + line.substr(space + 1));
    pos = end < text.size() ? end : std::string::npos;
  }
  decoder.push_back(kStartText);
  decoder.push_back(kEndText);
  for (size_t id = 0; id < decoder.size(); ++id) {
    // Later entries win, as in the reference's dict(zip(vocab, ids)).
    encoder[decoder[id]] = static_cast<int>(id);
  }
  VGGT_SLAM_CHECK(static_cast<int>(decoder.size()) == kVocabSize,
                  "CLIP vocabulary size " << decoder.size());
}

void ClipTokenizer::Impl::Bpe(const std::string& piece,
                              std::vector<int>* ids) const {
  std::string symbols_text;
  for (const unsigned char byte : piece) symbols_text += byte_symbols[byte];
  if (symbols_text == kStartText || symbols_text == kEndText) {
    ids->push_back(encoder.at(symbols_text));
    return;
  }
  // One symbol per byte, the last with the end-of-word marker.
  std::vector<std::string> word;
  for (const unsigned char byte : piece) word.push_back(byte_symbols[byte]);
  word.back() += kEndOfWord;
  while (word.size() > 1) {
    int best_rank = std::numeric_limits<int>::max();
    std::string best_first, best_second;
    for (size_t i = 0; i + 1 < word.size(); ++i) {
      const auto it = ranks.find(word[i] + " " + word[i + 1]);
      if (it != ranks.end() && it->second < best_rank) {
        best_rank = it->second;
        best_first = word[i];
        best_second = word[i + 1];
      }
    }
    if (best_rank == std::numeric_limits<int>::max()) break;
    std::vector<std::string> merged;
    for (size_t i = 0; i < word.size(); ++i) {
      if (i + 1 < word.size() && word[i] == best_first &&
          word[i + 1] == best_second) {
        merged.push_back(best_first + best_second);
        ++i;
      } else {
        merged.push_back(word[i]);
      }
    }
    word = std::move(merged);
  }
  for (const std::string& symbol : word) {
    const auto it = encoder.find(symbol);
    VGGT_SLAM_CHECK(it != encoder.end(), "BPE symbol not in the vocabulary");
    ids->push_back(it->second);
  }
}

ClipTokenizer::ClipTokenizer(const ClipTokenizerOptions& options)
    : impl_(std::make_unique<Impl>()) {
  std::string why;
  if (!options.Check(&why)) {
    VGGT_SLAM_THROW_INPUT("CLIP tokenizer options: " << why);
  }
  impl_->options = options;
  if (impl_->options.vocab_path.empty()) {
    impl_->options.vocab_path = DefaultClipVocabPath();
  }
  impl_->Load(impl_->options.vocab_path);
}

ClipTokenizer::~ClipTokenizer() = default;

std::vector<int> ClipTokenizer::Encode(const std::string& utf8) const {
  std::vector<int> ids;
  for (const std::string& piece : PreTokenize(CleanText(utf8))) {
    impl_->Bpe(piece, &ids);
  }
  return ids;
}

std::vector<int64_t> ClipTokenizer::Tokenize(const std::string& utf8) const {
  const size_t length = impl_->options.context_length;
  std::vector<int64_t> ids = {start_token()};
  for (const int id : Encode(utf8)) ids.push_back(id);
  ids.push_back(end_token());
  if (ids.size() > length) {
    ids.resize(length);
    ids.back() = end_token();
  }
  ids.resize(length, 0);
  return ids;
}

std::string ClipTokenizer::Decode(const std::vector<int>& ids) const {
  std::string symbols;
  for (const int id : ids) {
    if (id < 0 || id >= vocab_size()) {
      VGGT_SLAM_THROW_INPUT("token id " << id
                                        << " is outside the vocabulary (0.."
                                        << vocab_size() - 1 << ")");
    }
    symbols += impl_->decoder[id];
  }
  // Symbols back to bytes; "</w>" (plain ASCII symbols) becomes a space.
  std::unordered_map<UChar32, char> byte_of;
  for (int b = 0; b < 256; ++b) {
    byte_of[UnicodeString::fromUTF8(impl_->byte_symbols[b]).char32At(0)] =
        static_cast<char>(b);
  }
  std::string bytes;
  const UnicodeString text = UnicodeString::fromUTF8(symbols);
  ForEachCodePoint(text, [&](UChar32 c) { bytes.push_back(byte_of.at(c)); });
  std::string out;
  for (size_t i = 0; i < bytes.size();) {
    if (bytes.compare(i, 4, kEndOfWord) == 0) {
      out.push_back(' ');
      i += 4;
    } else {
      out.push_back(bytes[i++]);
    }
  }
  // errors="replace"
  return ToUtf8(UnicodeString::fromUTF8(out));
}

int ClipTokenizer::context_length() const {
  return impl_->options.context_length;
}
int ClipTokenizer::vocab_size() const { return kVocabSize; }
int ClipTokenizer::start_token() const { return kVocabSize - 2; }
int ClipTokenizer::end_token() const { return kVocabSize - 1; }
const std::filesystem::path& ClipTokenizer::vocab_path() const {
  return impl_->options.vocab_path;
}

}  // namespace vggt_slam
