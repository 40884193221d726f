#include "common/util/csv.h"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "common/util/atomic_file.h"
#include "common/util/check.h"
#include "common/util/checked_file.h"

namespace cher {
namespace {

namespace fs = std::filesystem;

// A file written before its table had its last columns (a run resumed by a newer build) gets
// them: the new header and every whole row padded with empty cells, rewritten atomically. Any
// other header is another table, refused.
void ExtendHeader(const std::string& path, const std::string& first,
                  const std::vector<std::string>& columns) {
  const std::vector<std::string> old = SplitCsvLine(first);
  const bool prefix =
      old.size() < columns.size() && std::equal(old.begin(), old.end(), columns.begin());
  CHER_THROW_UNLESS(prefix, path, " has header '", first, "', expected '", CsvLine(columns), "'");
  std::ifstream in(path);
  std::string line, text = CsvLine(columns) + "\n";
  std::getline(in, line);
  while (std::getline(in, line)) {
    if (SplitCsvLine(line).size() != old.size()) continue;  // a torn line: no row of the table
    text += line + std::string(columns.size() - old.size(), ',') + "\n";
  }
  WriteFileAtomically(path, text);
}

}  // namespace

std::string CsvLine(const std::vector<std::string>& cells) {
  std::string line;
  for (size_t i = 0; i < cells.size(); ++i) {
    if (i) line += ',';
    const std::string& cell = cells[i];
    if (cell.find_first_of(",\"\n\r") == std::string::npos) {
      line += cell;
      continue;
    }
    line += '"';
    for (char c : cell) line += c == '"' ? std::string("\"\"") : std::string(1, c);
    line += '"';
  }
  return line;
}

std::vector<std::string> SplitCsvLine(const std::string& line) {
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
    std::vector<std::string> fields = SplitCsvLine(line);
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
    if (SplitCsvLine(tail).size() == table.header_.size()) table.rows_.pop_back();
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

CsvAppender::CsvAppender(const std::string& path, std::vector<std::string> columns)
    : path_(path), columns_(std::move(columns)) {
  const std::string header = CsvLine(columns_);
  bool exists = false;
  {
    std::ifstream in(path);
    std::string first;
    if (in.good() && std::getline(in, first)) {
      exists = true;
      if (first != header) ExtendHeader(path, first, columns_);
    }
  }
  file_ = std::fopen(path.c_str(), "a");
  CHER_THROW_UNLESS(file_ != nullptr, "cannot open ", path, ": ", std::strerror(errno));
  if (!exists) {
    std::fprintf(file_, "%s\n", header.c_str());
    std::fflush(file_);
  }
}

CsvAppender::~CsvAppender() {
  if (file_) std::fclose(file_);
}

void CsvAppender::Row(const std::vector<std::string>& values) {
  CHER_THROW_UNLESS(values.size() == columns_.size(), path_, ": row has ", values.size(),
                    " values, the header ", columns_.size());
  std::fprintf(file_, "%s\n", CsvLine(values).c_str());
}

void CsvAppender::Flush() {
  if (std::fflush(file_) != 0) ThrowIoError("cannot write " + path_);
}

int64_t CsvAppender::Supersede(const std::string& column, int64_t limit,
                               const std::string& superseded_path) {
  const auto at = std::find(columns_.begin(), columns_.end(), column);
  CHER_THROW_UNLESS(at != columns_.end(), path_, " has no column '", column, "'");
  const size_t index = static_cast<size_t>(at - columns_.begin());
  Flush();
  std::ifstream in(path_);
  std::string line, kept, moved;
  std::getline(in, line);  // the header, checked when the table was opened
  kept = line + "\n";
  int64_t count = 0;
  while (std::getline(in, line)) {
    // a row cut short by a kill has no value there: it is superseded too
    const std::vector<std::string> fields = SplitCsvLine(line);
    int64_t value = 0;
    const bool parsed =
        fields.size() == columns_.size() &&
        std::from_chars(fields[index].data(), fields[index].data() + fields[index].size(), value)
                .ec == std::errc();
    if (parsed && value <= limit) {
      kept += line + "\n";
    } else {
      moved += line + "\n";
      ++count;
    }
  }
  if (count == 0) return 0;
  // A kill between this append and the rewrite below leaves the rows in both files, and the
  // next incarnation supersedes the same block again: it is appended only if it is not already
  // the side file's tail, so a row is never kept twice.
  const bool exists = fs::exists(superseded_path);
  const std::string side = exists ? ReadWholeFile(superseded_path) : std::string();
  const bool already = side.size() >= moved.size() &&
                       side.compare(side.size() - moved.size(), moved.size(), moved) == 0;
  if (!already) {
    std::ofstream out(superseded_path, std::ios::app);
    if (!exists) out << CsvLine(columns_) << "\n";
    out << moved;
    out.flush();
    CHER_THROW_UNLESS(out.good(), "cannot write ", superseded_path, ": ", std::strerror(errno));
  }
  std::fclose(file_);
  file_ = nullptr;
  WriteFileAtomically(path_, kept);
  file_ = std::fopen(path_.c_str(), "a");
  CHER_THROW_UNLESS(file_ != nullptr, "cannot open ", path_, ": ", std::strerror(errno));
  return count;
}

std::string Cell(double value) {
  if (!std::isfinite(value)) return std::isnan(value) ? "nan" : (value > 0 ? "inf" : "-inf");
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.8g", value);
  return buffer;
}

std::string Cell(int64_t value) { return std::to_string(value); }

}  // namespace cher
