#include "coordinator/ledger.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <utility>
#include <vector>

#include <toml++/toml.h>

#include "common/util/check.h"
#include "coordinator/display.h"
#include "coordinator/report.h"
#include "coordinator/report_tables.h"
#include "coordinator/run_files.h"
#include "coordinator/statistics.h"

namespace cher::coordinator {
namespace fs = std::filesystem;
namespace {

// one side of a claim: a configuration of a committed sweep
struct Side {
  std::string sweep, configuration;
};

struct Claim {
  std::string quote, where, task, direction, measure, section;
  Side a, b;
};

std::string Text(const toml::table& t, const char* key, const std::string& claim,
                 bool required = true) {
  const auto value = t[key].value<std::string>();
  CHER_THROW_UNLESS(value || !required, "ledger claim '", claim, "' has no '", key, "'");
  return value.value_or("");
}

std::vector<Claim> ReadClaims(const std::string& file) {
  toml::table doc;
  try {
    doc = toml::parse_file(file);
  } catch (const toml::parse_error& e) {
    CHER_THROW_UNLESS(false, file, ": ", e.description());
  }
  const toml::array* claims = doc["claim"].as_array();
  CHER_THROW_UNLESS(claims != nullptr && !claims->empty(), file, " lists no [[claim]]");
  std::vector<Claim> out;
  for (const toml::node& node : *claims) {
    const toml::table* t = node.as_table();
    CHER_THROW_UNLESS(t != nullptr, file, ": a [[claim]] is not a table");
    Claim c;
    c.quote = Text(*t, "quote", "?");
    c.where = Text(*t, "where", c.quote);
    c.task = Text(*t, "task", c.quote);
    c.section = Text(*t, "section", c.quote);
    c.direction = Text(*t, "direction", c.quote, false);
    c.measure = Text(*t, "measure", c.quote, false);
    c.a = {Text(*t, "a_sweep", c.quote, false), Text(*t, "a", c.quote, false)};
    c.b = {Text(*t, "b_sweep", c.quote, false), Text(*t, "b", c.quote, false)};
    if (c.b.sweep.empty()) c.b.sweep = c.a.sweep;
    CHER_THROW_UNLESS(c.a.sweep.empty() || c.direction == "greater" || c.direction == "at least",
                      "ledger claim '", c.quote,
                      "': direction must be \"greater\" or \"at least\"");
    out.push_back(std::move(c));
  }
  return out;
}

// the side's measures that answer `measure`: return_mean100 as it is; the final evaluation's
// ("final X", the common episodes) where its runs have one, and their own ("eval X")
std::vector<MeasureOverSeeds> Candidates(const Side& side, const std::string& measure,
                                         const std::string& root, const std::string& claim,
                                         std::vector<RunSnapshot>* keep) {
  const fs::path dir = fs::path(root) / side.sweep;
  CHER_THROW_UNLESS(fs::is_directory(dir), "ledger claim '", claim, "': no sweep ", dir.string());
  keep->clear();
  for (const std::string& run : FindRunDirs(dir.string())) {
    RunSnapshot snapshot = ReadRunSnapshot(run);
    if (ConfigurationLabel(snapshot) == side.configuration) keep->push_back(std::move(snapshot));
  }
  CHER_THROW_UNLESS(!keep->empty(), "ledger claim '", claim, "': ", dir.string(),
                    " holds no run of '", side.configuration, "'");
  ConfigurationRuns config{side.configuration, {}};
  for (const RunSnapshot& r : *keep) config.runs.push_back(&r);
  std::vector<MeasureOverSeeds> out;
  for (MeasureOverSeeds& m : MeasuresOf(config, /*with_own=*/true)) {
    if (m.measure == measure || m.measure == "final " + measure || m.measure == "eval " + measure) {
      out.push_back(std::move(m));
    }
  }
  CHER_THROW_UNLESS(!out.empty(), "ledger claim '", claim, "': '", side.configuration, "' in ",
                    dir.string(), " has no measure '", measure, "'");
  return out;
}

// the first of a's candidates that b has from the same episodes (the common ones before each
// run's own)
std::pair<MeasureOverSeeds, MeasureOverSeeds> SameEpisodes(const std::vector<MeasureOverSeeds>& a,
                                                           const std::vector<MeasureOverSeeds>& b,
                                                           const std::string& claim) {
  for (const MeasureOverSeeds& x : a) {
    for (const MeasureOverSeeds& y : b) {
      if (x.measure == y.measure && x.episodes == y.episodes) return {x, y};
    }
  }
  CHER_THROW_UNLESS(false, "ledger claim '", claim, "': its two sides share no episodes for '",
                    a.front().measure, "'");
  return {};
}

}  // namespace

std::string Verdict(const std::string& direction, double difference, double permutation_p) {
  const bool separated = permutation_p <= 0.05;
  if (direction == "at least") {
    return difference < 0 && separated ? "contradicted" : "not contradicted";
  }
  if (difference > 0) return separated ? "supported" : "seen, not separated";
  return separated ? "contradicted" : "not seen";
}

std::string LedgerTable(const std::string& ledger_file, const std::string& root) {
  std::ostringstream md;
  md << "| claim | paper | task | measure (episodes) | n | difference | Welch p | permutation p | "
        "P(first > second) | verdict | figures |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const Claim& c : ReadClaims(ledger_file)) {
    md << "| " << c.quote << " | " << c.where << " | " << c.task << " | ";
    if (c.a.sweep.empty()) {
      md << "- | - | - | - | - | - | not yet run | " << c.section << " |\n";
      continue;
    }
    std::vector<RunSnapshot> a_runs, b_runs;
    const std::vector<MeasureOverSeeds> a_measures =
        Candidates(c.a, c.measure, root, c.quote, &a_runs);  // a's errors before b's
    const auto [a, b] =
        SameEpisodes(a_measures, Candidates(c.b, c.measure, root, c.quote, &b_runs), c.quote);
    const PairComparison p = ComparePair(a.values, b.values);
    const std::string left_out =
        a.diverged + b.diverged > 0
            ? ", " + std::to_string(a.diverged + b.diverged) + " diverged left out"
            : "";
    md << a.measure << " (" << a.episodes << ") | " << c.a.configuration << " " << p.n_a << " / "
       << c.b.configuration << " " << p.n_b << left_out << " | " << Decimal(p.mean_difference, 3)
       << " | " << (p.has_welch ? PValue(p.welch_p) : "-") << " | " << PValue(p.permutation_p)
       << " | " << Decimal(p.probability_of_improvement, 2) << " ["
       << Decimal(p.probability_of_improvement_low, 2) << ", "
       << Decimal(p.probability_of_improvement_high, 2) << "] | "
       << Verdict(c.direction, p.mean_difference, p.permutation_p) << " | " << c.section << " |\n";
  }
  return md.str();
}

}  // namespace cher::coordinator
