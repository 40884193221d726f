#pragma once
/// @file
/// `cher-coordinator ledger FILE`: docs/RESULTS.md's claim ledger, drawn from the committed
/// results. FILE (results/ledger.toml) lists the paper's claims, each with its quote, where the
/// paper makes it, and the two configurations of committed sweeps it compares on one measure;
/// the table's figures (n per side, the difference, Welch's and the permutation p, P(X > Y))
/// and each verdict are computed from the runs as the report computes them (report_tables.h),
/// so the ledger cannot drift from results/: a test redraws it and compares.

#include <string>

namespace cher::coordinator {

/// The verdicts, for a claim that A exceeds B ("greater") or is at least B ("at least"):
/// supported (the claimed direction, permutation p ≤ 0.05); seen, not separated (that
/// direction, p > 0.05: at 3 seeds a side p is never below 0.1); contradicted (the other
/// direction, p ≤ 0.05); not seen (the other direction, p > 0.05); for "at least", not
/// contradicted unless B exceeds A with p ≤ 0.05; not yet run (no sweep named).
std::string Verdict(const std::string& direction, double difference, double permutation_p);

/// The ledger's Markdown table for `ledger_file`, its sweeps read under `root`.
/// @throws cher::Error for a malformed ledger, a sweep that is not there, a configuration or
/// measure it does not hold (naming the claim).
std::string LedgerTable(const std::string& ledger_file, const std::string& root);

}  // namespace cher::coordinator
