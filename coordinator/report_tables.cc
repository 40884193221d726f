#include "coordinator/report_tables.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <map>
#include <optional>
#include <sstream>
#include <tuple>

#include "common/util/check.h"
#include "common/util/csv.h"
#include "coordinator/display.h"
#include "coordinator/statistics.h"

namespace cher::coordinator {
namespace fs = std::filesystem;
namespace {

using Field = std::function<std::optional<double>(const RunSnapshot&)>;

using Measures = std::vector<std::tuple<std::string, std::string, Field>>;

const char kOwnEpisodes[] = "each run's own, at its final step (eval.csv)";

// whether every run has a final evaluation on the same common episodes (final_eval.csv)
bool CommonFinalEval(const std::vector<const RunSnapshot*>& runs) {
  if (runs.empty() || !runs.front()->final_eval) return false;
  const FinalEvalSummary& first = *runs.front()->final_eval;
  for (const RunSnapshot* r : runs) {
    if (!r->final_eval || r->final_eval->episode_set != first.episode_set ||
        r->final_eval->episodes_per_target != first.episodes_per_target) {
      return false;
    }
  }
  return true;
}

// which final episodes a measure is of: "common-v1, 100 per target (final_eval.csv)", or
// "common-v1, 20 episodes (…)" on a task with no targets (the traffic tasks)
std::string FinalEpisodesLabel(const RunSnapshot& run, const std::string& file) {
  const FinalEvalSummary& eval = *run.final_eval;
  return eval.episode_set + ", " + std::to_string(eval.episodes_per_target) +
         (eval.has_targets ? " per target (" : " episodes (") + file + ")";
}

// the final-evaluation measures of final_eval.csv, the common episodes (CommonFinalEval)
Measures CommonFinalMeasures(const RunSnapshot& first) {
  const std::string episodes = FinalEpisodesLabel(first, "final_eval.csv");
  Measures measures;
  if (first.has_success) {
    measures.emplace_back("final success", episodes,
                          [](const RunSnapshot& r) { return r.final_eval->success; });
  }
  measures.emplace_back("final return", episodes, [](const RunSnapshot& r) {
    return std::optional<double>(r.final_eval->ret);
  });
  for (size_t k = 0; k < first.final_eval->extras.size(); ++k) {
    measures.emplace_back("final " + first.final_eval->extras[k].first, episodes,
                          [k](const RunSnapshot& r) {
                            return std::optional<double>(r.final_eval->extras[k].second);
                          });
  }
  return measures;
}

// the measures of each run's own final evaluation, eval.csv's row at its final step
Measures OwnFinalMeasures(const RunSnapshot& first) {
  auto own = [](std::optional<double> RunSnapshot::*field) {
    return [field](const RunSnapshot& r) {
      return r.has_final_eval ? r.*field : std::optional<double>();
    };
  };
  Measures measures;
  if (first.has_success) {
    measures.emplace_back("eval success", kOwnEpisodes, own(&RunSnapshot::eval_success));
  }
  measures.emplace_back("eval return", kOwnEpisodes, own(&RunSnapshot::eval_return));
  for (size_t k = 0; k < first.eval_extras.size(); ++k) {
    measures.emplace_back(
        "eval " + first.eval_extras[k].first, kOwnEpisodes, [k](const RunSnapshot& r) {
          return r.has_final_eval && k < r.eval_extras.size() ? r.eval_extras[k].second
                                                              : std::optional<double>();
        });
  }
  return measures;
}

void SortBySeed(std::vector<const RunSnapshot*>* runs) {
  std::sort(runs->begin(), runs->end(),
            [](const RunSnapshot* a, const RunSnapshot* b) { return a->seed < b->seed; });
}

// one entry of a per-seed cell, "s0 0.8", after the entries before it
void AppendSeedValue(std::string* per_seed, uint64_t seed, const std::string& value) {
  per_seed->append(per_seed->empty() ? "" : ", ").append("s").append(std::to_string(seed));
  per_seed->append(" ").append(value);
}

// the runs of `config` that did not diverge, in seed order, and how many did
std::vector<const RunSnapshot*> KeptRuns(const ConfigurationRuns& config, int* diverged) {
  std::vector<const RunSnapshot*> kept;
  *diverged = 0;
  for (const RunSnapshot* r : config.runs) {
    if (r->diverged.empty()) {
      kept.push_back(r);
    } else {
      ++*diverged;
    }
  }
  SortBySeed(&kept);
  return kept;
}

// " (partial: 2 of 3 runs unfinished)" for a configuration some of whose kept runs go on
std::string Partial(const ConfigurationRuns& config) {
  int unfinished = 0, kept = 0;
  for (const RunSnapshot* r : config.runs) {
    if (!r->diverged.empty()) continue;
    ++kept;
    unfinished += !r->finished;
  }
  if (unfinished == 0) return "";
  return " (partial: " + std::to_string(unfinished) + " of " + std::to_string(kept) +
         " runs unfinished)";
}

// the "steps | wall" cells: the steps the kept runs reached (a range when they differ) and the
// mean wall time of those that finished
std::string StepsAndWall(const ConfigurationRuns& config) {
  double lo = 1e300, hi = 0, wall = 0;
  int finished = 0;
  for (const RunSnapshot* r : config.runs) {
    if (!r->diverged.empty()) continue;
    lo = std::min(lo, r->steps.value_or(0));
    hi = std::max(hi, r->steps.value_or(0));
    if (r->finished && r->wall_s) {
      wall += *r->wall_s;
      ++finished;
    }
  }
  if (lo > hi) return "- | -";
  const std::string steps = lo == hi ? Decimal(hi, 0) : Decimal(lo, 0) + "–" + Decimal(hi, 0);
  return steps + " | " + (finished ? FormatDuration(wall / finished) : "-");
}

}  // namespace

std::vector<MeasureOverSeeds> MeasuresOf(const ConfigurationRuns& config, bool with_own) {
  int diverged = 0;
  const std::vector<const RunSnapshot*> kept = KeptRuns(config, &diverged);
  Measures measures = {{"return_mean100", "the last 100 training episodes",
                        [](const RunSnapshot& r) { return r.return_mean100; }}};
  if (!kept.empty()) {
    const bool common = CommonFinalEval(kept);
    if (common) {
      const Measures finals = CommonFinalMeasures(*kept.front());
      measures.insert(measures.end(), finals.begin(), finals.end());
    }
    if (!common || with_own) {
      const Measures own = OwnFinalMeasures(*kept.front());
      measures.insert(measures.end(), own.begin(), own.end());
    }
  }
  std::vector<MeasureOverSeeds> out;
  for (const auto& [name, episodes, field] : measures) {
    MeasureOverSeeds m;
    m.measure = name;
    m.episodes = episodes;
    m.diverged = diverged;
    for (const RunSnapshot* r : kept) {
      if (const std::optional<double> v = field(*r); v && std::isfinite(*v)) {
        m.seeds.push_back(r->seed);
        m.values.push_back(*v);
      }
    }
    if (!m.values.empty()) out.push_back(std::move(m));
  }
  return out;
}

void WriteFinalTables(const std::map<std::string, std::vector<ConfigurationRuns>>& by_env,
                      const fs::path& report_dir, std::ostream& md) {
  std::ofstream final_csv(report_dir / "final.csv");
  final_csv << CsvLine({"env", "configuration", "measure", "episodes", "n", "seeds", "values",
                        "mean", "iqm", "low", "high", "interval", "diverged"})
            << "\n";
  std::ofstream pairs_csv(report_dir / "comparisons.csv");
  pairs_csv << CsvLine({"env", "measure", "a", "b", "n_a", "n_b", "mean_a", "mean_b", "difference",
                        "welch_p", "permutation_p", "permutation_p_greater", "permutation_method",
                        "p_improvement", "p_improvement_low", "p_improvement_high"})
            << "\n";
  md << "\n## Final performance over seeds\n\n"
        "Per configuration: every seed's value (in seed order), their mean, interquartile mean "
        "(IQM) and an interval named by its method: the range below 5 seeds, which covers the "
        "median only with the probability stated (75 % at 3 seeds), and the 95 % t-interval of "
        "the mean from 5. `return_mean100` is the mean return of the last 100 training episodes "
        "(the paper's measure); the final evaluation is the common episode set of "
        "`cher-coordinator evaluate` where every run of the configuration has one, else each "
        "run's own final evaluation. Diverged runs are listed below and left out, with their "
        "count in the table.\n\n"
        "| configuration | measure | episodes | n | per seed | mean | IQM | interval | method | "
        "diverged, left out | steps | wall (finished runs) |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  std::ostringstream comparisons;
  std::vector<std::string> diverged;
  for (const auto& [env, configs] : by_env) {
    // where some configurations of the task were evaluated on the common episodes and others
    // only on their own, every one also shows its own, so that the pair has episodes to compare
    int with_common = 0, without = 0;
    for (const ConfigurationRuns& config : configs) {
      int diverged = 0;
      const std::vector<const RunSnapshot*> kept = KeptRuns(config, &diverged);
      if (kept.empty()) continue;  // every run diverged: nothing of it is compared
      ++(CommonFinalEval(kept) ? with_common : without);
    }
    const bool with_own = with_common > 0 && without > 0;
    std::vector<std::vector<MeasureOverSeeds>> measures;
    for (const ConfigurationRuns& config : configs) {
      for (const RunSnapshot* r : config.runs) {
        if (!r->diverged.empty()) {
          diverged.push_back(r->run_id + " (" + config.label + "): " + r->diverged);
        }
      }
      measures.push_back(MeasuresOf(config, with_own));
      const std::string shown = config.label + Partial(config);
      const std::string steps_and_wall = StepsAndWall(config);
      for (const MeasureOverSeeds& m : measures.back()) {
        const SeedInterval s = SummarizeSeedInterval(m.values);
        std::string per_seed, seeds, values;
        for (size_t i = 0; i < m.values.size(); ++i) {
          if (i > 0) {
            seeds.append(";");
            values.append(";");
          }
          AppendSeedValue(&per_seed, m.seeds[i], Decimal(m.values[i]));
          seeds.append(std::to_string(m.seeds[i]));
          values.append(Cell(m.values[i]));
        }
        std::string interval = "-";
        if (s.has_interval)
          interval.assign("[")
              .append(Decimal(s.low))
              .append(", ")
              .append(Decimal(s.high))
              .append("]");
        md << "| " << shown << " | " << m.measure << " | " << m.episodes << " | " << s.n << " | "
           << per_seed << " | " << Decimal(s.mean) << " | " << Decimal(s.iqm) << " | " << interval
           << " | " << s.method << " | " << m.diverged << " | " << steps_and_wall << " |\n";
        final_csv << CsvLine({env, config.label, m.measure, m.episodes, std::to_string(s.n), seeds,
                              values, Cell(s.mean), Cell(s.iqm), s.has_interval ? Cell(s.low) : "",
                              s.has_interval ? Cell(s.high) : "", s.method,
                              std::to_string(m.diverged)})
                  << "\n";
      }
    }
    // every pair of configurations of this task, on each measure both have from the same episodes
    for (size_t a = 0; a < configs.size(); ++a) {
      for (size_t b = a + 1; b < configs.size(); ++b) {
        for (const MeasureOverSeeds& x : measures[a]) {
          for (const MeasureOverSeeds& y : measures[b]) {
            if (x.measure != y.measure || x.episodes != y.episodes) continue;
            const PairComparison c = ComparePair(x.values, y.values);
            comparisons << "| " << configs[a].label << " | " << configs[b].label << " | "
                        << x.measure << " | " << c.n_a << " / " << c.n_b << " | "
                        << Decimal(c.mean_difference) << " | "
                        << (c.has_welch ? PValue(c.welch_p) : std::string("-")) << " | "
                        << PValue(c.permutation_p) << " (" << c.permutation_method << ") | "
                        << Decimal(c.probability_of_improvement, 2) << " ["
                        << Decimal(c.probability_of_improvement_low, 2) << ", "
                        << Decimal(c.probability_of_improvement_high, 2) << "] |\n";
            pairs_csv << CsvLine({env, x.measure, configs[a].label, configs[b].label,
                                  std::to_string(c.n_a), std::to_string(c.n_b), Cell(c.mean_a),
                                  Cell(c.mean_b), Cell(c.mean_difference),
                                  c.has_welch ? Cell(c.welch_p) : "", Cell(c.permutation_p),
                                  Cell(c.permutation_p_greater), c.permutation_method,
                                  Cell(c.probability_of_improvement),
                                  Cell(c.probability_of_improvement_low),
                                  Cell(c.probability_of_improvement_high)})
                      << "\n";
          }
        }
      }
    }
  }
  if (!diverged.empty()) {
    md << "\nDiverged, left out of the table and the comparisons:\n\n";
    for (const std::string& line : diverged) md << "* " << line << "\n";
  }
  if (!comparisons.str().empty()) {
    md << "\n## Comparisons\n\n"
          "Every pair of configurations of a task on each measure both report from the same "
          "episodes: the difference of the means (first − second), Welch's two-sided p, the "
          "two-sided permutation p of the difference of means (every split of the pooled seeds "
          "up to 10 per side), and the probability of improvement P(first > second) of "
          "Agarwal et al. (2021) with its 95 % percentile bootstrap interval. With 3 seeds a "
          "side the smallest two-sided permutation p is 0.1: \"ahead on every seed\" is not "
          "\"separated\".\n\n"
          "| first | second | measure | n | difference | Welch p | permutation p | P(first > "
          "second) |\n|---|---|---|---|---|---|---|---|\n"
       << comparisons.str();
  }
  CHER_THROW_UNLESS(final_csv.good() && pairs_csv.good(), "cannot write the report's tables in ",
                    report_dir.string());
}

void WriteBestPerTarget(const std::map<std::string, std::vector<ConfigurationRuns>>& by_env,
                        std::ostream& md) {
  std::ostringstream rows;
  for (const auto& [env, configs] : by_env) {
    for (const ConfigurationRuns& config : configs) {
      int diverged = 0;
      const std::vector<const RunSnapshot*> kept = KeptRuns(config, &diverged);
      if (kept.empty() || !kept.front()->has_success || kept.front()->eval_targets.empty()) {
        continue;
      }
      const std::vector<std::vector<double>>& targets = kept.front()->eval_targets;
      std::vector<CsvTable> evals;  // each run's eval.csv, read once for all its targets
      for (const RunSnapshot* r : kept) {
        evals.push_back(CsvTable::Read((fs::path(r->dir) / "eval.csv").string()));
      }
      for (size_t t = 0; t < targets.size(); ++t) {
        // one target's success is the run's success rate
        const std::string column =
            targets.size() > 1 ? "success_t" + std::to_string(t) : std::string("success_rate");
        std::string per_seed;
        double sum = 0;
        int n = 0;
        for (size_t k = 0; k < kept.size(); ++k) {
          const RunSnapshot* r = kept[k];
          const CsvTable& eval = evals[k];
          if (eval.empty() || !eval.Find(column)) continue;
          const std::vector<double> success = eval.Numbers(column), steps = eval.Numbers("steps");
          size_t best = 0;
          for (size_t i = 1; i < success.size(); ++i) {
            if (success[i] > success[best]) best = i;  // the first step it was reached
          }
          AppendSeedValue(&per_seed, r->seed, Decimal(success[best]));
          if (success[best] > 0) per_seed.append(" (").append(Decimal(steps[best], 0)).append(")");
          sum += success[best];
          ++n;
        }
        if (n == 0) continue;
        rows << "| " << config.label << Partial(config) << " | (" << Decimal(targets[t][0], 0)
             << ", " << Decimal(targets[t][1], 0) << ") | " << n << " | " << per_seed << " | "
             << Decimal(sum / n) << " |\n";
      }
    }
  }
  if (rows.str().empty()) return;
  md << "\n## Best evaluation per target over training\n\n"
        "The highest success each run's evaluations reached at each target, and the first step "
        "it did (in parentheses; none where it stayed 0): HIRO's protocol, which reports its best "
        "policy. It is optimistic, the best of many evaluations of a few episodes each; the final "
        "evaluations "
        "above are the figures to compare. Diverged runs are left out.\n\n"
        "| configuration | target | n | per seed: best (step) | mean of the bests |\n"
        "|---|---|---|---|---|\n"
     << rows.str();
}

void WriteLearnerCost(const std::map<std::string, std::vector<ConfigurationRuns>>& by_env,
                      std::ostream& md) {
  std::ostringstream rows;
  for (const auto& [env, configs] : by_env) {
    for (const ConfigurationRuns& config : configs) {
      // a step's CPU time depends on how many threads shared its updates, so runs of one
      // configuration with different counts are never averaged together
      std::map<int, std::vector<const RunSnapshot*>> by_threads;
      for (const RunSnapshot* r : config.runs) {
        if (r->finished && r->learner_cpu_s && r->steps && *r->steps > 0) {
          by_threads[r->learner_threads].push_back(r);
        }
      }
      for (auto& [threads, runs] : by_threads) {
        SortBySeed(&runs);
        std::string per_seed;
        double cpu = 0, wall = 0;
        int walls = 0;
        for (const RunSnapshot* r : runs) {
          const double per_k = 1000 * *r->learner_cpu_s / *r->steps;
          AppendSeedValue(&per_seed, r->seed, Decimal(per_k));
          cpu += per_k;
          if (r->wall_s) {
            wall += 1000 * *r->wall_s / *r->steps;
            ++walls;
          }
        }
        rows << "| " << config.label << " | " << (threads == 0 ? "auto" : std::to_string(threads))
             << " | " << runs.size() << " | " << per_seed << " | "
             << Decimal(cpu / static_cast<double>(runs.size())) << " | "
             << (walls ? Decimal(wall / walls) : std::string("-")) << " |\n";
      }
    }
  }
  if (rows.str().empty()) return;
  md << "\n## What a step cost the learner\n\n"
        "Each finished run's learner CPU seconds (user and system, every thread, over its "
        "segments: progress.csv's `learner_cpu_s`) per 1 000 environment steps, and the mean wall "
        "seconds per 1 000 steps beside it. The CPU time is what the configuration's updates "
        "cost whatever shared the machine; the wall time also counts the other runs and work "
        "beside it. Runs are grouped by their learner threads (config.toml's `learner.threads`): "
        "threads spin and synchronise, so a step's CPU time compares only between rows of one "
        "count. Diverged runs are in: a step's cost does not depend on what it learned.\n\n"
        "| configuration | learner threads | n | per seed: learner CPU s per 1 000 steps | mean | "
        "wall s per 1 000 steps, mean |\n"
        "|---|---|---|---|---|---|\n"
     << rows.str();
}

void WriteAllHumanTables(const std::map<std::string, std::vector<ConfigurationRuns>>& by_env,
                         const std::vector<std::string>& dirs, std::ostream& md) {
  std::ostringstream rows;
  for (const auto& [env, configs] : by_env) {
    const RunSnapshot* evaluated = nullptr;
    for (const ConfigurationRuns& config : configs) {
      for (const RunSnapshot* r : config.runs) {
        if (!evaluated && r->final_eval) evaluated = r;
      }
    }
    if (!evaluated) continue;
    const FinalEvalSummary& runs_eval = *evaluated->final_eval;
    const std::string name = "all-human-" + env + "-" + runs_eval.episode_set + ".csv";
    for (const std::string& dir : dirs) {
      const fs::path path = fs::path(dir) / name;
      if (!fs::is_regular_file(path)) continue;
      const CsvTable table = CsvTable::Read(path.string());
      CHER_THROW_UNLESS(!table.empty() && table.Find("episode_set") && table.Find("target"),
                        path.string(), " holds no episodes");
      const size_t set = *table.Find("episode_set");
      std::map<double, int> per_target;
      for (double target : table.Numbers("target")) ++per_target[target];
      for (const auto& row : table.rows()) {
        CHER_THROW_UNLESS(row[set] == runs_eval.episode_set, path.string(), " holds episodes of ",
                          row[set], ", the runs' final evaluation ", runs_eval.episode_set);
      }
      for (const auto& [target, count] : per_target) {
        CHER_THROW_UNLESS(count == runs_eval.episodes_per_target, path.string(), ": ", count,
                          " episode(s) of target ", target,
                          " where the runs' final evaluation has ", runs_eval.episodes_per_target);
      }
      const std::string episodes = FinalEpisodesLabel(*evaluated, name);
      std::vector<std::string> measures = {"return"};
      for (const auto& [extra, value] : runs_eval.extras) measures.push_back(extra);
      for (const std::string& measure : measures) {
        CHER_THROW_UNLESS(table.Find(measure), path.string(), " has no column '", measure, "'");
        const std::vector<double> values = table.Numbers(measure);
        double sum = 0;
        for (double v : values) sum += v;
        rows << "| " << env << " | final " << measure << " | " << episodes << " | " << values.size()
             << " | " << Decimal(sum / static_cast<double>(values.size())) << " |\n";
      }
    }
  }
  if (rows.str().empty()) return;
  md << "\n## All-human driving on the same episodes\n\n"
        "The final evaluation's episodes with every vehicle driven by the simulator's own model "
        "and none by a policy (`cher-actor --final-eval RUN --as-human`): the mean over its "
        "episodes of each final measure, to set beside the configurations' above.\n\n"
        "| task | measure | episodes | episodes played | mean |\n|---|---|---|---|---|\n"
     << rows.str();
}

}  // namespace cher::coordinator
