#include "coordinator/csv_table.h"

#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

namespace cher::coordinator {
namespace {

// splits one line at commas; fields may be double-quoted (quotes doubled inside)
std::vector<std::string> SplitLine(const std::string& line) {
  std::vector<std::string> fields;
  std::string field;
  bool quoted = false;
  for (size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        field += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        field += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      fields.push_back(field);
      field.clear();
    } else if (c != '\r') {
      field += c;
    }
  }
  fields.push_back(field);
  return fields;
}

}  // namespace

std::optional<double> ParseNumber(const std::string& text) {
  size_t begin = text.find_first_not_of(' ');
  if (begin == std::string::npos) return std::nullopt;
  const size_t end = text.find_last_not_of(' ') + 1;
  std::string t = text.substr(begin, end - begin);
  if (t == "nan" || t == "NaN" || t == "-nan") return std::numeric_limits<double>::quiet_NaN();
  if (!t.empty() && t[0] == '+') t.erase(0, 1);
  double value = 0;
  const auto [ptr, ec] = std::from_chars(t.data(), t.data() + t.size(), value);
  if (ec != std::errc() || ptr != t.data() + t.size()) return std::nullopt;
  return value;
}

CsvTable CsvTable::Parse(const std::string& text) {
  CsvTable table;
  std::istringstream in(text);
  std::string line;
  bool first = true;
  while (std::getline(in, line)) {
    if (line.empty() || line == "\r") continue;
    std::vector<std::string> fields = SplitLine(line);
    if (first) {
      table.header_ = std::move(fields);
      first = false;
    } else if (fields.size() == table.header_.size()) {
      table.rows_.push_back(std::move(fields));
    }
  }
  // a last line without its newline may still be growing: keep it only when complete
  if (!text.empty() && text.back() != '\n' && !table.rows_.empty()) {
    const size_t last_break = text.find_last_of('\n');
    const std::string tail = text.substr(last_break == std::string::npos ? 0 : last_break + 1);
    if (SplitLine(tail).size() == table.header_.size()) table.rows_.pop_back();
  }
  return table;
}

CsvTable CsvTable::Read(const std::string& path) {
  std::ifstream in(path);
  if (!in.good()) return {};
  std::stringstream text;
  text << in.rdbuf();
  return Parse(text.str());
}

std::optional<size_t> CsvTable::Find(const std::string& name) const {
  for (size_t i = 0; i < header_.size(); ++i) {
    if (header_[i] == name) return i;
  }
  return std::nullopt;
}

std::vector<double> CsvTable::Numbers(const std::string& name) const {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> values(rows_.size(), nan);
  const std::optional<size_t> column = Find(name);
  if (!column) return values;
  for (size_t r = 0; r < rows_.size(); ++r)
    values[r] = ParseNumber(rows_[r][*column]).value_or(nan);
  return values;
}

std::optional<double> CsvTable::Last(const std::string& name) const {
  const std::optional<size_t> column = Find(name);
  if (!column || rows_.empty()) return std::nullopt;
  return ParseNumber(rows_.back()[*column]);
}

}  // namespace cher::coordinator
