#include "html_unescape.h"

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <cstring>
#include <iterator>
#include <optional>

namespace vggt_slam::nn {
namespace {

struct Entity {
  const char* name;   // without ';'
  const char* value;  // UTF-8
  bool legacy;        // also valid without ';' (HTML5's legacy names)
};

// Python 3.11's html.entities.html5 restricted to the names of
// html.entities.name2codepoint (HTML 4), "apos" and the upper-case legacy
// aliases, sorted by name. Generated once with
//   names = sorted(set(name2codepoint) | {"apos", "AMP", "COPY", "GT", "LT",
//                                         "QUOT", "REG"})
//   (name, html5[name + ";"], name in html5) for each name
// HTML5's ~2000 further names are rare in captions and queries; leaving them
// out keeps this table small (docs/pe_core.md).
constexpr Entity kEntities[] = {
    {"AElig", "\xc3\x86", true},
    {"AMP", "&", true},
    {"Aacute", "\xc3\x81", true},
    {"Acirc", "\xc3\x82", true},
    {"Agrave", "\xc3\x80", true},
    {"Alpha", "\xce\x91", false},
    {"Aring", "\xc3\x85", true},
    {"Atilde", "\xc3\x83", true},
    {"Auml", "\xc3\x84", true},
    {"Beta", "\xce\x92", false},
    {"COPY", "\xc2\xa9", true},
    {"Ccedil", "\xc3\x87", true},
    {"Chi", "\xce\xa7", false},
    {"Dagger", "\xe2\x80\xa1", false},
    {"Delta", "\xce\x94", false},
    {"ETH", "\xc3\x90", true},
    {"Eacute", "\xc3\x89", true},
    {"Ecirc", "\xc3\x8a", true},
    {"Egrave", "\xc3\x88", true},
    {"Epsilon", "\xce\x95", false},
    {"Eta", "\xce\x97", false},
    {"Euml", "\xc3\x8b", true},
    {"GT", ">", true},
    {"Gamma", "\xce\x93", false},
    {"Iacute", "\xc3\x8d", true},
    {"Icirc", "\xc3\x8e", true},
    {"Igrave", "\xc3\x8c", true},
    {"Iota", "\xce\x99", false},
    {"Iuml", "\xc3\x8f", true},
    {"Kappa", "\xce\x9a", false},
    {"LT", "<", true},
    {"Lambda", "\xce\x9b", false},
    {"Mu", "\xce\x9c", false},
    {"Ntilde", "\xc3\x91", true},
    {"Nu", "\xce\x9d", false},
    {"OElig", "\xc5\x92", false},
    {"Oacute", "\xc3\x93", true},
    {"Ocirc", "\xc3\x94", true},
    {"Ograve", "\xc3\x92", true},
    {"Omega", "\xce\xa9", false},
    {"Omicron", "\xce\x9f", false},
    {"Oslash", "\xc3\x98", true},
    {"Otilde", "\xc3\x95", true},
    {"Ouml", "\xc3\x96", true},
    {"Phi", "\xce\xa6", false},
    {"Pi", "\xce\xa0", false},
    {"Prime", "\xe2\x80\xb3", false},
    {"Psi", "\xce\xa8", false},
    {"QUOT", "\x22", true},
    {"REG", "\xc2\xae", true},
    {"Rho", "\xce\xa1", false},
    {"Scaron", "\xc5\xa0", false},
    {"Sigma", "\xce\xa3", false},
    {"THORN", "\xc3\x9e", true},
    {"Tau", "\xce\xa4", false},
    {"Theta", "\xce\x98", false},
    {"Uacute", "\xc3\x9a", true},
    {"Ucirc", "\xc3\x9b", true},
    {"Ugrave", "\xc3\x99", true},
    {"Upsilon", "\xce\xa5", false},
    {"Uuml", "\xc3\x9c", true},
    {"Xi", "\xce\x9e", false},
    {"Yacute", "\xc3\x9d", true},
    {"Yuml", "\xc5\xb8", false},
    {"Zeta", "\xce\x96", false},
    {"aacute", "\xc3\xa1", true},
    {"acirc", "\xc3\xa2", true},
    {"acute", "\xc2\xb4", true},
    {"aelig", "\xc3\xa6", true},
    {"agrave", "\xc3\xa0", true},
    {"alefsym", "\xe2\x84\xb5", false},
    {"alpha", "\xce\xb1", false},
    {"amp", "&", true},
    {"and", "\xe2\x88\xa7", false},
    {"ang", "\xe2\x88\xa0", false},
    {"apos", "'", false},
    {"aring", "\xc3\xa5", true},
    {"asymp", "\xe2\x89\x88", false},
    {"atilde", "\xc3\xa3", true},
    {"auml", "\xc3\xa4", true},
    {"bdquo", "\xe2\x80\x9e", false},
    {"beta", "\xce\xb2", false},
    {"brvbar", "\xc2\xa6", true},
    {"bull", "\xe2\x80\xa2", false},
    {"cap", "\xe2\x88\xa9", false},
    {"ccedil", "\xc3\xa7", true},
    {"cedil", "\xc2\xb8", true},
    {"cent", "\xc2\xa2", true},
    {"chi", "\xcf\x87", false},
    {"circ", "\xcb\x86", false},
    {"clubs", "\xe2\x99\xa3", false},
    {"cong", "\xe2\x89\x85", false},
    {"copy", "\xc2\xa9", true},
    {"crarr", "\xe2\x86\xb5", false},
    {"cup", "\xe2\x88\xaa", false},
    {"curren", "\xc2\xa4", true},
    {"dArr", "\xe2\x87\x93", false},
    {"dagger", "\xe2\x80\xa0", false},
    {"darr", "\xe2\x86\x93", false},
    {"deg", "\xc2\xb0", true},
    {"delta", "\xce\xb4", false},
    {"diams", "\xe2\x99\xa6", false},
    {"divide", "\xc3\xb7", true},
    {"eacute", "\xc3\xa9", true},
    {"ecirc", "\xc3\xaa", true},
    {"egrave", "\xc3\xa8", true},
    {"empty", "\xe2\x88\x85", false},
    {"emsp", "\xe2\x80\x83", false},
    {"ensp", "\xe2\x80\x82", false},
    {"epsilon", "\xce\xb5", false},
    {"equiv", "\xe2\x89\xa1", false},
    {"eta", "\xce\xb7", false},
    {"eth", "\xc3\xb0", true},
    {"euml", "\xc3\xab", true},
    {"euro", "\xe2\x82\xac", false},
    {"exist", "\xe2\x88\x83", false},
    {"fnof", "\xc6\x92", false},
    {"forall", "\xe2\x88\x80", false},
    {"frac12", "\xc2\xbd", true},
    {"frac14", "\xc2\xbc", true},
    {"frac34", "\xc2\xbe", true},
    {"frasl", "\xe2\x81\x84", false},
    {"gamma", "\xce\xb3", false},
    {"ge", "\xe2\x89\xa5", false},
    {"gt", ">", true},
    {"hArr", "\xe2\x87\x94", false},
    {"harr", "\xe2\x86\x94", false},
    {"hearts", "\xe2\x99\xa5", false},
    {"hellip", "\xe2\x80\xa6", false},
    {"iacute", "\xc3\xad", true},
    {"icirc", "\xc3\xae", true},
    {"iexcl", "\xc2\xa1", true},
    {"igrave", "\xc3\xac", true},
    {"image", "\xe2\x84\x91", false},
    {"infin", "\xe2\x88\x9e", false},
    {"int", "\xe2\x88\xab", false},
    {"iota", "\xce\xb9", false},
    {"iquest", "\xc2\xbf", true},
    {"isin", "\xe2\x88\x88", false},
    {"iuml", "\xc3\xaf", true},
    {"kappa", "\xce\xba", false},
    {"lArr", "\xe2\x87\x90", false},
    {"lambda", "\xce\xbb", false},
    {"lang", "\xe2\x9f\xa8", false},
    {"laquo", "\xc2\xab", true},
    {"larr", "\xe2\x86\x90", false},
    {"lceil", "\xe2\x8c\x88", false},
    {"ldquo", "\xe2\x80\x9c", false},
    {"le", "\xe2\x89\xa4", false},
    {"lfloor", "\xe2\x8c\x8a", false},
    {"lowast", "\xe2\x88\x97", false},
    {"loz", "\xe2\x97\x8a", false},
    {"lrm", "\xe2\x80\x8e", false},
    {"lsaquo", "\xe2\x80\xb9", false},
    {"lsquo", "\xe2\x80\x98", false},
    {"lt", "<", true},
    {"macr", "\xc2\xaf", true},
    {"mdash", "\xe2\x80\x94", false},
    {"micro", "\xc2\xb5", true},
    {"middot", "\xc2\xb7", true},
    {"minus", "\xe2\x88\x92", false},
    {"mu", "\xce\xbc", false},
    {"nabla", "\xe2\x88\x87", false},
    {"nbsp", "\xc2\xa0", true},
    {"ndash", "\xe2\x80\x93", false},
    {"ne", "\xe2\x89\xa0", false},
    {"ni", "\xe2\x88\x8b", false},
    {"not", "\xc2\xac", true},
    {"notin", "\xe2\x88\x89", false},
    {"nsub", "\xe2\x8a\x84", false},
    {"ntilde", "\xc3\xb1", true},
    {"nu", "\xce\xbd", false},
    {"oacute", "\xc3\xb3", true},
    {"ocirc", "\xc3\xb4", true},
    {"oelig", "\xc5\x93", false},
    {"ograve", "\xc3\xb2", true},
    {"oline", "\xe2\x80\xbe", false},
    {"omega", "\xcf\x89", false},
    {"omicron", "\xce\xbf", false},
    {"oplus", "\xe2\x8a\x95", false},
    {"or", "\xe2\x88\xa8", false},
    {"ordf", "\xc2\xaa", true},
    {"ordm", "\xc2\xba", true},
    {"oslash", "\xc3\xb8", true},
    {"otilde", "\xc3\xb5", true},
    {"otimes", "\xe2\x8a\x97", false},
    {"ouml", "\xc3\xb6", true},
    {"para", "\xc2\xb6", true},
    {"part", "\xe2\x88\x82", false},
    {"permil", "\xe2\x80\xb0", false},
    {"perp", "\xe2\x8a\xa5", false},
    {"phi", "\xcf\x86", false},
    {"pi", "\xcf\x80", false},
    {"piv", "\xcf\x96", false},
    {"plusmn", "\xc2\xb1", true},
    {"pound", "\xc2\xa3", true},
    {"prime", "\xe2\x80\xb2", false},
    {"prod", "\xe2\x88\x8f", false},
    {"prop", "\xe2\x88\x9d", false},
    {"psi", "\xcf\x88", false},
    {"quot", "\x22", true},
    {"rArr", "\xe2\x87\x92", false},
    {"radic", "\xe2\x88\x9a", false},
    {"rang", "\xe2\x9f\xa9", false},
    {"raquo", "\xc2\xbb", true},
    {"rarr", "\xe2\x86\x92", false},
    {"rceil", "\xe2\x8c\x89", false},
    {"rdquo", "\xe2\x80\x9d", false},
    {"real", "\xe2\x84\x9c", false},
    {"reg", "\xc2\xae", true},
    {"rfloor", "\xe2\x8c\x8b", false},
    {"rho", "\xcf\x81", false},
    {"rlm", "\xe2\x80\x8f", false},
    {"rsaquo", "\xe2\x80\xba", false},
    {"rsquo", "\xe2\x80\x99", false},
    {"sbquo", "\xe2\x80\x9a", false},
    {"scaron", "\xc5\xa1", false},
    {"sdot", "\xe2\x8b\x85", false},
    {"sect", "\xc2\xa7", true},
    {"shy", "\xc2\xad", true},
    {"sigma", "\xcf\x83", false},
    {"sigmaf", "\xcf\x82", false},
    {"sim", "\xe2\x88\xbc", false},
    {"spades", "\xe2\x99\xa0", false},
    {"sub", "\xe2\x8a\x82", false},
    {"sube", "\xe2\x8a\x86", false},
    {"sum", "\xe2\x88\x91", false},
    {"sup", "\xe2\x8a\x83", false},
    {"sup1", "\xc2\xb9", true},
    {"sup2", "\xc2\xb2", true},
    {"sup3", "\xc2\xb3", true},
    {"supe", "\xe2\x8a\x87", false},
    {"szlig", "\xc3\x9f", true},
    {"tau", "\xcf\x84", false},
    {"there4", "\xe2\x88\xb4", false},
    {"theta", "\xce\xb8", false},
    {"thetasym", "\xcf\x91", false},
    {"thinsp", "\xe2\x80\x89", false},
    {"thorn", "\xc3\xbe", true},
    {"tilde", "\xcb\x9c", false},
    {"times", "\xc3\x97", true},
    {"trade", "\xe2\x84\xa2", false},
    {"uArr", "\xe2\x87\x91", false},
    {"uacute", "\xc3\xba", true},
    {"uarr", "\xe2\x86\x91", false},
    {"ucirc", "\xc3\xbb", true},
    {"ugrave", "\xc3\xb9", true},
    {"uml", "\xc2\xa8", true},
    {"upsih", "\xcf\x92", false},
    {"upsilon", "\xcf\x85", false},
    {"uuml", "\xc3\xbc", true},
    {"weierp", "\xe2\x84\x98", false},
    {"xi", "\xce\xbe", false},
    {"yacute", "\xc3\xbd", true},
    {"yen", "\xc2\xa5", true},
    {"yuml", "\xc3\xbf", true},
    {"zeta", "\xce\xb6", false},
    {"zwj", "\xe2\x80\x8d", false},
    {"zwnj", "\xe2\x80\x8c", false},
};

const Entity* FindEntity(const std::string& name) {
  const auto end = std::end(kEntities);
  const auto it = std::lower_bound(std::begin(kEntities),
                                   end,
                                   name,
                                   [](const Entity& e, const std::string& n) {
                                     return std::strcmp(e.name, n.c_str()) < 0;
                                   });
  return it != end && name == it->name ? it : nullptr;
}

void AppendUtf8(uint32_t cp, std::string* out) {
  if (cp < 0x80) {
    out->push_back(static_cast<char>(cp));
  } else if (cp < 0x800) {
    out->push_back(static_cast<char>(0xC0 | (cp >> 6)));
    out->push_back(static_cast<char>(0x80 | (cp & 0x3F)));
  } else if (cp < 0x10000) {
    out->push_back(static_cast<char>(0xE0 | (cp >> 12)));
    out->push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F)));
    out->push_back(static_cast<char>(0x80 | (cp & 0x3F)));
  } else {
    out->push_back(static_cast<char>(0xF0 | (cp >> 18)));
    out->push_back(static_cast<char>(0x80 | ((cp >> 12) & 0x3F)));
    out->push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F)));
    out->push_back(static_cast<char>(0x80 | (cp & 0x3F)));
  }
}

