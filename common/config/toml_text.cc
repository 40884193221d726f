#include "common/config/toml_text.h"

#include <fstream>
#include <sstream>

#include "common/util/check.h"

namespace cher::config {

std::string ReadTextFile(const std::string& path, const std::string& what) {
  std::ifstream in(path);
  CHER_THROW_UNLESS(in.good(), "cannot read ", what, " '", path, "'");
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

toml::table ParseToml(const std::string& text, const std::string& source) {
  try {
    return toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    std::ostringstream where;
    where << e.source().begin;
    CHER_THROW_UNLESS(false, source, ": ", e.description(), " at ", where.str());
  }
  return {};
}

}  // namespace cher::config
