#!/usr/bin/python3
"""Draws docs/PERFORMANCE.md's table of current figures from CSVs that `bench/run ... --csv` saved.

Each CSV is one `bench/run BUILD SUITE --csv` output (benchmark,ours,reference,ratio,unit,machine,
date,commit). Every row's latest figure wins (by its date; a tie goes to the later file, and the
files in bench/results/ are read in name order), and keeps its own machine, date and commit. The
markdown table replaces what lies between the document's `<!-- perf table begin -->` and
`<!-- perf table end -->` lines; nothing else in it changes. With --check nothing is written: the table in the document must parse (a number in each
numeric cell) and equal the one the CSVs give.

Exit status: 0 done; 1 a bad CSV or document, or (--check) a table that differs, each message
naming the file and line; 2 bad arguments; 77 (--check only) no CSV to check against, which ctest
reads as a skip.
"""
import argparse
import csv
import datetime
import difflib
import os
import pathlib
import re
import sys
import tempfile

HERE = pathlib.Path(__file__).resolve().parent
BEGIN = "<!-- perf table begin -->"
END = "<!-- perf table end -->"
COLUMNS = ["benchmark", "ours", "reference", "ratio", "unit", "machine", "date", "commit"]
# bench/bench_row.cc's UnitName: a new unit there is one more here, so none is shown unexplained
UNITS = {"per_s", "us", "ms", "s", "pct", "bytes", "count", "ppm"}
DATE_FORMAT = "%Y-%m-%dT%H:%MZ"  # bench/run's `date -u +%Y-%m-%dT%H:%MZ`
DECIMAL = re.compile(r"-?[0-9]+(\.[0-9]+)?")  # cher-bench prints plain decimals (DESIGN.md §4)
NONE = "—"  # a cell with no figure: the row has no reference
FIRST_SCREEN_LINES = 30  # the table opens the document: its BEGIN line comes no later than this
SKIP = 77

HEADER = "| " + " | ".join(COLUMNS) + " |"
ALIGN = "|---|--:|--:|--:|---|---|---|---|"
INTRO = [  # lines of at most 100 characters, as the documents' prose
    "Drawn by `bench/perf_table.py` from the CSVs in `bench/results/`, each row's latest",
    "figure; not edited by hand. ratio = how many times better ours is: ours/reference for",
    f"`per_s`, reference/ours for times and costs (> 1: ours wins); {NONE} where a row has no",
    "reference. `ppm` is a relative error in parts per million, a cost as a time is.",
]
EMPTY = ("No figures yet: `bench/results/` holds no CSV. Save one as below, then run "
         "`bench/perf_table.py`.")


class Bad(Exception):
    """A CSV or a document that cannot be read; the message says where and what."""


def read_csv(path):
    """The rows of one saved CSV as dicts of its eight columns, checked cell by cell."""
    try:
        f = open(path, newline="")
    except OSError as e:
        raise Bad(f"{path}: {e.strerror}") from None
    with f:
        reader = csv.reader(f)
        header = next(reader, None)
        if header is None:
            raise Bad(f"{path}: empty, expected the header {','.join(COLUMNS)}")
        missing = [c for c in COLUMNS if c not in header]
        if missing:
            raise Bad(f"{path}:1: no {', '.join(missing)} column(s); expected "
                      f"{','.join(COLUMNS)}, as `bench/run BUILD SUITE --csv` writes it")
        index = {c: header.index(c) for c in COLUMNS}
        rows, names = [], set()
        for cells in reader:
            where = f"{path}:{reader.line_num}"
            if not cells:
                continue
            if len(cells) != len(header):
                raise Bad(f"{where}: {len(cells)} fields, the header has {len(header)}")
            row = {c: cells[i].strip() for c, i in index.items()}
            check_row(row, where)
            if row["benchmark"] in names:
                raise Bad(f"{where}: {row['benchmark']} a second time in one file")
            names.add(row["benchmark"])
            rows.append(row)
    if not rows:
        raise Bad(f"{path}: a header and no rows")
    return rows


def check_row(row, where):
    """Raises Bad unless every cell of `row` (cells as text, NONE for none) holds what it should."""
    for column in ("benchmark", "unit", "machine", "date", "commit"):
        if not row[column] or row[column] == NONE:
            raise Bad(f"{where}: {column} is empty")
        if "|" in row[column] or "`" in row[column]:
            raise Bad(f"{where}: {column} '{row[column]}' holds '|' or '`', which the table cannot")
    if not DECIMAL.fullmatch(row["ours"]):
        raise Bad(f"{where}: ours '{row['ours']}' is not a number")
    for column in ("reference", "ratio"):
        if row[column] not in ("", NONE) and not DECIMAL.fullmatch(row[column]):
            raise Bad(f"{where}: {column} '{row[column]}' is not a number")
    if row["reference"] in ("", NONE) and row["ratio"] not in ("", NONE):
        raise Bad(f"{where}: a ratio without a reference")
    if row["unit"] not in UNITS:
        raise Bad(f"{where}: unit '{row['unit']}' is not one of {', '.join(sorted(UNITS))}")
    try:
        datetime.datetime.strptime(row["date"], DATE_FORMAT)
    except ValueError:
        raise Bad(f"{where}: date '{row['date']}' is not YYYY-MM-DDTHH:MMZ (UTC)") from None


