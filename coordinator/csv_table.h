#pragma once
/// @file
/// Reading the CSV files a run writes (progress.csv, eval.csv, transport.csv) while the learner
/// may still be appending to them: a torn last line is dropped, not an error.

#include <optional>
#include <string>
#include <vector>

namespace cher::coordinator {

/// A CSV file as header and rows of fields; numbers are parsed on request.
class CsvTable {
 public:
  /// Reads `path`; an absent or empty file gives an empty table. Rows whose field count differs
  /// from the header's (a line being written) are skipped.
  static CsvTable Read(const std::string& path);

  /// Parses CSV text (first line is the header).
  static CsvTable Parse(const std::string& text);

  /// Column names, in order.
  const std::vector<std::string>& header() const { return header_; }
  /// Data rows (each as long as the header).
  const std::vector<std::vector<std::string>>& rows() const { return rows_; }
  /// Whether there are no data rows.
  bool empty() const { return rows_.empty(); }

  /// The index of column `name`, if present.
  std::optional<size_t> Find(const std::string& name) const;

  /// Column `name` as numbers; NaN where a field is empty or not a number, and all NaN when the
  /// column is absent.
  std::vector<double> Numbers(const std::string& name) const;

  /// The number in column `name` of the last row, if there is one and it parses.
  std::optional<double> Last(const std::string& name) const;

 private:
  std::vector<std::string> header_;
  std::vector<std::vector<std::string>> rows_;
};

/// Parses a CSV number; nullopt for empty or malformed text ("nan" parses to NaN).
std::optional<double> ParseNumber(const std::string& text);

}  // namespace cher::coordinator
