// XML 1.0 escaping for the JUnit and HTML reports (hypercube verify, hypercube hil): the five
// entities; in attribute values line breaks and tabs as character references (an attribute's
// raw newline would be normalised to a space); other control characters, which XML 1.0 does not
// allow, as '?'.
#ifndef HC_SIM_XML_TEXT_HPP
#define HC_SIM_XML_TEXT_HPP

#include <string>

namespace hc::sim {

inline std::string xml_escape(const std::string& s, bool attribute) {
  std::string o;
  o.reserve(s.size());
  for (const char ch : s) {
    const auto u = static_cast<unsigned char>(ch);
    switch (ch) {
      case '&':
        o += "&amp;";
        break;
      case '<':
        o += "&lt;";
        break;
      case '>':
        o += "&gt;";
        break;
      case '"':
        o += "&quot;";
        break;
      case '\'':
        o += "&apos;";
        break;
      case '\n':
        o += attribute ? "&#10;" : "\n";
        break;
      case '\r':
        o += attribute ? "&#13;" : "\r";
        break;
      case '\t':
        o += attribute ? "&#9;" : "\t";
        break;
      default:
        o += (u < 0x20 || u == 0x7F) ? '?' : ch;
    }
  }
  return o;
}

}  // namespace hc::sim

#endif  // HC_SIM_XML_TEXT_HPP
