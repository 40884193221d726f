#pragma once
/// @file
/// The CSV files of a run directory (progress.csv, eval.csv, episodes.csv, transport.csv, a
/// sweep's results.csv): read while a learner may still be appending to them, and appended row
/// by row by the learner. One format, written and read here only.

#include <cstdint>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

namespace cher {

/// A CSV file as header and rows of fields; numbers are parsed on request. A torn last line
/// (one being written) is dropped, not an error.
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

/// An append-only CSV file with a fixed header; resuming a run appends to the existing file.
class CsvAppender {
 public:
  /// Opens (or creates, writing `columns` as the header) the file at `path`.
  /// @throws cher::Error when the file cannot be opened, or an existing header differs.
  CsvAppender(const std::string& path, std::vector<std::string> columns);
  ~CsvAppender();
  CsvAppender(const CsvAppender&) = delete;
  CsvAppender& operator=(const CsvAppender&) = delete;

  /// Moves every row whose `column` exceeds `limit` out of the file (rewritten atomically) and
  /// appends them to `superseded_path` (same header), so the file holds only what a run resumed
  /// from a checkpoint at `limit` continues. @returns the rows moved.
  /// @throws cher::Error when a file cannot be read or written, or `column` is not a column.
  int64_t Supersede(const std::string& column, int64_t limit, const std::string& superseded_path);

  /// Appends one row; @pre values.size() == columns. Numbers are written plainly.
  void Row(const std::vector<std::string>& values);
  void Flush();
  const std::vector<std::string>& columns() const { return columns_; }

 private:
  std::string path_;
  std::vector<std::string> columns_;
  std::FILE* file_ = nullptr;
};

/// One CSV line of `cells` (no newline): a cell holding a comma, a quote or a line break is
/// double-quoted, its quotes doubled, so SplitCsvLine gives the cells back.
std::string CsvLine(const std::vector<std::string>& cells);

/// Splits one CSV line at commas; fields may be double-quoted (quotes doubled inside).
std::vector<std::string> SplitCsvLine(const std::string& line);

/// Parses a CSV number; nullopt for empty or malformed text ("nan" parses to NaN).
std::optional<double> ParseNumber(const std::string& text);

/// A number as CSV text: integers plainly, others with up to 8 significant digits.
std::string Cell(double value);
std::string Cell(int64_t value);
inline std::string Cell(int value) { return Cell(static_cast<int64_t>(value)); }

}  // namespace cher