def latest_rows(paths):
    """Each benchmark's latest row over `paths`, in the order the benchmarks first appear."""
    latest = {}
    for path in paths:
        for row in read_csv(path):
            held = latest.get(row["benchmark"])
            if held is None or row["date"] >= held["date"]:  # the format sorts as text
                latest[row["benchmark"]] = row
    return list(latest.values())


def draw(rows):
    """The block's text, BEGIN and END lines included."""
    if not rows:
        return "\n".join([BEGIN, EMPTY, END]) + "\n"
    lines = [BEGIN, *INTRO, "", HEADER, ALIGN]
    for row in rows:
        cells = [f"`{row['benchmark']}`"]
        cells += [row[c] or NONE for c in COLUMNS[1:]]
        lines.append("| " + " | ".join(cells) + " |")
    lines.append(END)
    return "\n".join(lines) + "\n"


def split_document(path):
    """(before, block, after, line of BEGIN) of the document, the block BEGIN to END inclusive."""
    try:
        text = pathlib.Path(path).read_text()
    except OSError as e:
        raise Bad(f"{path}: {e.strerror}") from None
    lines = text.splitlines(keepends=True)
    begins = [i for i, line in enumerate(lines) if line.strip() == BEGIN]
    ends = [i for i, line in enumerate(lines) if line.strip() == END]
    if len(begins) != 1 or len(ends) != 1 or ends[0] < begins[0]:
        raise Bad(f"{path}: needs one line '{BEGIN}' and after it one line '{END}' "
                  f"(found {len(begins)} and {len(ends)})")
    b, e = begins[0], ends[0]
    return "".join(lines[:b]), "".join(lines[b:e + 1]), "".join(lines[e + 1:]), b + 1


def parse_block(block, path, first_line):
    """The rows of a drawn table, each checked as a CSV row is; raises Bad naming the line."""
    rows = []
    seen_header = False
    for offset, line in enumerate(block.splitlines()):
        where = f"{path}:{first_line + offset}"
        if not line.startswith("|"):
            continue
        if not seen_header:
            if line != HEADER:
                raise Bad(f"{where}: the table's header is not '{HEADER}'")
            seen_header = True
            continue
        if line == ALIGN:
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) != len(COLUMNS):
            raise Bad(f"{where}: {len(cells)} cells, the table has {len(COLUMNS)}")
        row = dict(zip(COLUMNS, cells))
        row["benchmark"] = row["benchmark"].strip("`")
        check_row(row, where)
        rows.append(row)
    return rows


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("csvs", nargs="*", metavar="CSV",
                        help="saved `bench/run ... --csv` outputs (default: RESULTS/*.csv)")
    parser.add_argument("--results", default=HERE / "results", type=pathlib.Path,
                        help="folder of saved CSVs (default: bench/results)")
    parser.add_argument("--doc", default=HERE.parent / "docs" / "PERFORMANCE.md",
                        type=pathlib.Path, help="document to draw into (default: "
                        "docs/PERFORMANCE.md)")
    parser.add_argument("--check", action="store_true",
                        help="write nothing; fail unless the document's table parses and is the "
                        "one the CSVs give")
    args = parser.parse_args()
    paths = args.csvs or sorted(str(p) for p in args.results.glob("*.csv"))
    try:
        before, block, after, first_line = split_document(args.doc)
        if args.check:
            if first_line > FIRST_SCREEN_LINES:
                raise Bad(f"{args.doc}:{first_line}: the table must open the document, by line "
                          f"{FIRST_SCREEN_LINES}")
            parse_block(block, args.doc, first_line)
            if not paths:
                print(f"perf_table.py: no CSV in {args.results}: nothing to check the table "
                      "against", file=sys.stderr)
                return SKIP
        drawn = draw(latest_rows(paths))
    except Bad as e:
        print(f"perf_table.py: {e}", file=sys.stderr)
        return 1
    if args.check:
        if drawn == block:
            return 0
        sys.stderr.writelines(difflib.unified_diff(
            block.splitlines(keepends=True), drawn.splitlines(keepends=True),
            f"{args.doc} (now)", "drawn from the CSVs"))
        print(f"perf_table.py: {args.doc}'s table is not the one its CSVs give: redraw it with "
              "bench/perf_table.py", file=sys.stderr)
        return 1
    # written whole, then renamed over the document: an interrupted run leaves it as it was
    fd, tmp = tempfile.mkstemp(dir=args.doc.parent, prefix=args.doc.name + ".")
    with os.fdopen(fd, "w") as f:
        f.write(before + drawn + after)
    os.chmod(tmp, os.stat(args.doc).st_mode & 0o777)
    os.replace(tmp, args.doc)
    count = drawn.count("\n| `")
    print(f"perf_table.py: {count} rows from {len(paths)} CSV file(s) into {args.doc}",
          file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