// html's _invalid_charrefs for 0x80-0x9F: Windows-1252, where the code page
// has a character (the five holes map to themselves).
constexpr uint16_t kWindows1252[32] = {
    0x20AC, 0x81,   0x201A, 0x0192, 0x201E, 0x2026, 0x2020, 0x2021,
    0x02C6, 0x2030, 0x0160, 0x2039, 0x0152, 0x8D,   0x017D, 0x8F,
    0x90,   0x2018, 0x2019, 0x201C, 0x201D, 0x2022, 0x2013, 0x2014,
    0x02DC, 0x2122, 0x0161, 0x203A, 0x0153, 0x9D,   0x017E, 0x0178};

// html._replace_charref's numeric branch; `value` saturates above 0x110000.
void AppendCharRef(uint64_t value, std::string* out) {
  if (value == 0) return AppendUtf8(0xFFFD, out);
  if (value == 0x0D) return out->push_back('\r');
  if (value >= 0x80 && value <= 0x9F) {
    return AppendUtf8(kWindows1252[value - 0x80], out);
  }
  if ((value >= 0xD800 && value <= 0xDFFF) || value > 0x10FFFF) {
    return AppendUtf8(0xFFFD, out);
  }
  const bool invalid =
      (value >= 0x1 && value <= 0x8) || value == 0xB ||
      (value >= 0xE && value <= 0x1F) || (value >= 0x7F && value <= 0x9F) ||
      (value >= 0xFDD0 && value <= 0xFDEF) || (value & 0xFFFE) == 0xFFFE;
  if (!invalid) AppendUtf8(static_cast<uint32_t>(value), out);
}

