#pragma once
/// @file
/// Reading a TOML file with errors that name it: the one way run configs, overlays and sweep
/// files are read.

#include <string>

#include <toml++/toml.h>

namespace cher::config {

/// The whole text of `path`. @throws cher::Error "cannot read <what> '<path>'".
std::string ReadTextFile(const std::string& path, const std::string& what);

/// `text` parsed as TOML. @throws cher::Error "<source>: <what toml++ says> at line:column".
toml::table ParseToml(const std::string& text, const std::string& source);

}  // namespace cher::config
