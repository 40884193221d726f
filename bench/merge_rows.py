#!/usr/bin/python3
"""Merges cher-bench's CSV with torch_reference.py's CSV into benchmark,ours,reference,ratio,unit.

With --machine, --date and --commit, the CSV gains those three columns after unit, the same on
every row: a saved CSV then says where and from what it was measured, and bench/perf_table.py
draws docs/PERFORMANCE.md's table from such files.

A row whose reference cher-bench measured itself keeps it; an empty one takes PyTorch's figure of
the same name. ratio = ours/reference for per_s, reference/ours for times and costs (DESIGN.md §4).
Given several rounds (files alternating ours, reference, ours, reference, ...), each figure is the
median over the rounds, and the ratio that of the medians.
"""
import argparse
import csv
import statistics
import sys


def decimal(value):
    """A plain decimal with about six significant digits, as cher-bench prints them."""
    magnitude = abs(value)
    decimals = 6
    limit = 1.0
    while decimals > 0 and magnitude >= limit:
        decimals -= 1
        limit *= 10
    return f"{value:.{decimals}f}"


def ratio(ours, reference, unit):
    if reference is None:
        return None
    if unit == "per_s":
        return ours / reference if reference else None
    return reference / ours if ours else None


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("files", nargs="+",
                        help="cher-bench --csv output, then torch_reference.py output; repeated "
                        "once per round")
    parser.add_argument("--csv", action="store_true", help="CSV instead of an aligned table")
    parser.add_argument("--machine", help="with --csv: the machine column's value")
    parser.add_argument("--date", help="with --csv: the date column's value, YYYY-MM-DDTHH:MMZ")
    parser.add_argument("--commit", help="with --csv: the commit column's value")
    args = parser.parse_args()
    if len(args.files) % 2:
        sys.exit("merge_rows.py: expects pairs of files (ours, reference)")
    names, units, ours, refs = [], {}, {}, {}
    for round_index in range(0, len(args.files), 2):
        with open(args.files[round_index + 1]) as f:
            torch_rows = {r["benchmark"]: r for r in csv.DictReader(f)}
        with open(args.files[round_index]) as f:
            for r in csv.DictReader(f):
                name = r["benchmark"]
                if name not in units:
                    names.append(name)
                    units[name] = r["unit"]
                ours.setdefault(name, []).append(float(r["ours"]))
                if r["reference"]:
                    refs.setdefault(name, []).append(float(r["reference"]))
                elif name in torch_rows:
                    peer = torch_rows[name]
                    if peer["unit"] != r["unit"]:
                        sys.exit(f"bench/run: {name} is in {r['unit']} but the reference "
                                 f"in {peer['unit']}")
                    refs.setdefault(name, []).append(float(peer["reference"]))
    rows = []
    for name in names:
        o = statistics.median(ours[name])
        ref = statistics.median(refs[name]) if name in refs else None
        rows.append((name, o, ref, ratio(o, ref, units[name]), units[name]))
    cells = [(name, decimal(ours), "" if ref is None else decimal(ref),
              "" if rat is None else decimal(rat), unit) for name, ours, ref, rat, unit in rows]
    if args.csv:
        header = ["benchmark", "ours", "reference", "ratio", "unit"]
        provenance = [args.machine, args.date, args.commit]
        if any(v is not None for v in provenance):
            if not all(provenance):
                sys.exit("merge_rows.py: --machine, --date and --commit go together")
            header += ["machine", "date", "commit"]
            cells = [row + tuple(provenance) for row in cells]
        writer = csv.writer(sys.stdout, lineterminator="\n")
        writer.writerow(header)
        writer.writerows(cells)
        return
    header = ("benchmark", "ours", "reference", "ratio", "unit")
    table = [header] + [tuple(c or "-" for c in row) for row in cells]
    widths = [max(len(row[i]) for row in table) for i in range(5)]
    for row in table:
        print(f"{row[0]:<{widths[0]}}  {row[1]:>{widths[1]}}  {row[2]:>{widths[2]}}  "
              f"{row[3]:>{widths[3]}}  {row[4]}")


if __name__ == "__main__":
    main()