bool IsDigit(char c, bool hex) {
  return (c >= '0' && c <= '9') ||
         (hex && ((c >= 'a' && c <= 'f') || (c >= 'A' && c <= 'F')));
}

// A numeric reference at text[pos] == '&' followed by '#': "&#[0-9]+;?" or
// "&#[xX][0-9a-fA-F]+;?". Appends its value and returns the end, or nullopt
// when the syntax does not match.
std::optional<size_t> DecodeNumeric(const std::string& text,
                                    size_t pos,
                                    std::string* out) {
  size_t i = pos + 2;
  const bool hex = i < text.size() && (text[i] == 'x' || text[i] == 'X');
  if (hex) ++i;
  const size_t digits_begin = i;
  uint64_t value = 0;
  while (i < text.size() && IsDigit(text[i], hex)) {
    const char c = text[i];
    const uint64_t digit = c <= '9' ? c - '0' : (c | 0x20) - 'a' + 10;
    value = std::min<uint64_t>(value * (hex ? 16 : 10) + digit, 0x110000);
    ++i;
  }
  if (i == digits_begin) return std::nullopt;
  if (i < text.size() && text[i] == ';') ++i;
  AppendCharRef(value, out);
  return i;
}

bool IsNameChar(char c) {
  return c != '\t' && c != '\n' && c != '\f' && c != ' ' && c != '<' &&
         c != '&' && c != '#' && c != ';';
}

