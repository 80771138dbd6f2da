// HtmlUnescape and HtmlUnescapeTerminated against values printed by Python
// 3.11's html.unescape and ftfy 6.3's fixes.unescape_html.
#include "html_unescape.h"

#include <gtest/gtest.h>

namespace vggt_slam::nn {
namespace {

struct Case {
  const char* text;
  const char* python;  // html.unescape(text)
  const char* ftfy;    // ftfy.fixes.unescape_html(text)
};

constexpr Case kCases[] = {
    {"&amp;", "&", "&"},
    {"&amp", "&", "&amp"},
    {"&ampx", "&x", "&ampx"},
    {"&notit;", "\xc2\xacit;", "&notit;"},
    {"&alpha;", "\xce\xb1", "\xce\xb1"},
    {"&alpha", "&alpha", "&alpha"},
    {"&#128;", "\xe2\x82\xac", "\xe2\x82\xac"},
    {"&#0;", "\xef\xbf\xbd", "\xef\xbf\xbd"},
    {"&#xD800;", "\xef\xbf\xbd", "\xef\xbf\xbd"},
    {"&#1;", "", ""},
    {"&#x41", "A", "&#x41"},
    {"&#65a", "Aa", "&#65a"},
    {"&#", "&#", "&#"},
    {"&;", "&;", "&;"},
    {"&lang;", "\xe2\x9f\xa8", "\xe2\x9f\xa8"},  // HTML5's value, not HTML 4's
    {"&AMP", "&", "&AMP"},
    {"&copy2024",
     "\xc2\xa9"
     "2024",
     "&copy2024"},
    {"&#99999999999;", "\xef\xbf\xbd", "\xef\xbf\xbd"},
    {"&#x110000;", "\xef\xbf\xbd", "\xef\xbf\xbd"},
    {"&eacute;&Eacute;", "\xc3\xa9\xc3\x89", "\xc3\xa9\xc3\x89"},
    {"caf\xc3\xa9 &lt;3", "caf\xc3\xa9 <3", "caf\xc3\xa9 <3"},
};

TEST(HtmlUnescapeTest, MatchesPythonHtmlUnescape) {
  for (const Case& c : kCases) {
    EXPECT_EQ(HtmlUnescape(c.text), c.python) << c.text;
  }
}

TEST(HtmlUnescapeTest, TerminatedPassMatchesFtfy) {
  for (const Case& c : kCases) {
    EXPECT_EQ(HtmlUnescapeTerminated(c.text), c.ftfy) << c.text;
  }
}

TEST(HtmlUnescapeTest, LeavesHtml5OnlyNamesAlone) {
  // Python gives U+2713; the table holds HTML 4's names only
  // (docs/pe_core.md).
  EXPECT_EQ(HtmlUnescape("&checkmark;"), "&checkmark;");
}

}  // namespace
}  // namespace vggt_slam::nn
