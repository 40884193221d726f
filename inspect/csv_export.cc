#include "inspect/csv_export.h"

#include <bit>
#include <cstdio>
#include <map>
#include <set>
#include <vector>

#include "common/transport/event_log.h"
#include "common/transport/wire_types.h"
#include "common/util/check.h"

namespace cher::inspect {
namespace t = cher::transport;

namespace {

// the array fields of every cher type (lcmtypes/*.lcm); every other field is a scalar
const std::set<std::string> kArrayFields = {"obs",
                                            "next_obs",
                                            "context",
                                            "next_context",
                                            "goal",
                                            "action",
                                            "reward",
                                            "episode_step",
                                            "episode_index",
                                            "period_start",
                                            "subgoal_tested",
                                            "done",
                                            "truncated",
                                            "info_names",
                                            "info",
                                            "actor_ids",
                                            "actor_incarnations",
                                            "actor_ingested_steps",
                                            "credit_steps",
                                            "seqs",
                                            "names",
                                            "values",
                                            "net_names",
                                            "net_params",
                                            "payload"};

uint64_t BigEndian(const uint8_t* p, size_t bytes) {
  uint64_t value = 0;
  for (size_t i = 0; i < bytes; ++i) value = (value << 8) | p[i];
  return value;
}

std::string Number(t::WireKind kind, const uint8_t* p) {
  char text[40];
  switch (kind) {
    case t::WireKind::kInt8:
      return std::to_string(static_cast<int8_t>(p[0]));
    case t::WireKind::kByte:
      return std::to_string(p[0]);
    case t::WireKind::kInt64:
      return std::to_string(static_cast<int64_t>(BigEndian(p, 8)));
    case t::WireKind::kFloat32:
      std::snprintf(text, sizeof text, "%.9g",
                    std::bit_cast<float>(static_cast<uint32_t>(BigEndian(p, 4))));
      return text;
    case t::WireKind::kFloat64:
      std::snprintf(text, sizeof text, "%.17g", std::bit_cast<double>(BigEndian(p, 8)));
      return text;
    default:  // int32, counts, dimensions
      return std::to_string(static_cast<int32_t>(BigEndian(p, 4)));
  }
}

std::string Quoted(const std::string& text) {
  if (text.find_first_of(",\"\n") == std::string::npos) return text;
  std::string out = "\"";
  for (char c : text) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

using Row = std::vector<std::pair<std::string, std::string>>;

Row RowOf(const std::vector<t::WireField>& fields, std::span<const uint8_t> bytes, bool expand) {
  Row row;
  std::map<std::string, size_t> string_arrays;  // base name -> position in row
  for (const t::WireField& f : fields) {
    if (f.kind == t::WireKind::kFingerprint || f.kind == t::WireKind::kStringLength) continue;
    const uint8_t* p = bytes.data() + f.offset;
    if (f.kind == t::WireKind::kStringBytes) {
      const std::string text(reinterpret_cast<const char*>(p), f.size - 1);
      const size_t bracket = f.name.find('[');
      if (bracket == std::string::npos || expand) {
        row.emplace_back(f.name, Quoted(text));
        continue;
      }
      // one element of a string array: counted under its base name
      const std::string base = f.name.substr(0, bracket);
      auto [it, fresh] = string_arrays.try_emplace(base, row.size());
      if (fresh) row.emplace_back(base, "0");
      row[it->second].second = std::to_string(std::stoll(row[it->second].second) + 1);
      continue;
    }
    const size_t count = f.element_size ? f.size / f.element_size : 0;
    if (!kArrayFields.count(f.name)) {
      row.emplace_back(f.name, Number(f.kind, p));
    } else if (!expand) {
      row.emplace_back(f.name, std::to_string(count));
    } else {
      for (size_t i = 0; i < count; ++i) {
        row.emplace_back(f.name + "[" + std::to_string(i) + "]",
                         Number(f.kind, p + i * f.element_size));
      }
    }
  }
  return row;
}

// adds the row's new columns to `header`, each after the row's previous column
void MergeColumns(const Row& row, std::vector<std::string>* header) {
  size_t position = 0;
  for (const auto& [name, value] : row) {
    size_t found = 0;
    while (found < header->size() && (*header)[found] != name) ++found;
    if (found == header->size()) {
      header->insert(header->begin() + static_cast<std::ptrdiff_t>(position), name);
      found = position;
    }
    position = found + 1;
  }
}

}  // namespace

ExportCounts ExportChannelCsv(const std::string& path, const std::string& channel, bool expand,
                              std::ostream& out) {
  transport::LogReader reader(path);
  const transport::WireType* type = transport::TypeByChannel(channel);
  ExportCounts counts;
  std::vector<std::pair<int64_t, Row>> rows;
  std::vector<std::string> header;
  while (const auto event = reader.Next()) {
    if (event->channel != channel) continue;
    if (type == nullptr) type = transport::TypeByFingerprint(event->data);
    CHER_THROW_UNLESS(type != nullptr, "channel ", channel,
                      " carries no cher type (its first message's fingerprint is unknown)");
    const auto [fields, error] = type->describe(event->data);
    if (error) {
      ++counts.skipped;
      continue;
    }
    Row row = RowOf(fields, event->data, expand);
    // the array columns of a message whose arrays are empty are absent: count them as 0
    MergeColumns(row, &header);
    rows.emplace_back(event->timestamp, std::move(row));
  }
  out << "log_utime";
  for (const auto& name : header) out << ',' << name;
  out << '\n';
  for (const auto& [utime, row] : rows) {
    std::map<std::string, const std::string*> cells;
    for (const auto& [name, value] : row) cells[name] = &value;
    out << utime;
    for (const auto& name : header) {
      const auto it = cells.find(name);
      out << ',';
      if (it != cells.end()) {
        out << *it->second;
      } else if (!expand && kArrayFields.count(name)) {
        out << '0';
      }
    }
    out << '\n';
    ++counts.rows;
  }
  counts.damage = reader.damage();
  return counts;
}

}  // namespace cher::inspect