// A named reference after the '&' at text[pos]: the span
// "[^\t\n\f <&#;]{1,32};?" (32 code points), looked up whole, else by its
// longest legacy prefix (at least 2 characters).
std::optional<size_t> DecodeNamed(const std::string& text,
                                  size_t pos,
                                  std::string* out) {
  size_t i = pos + 1;
  int chars = 0;
  while (i < text.size() && IsNameChar(text[i])) {
    if ((static_cast<unsigned char>(text[i]) & 0xC0) != 0x80) {
      if (chars == 32) break;
      ++chars;
    }
    ++i;
  }
  if (chars == 0) return std::nullopt;
  const bool semicolon = i < text.size() && text[i] == ';';
  const std::string name = text.substr(pos + 1, i - pos - 1);
  if (semicolon) ++i;
  if (const Entity* e = FindEntity(name); e && (semicolon || e->legacy)) {
    out->append(e->value);
    return i;
  }
  for (size_t length = name.size() - (semicolon ? 0 : 1); length >= 2;
       --length) {
    if (const Entity* e = FindEntity(name.substr(0, length)); e && e->legacy) {
      out->append(e->value);
      out->append(text, pos + 1 + length, i - pos - 1 - length);
      return i;
    }
  }
  return std::nullopt;
}

}  // namespace

