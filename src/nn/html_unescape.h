// HTML character references in UTF-8 text, decoded the way the CLIP
// tokenizer's Python cleaning does (clip_tokenizer.h): html.unescape, and the
// stricter pass of ftfy.fixes.unescape_html. Internal to src/nn.
#pragma once

#include <string>

namespace vggt_slam::nn {

// Python's html.unescape: numeric references (&#65;, &#x41;, with or without
// ';'; the Windows-1252 remapping of 0x80-0x9F, U+FFFD for 0, surrogates and
// values above U+10FFFF, nothing for the other invalid code points) and the
// named references of HTML 4 plus &apos; with the HTML5 values, including the
// legacy names that HTML5 accepts without ';' (&amp, &copy, "&ampx" ->
// "&x"). Named references that only HTML5 defines (&checkmark;) are left
// as they are.
std::string HtmlUnescape(const std::string& utf8);

// ftfy's pass: only "&name;" and "&#...;" spans of at most 24 letters or
// digits, each decoded only when html.unescape consumes all of it. ftfy's
// extra all-caps names (&EACUTE;) are not decoded.
std::string HtmlUnescapeTerminated(const std::string& utf8);

}  // namespace vggt_slam::nn