std::string HtmlUnescape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (size_t pos = 0; pos < text.size();) {
    std::optional<size_t> end;
    if (text[pos] == '&') {
      end = pos + 1 < text.size() && text[pos + 1] == '#'
                ? DecodeNumeric(text, pos, &out)
                : DecodeNamed(text, pos, &out);
    }
    if (end) {
      pos = *end;
    } else {
      out.push_back(text[pos++]);
    }
  }
  return out;
}

std::string HtmlUnescapeTerminated(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (size_t pos = 0; pos < text.size();) {
    if (text[pos] != '&') {
      out.push_back(text[pos++]);
      continue;
    }
    // "&#?[0-9A-Za-z]{1,24};"
    size_t i = pos + 1;
    const bool numeric = i < text.size() && text[i] == '#';
    if (numeric) ++i;
    const size_t begin = i;
    while (i < text.size() && i - begin < 24 &&
           std::isalnum(static_cast<unsigned char>(text[i]))) {
      ++i;
    }
    if (i == begin || i >= text.size() || text[i] != ';') {
      out.push_back(text[pos++]);
      continue;
    }
    const std::string span = text.substr(pos, i + 1 - pos);
    if (numeric) {
      // Kept unless html.unescape consumes the whole span, ';' included.
      std::string decoded;
      const std::optional<size_t> end = DecodeNumeric(span, 0, &decoded);
      out.append(end && *end == span.size() ? decoded : span);
    } else {
      const Entity* e = FindEntity(span.substr(1, span.size() - 2));
      out.append(e ? e->value : span);
    }
    pos = i + 1;
  }
  return out;
}

}  // namespace vggt_slam::nn
