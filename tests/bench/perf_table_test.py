#!/usr/bin/python3
"""Tests bench/perf_table.py on the fixture CSVs beside this file, through its command line.

Run by ctest (tests/bench/CMakeLists.txt) or alone: python3 tests/bench/perf_table_test.py.
"""
import pathlib
import subprocess
import sys
import tempfile
import unittest

HERE = pathlib.Path(__file__).resolve().parent
SCRIPT = HERE.parent.parent / "bench" / "perf_table.py"
FIXTURES = HERE / "fixtures"
OLD, NEW, TRANSPORT = (str(FIXTURES / n)
                       for n in ("perf_nn_old.csv", "perf_nn_new.csv", "perf_transport.csv"))

DOC = """# Performance

What is true now.

<!-- perf table begin -->
stale text the command replaces
<!-- perf table end -->

## Commands

kept as it is
"""


def run(*args):
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True)


class PerfTableTest(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.TemporaryDirectory()
        self.doc = pathlib.Path(self.dir.name) / "PERFORMANCE.md"
        self.doc.write_text(DOC)
        self.empty = pathlib.Path(self.dir.name) / "results"
        self.empty.mkdir()

    def tearDown(self):
        self.dir.cleanup()

    def table_rows(self):
        return [line for line in self.doc.read_text().splitlines() if line.startswith("| `")]

    def test_each_row_takes_its_latest_figure_and_keeps_its_own_provenance(self):
        # the newer file first: the date decides, not the order
        result = run("--doc", str(self.doc), NEW, OLD, TRANSPORT)
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertEqual(self.table_rows(), [
            "| `critic_fwd_bwd_adam_b128` | 3249.88 | 1568.48 | 2.07200 | per_s | "
            "Intel Xeon (2 CPUs) | 2026-12-22T09:30Z | bbbbbbb-dirty |",
            "| `actor_infer_b1` | 2.74968 | 43.2493 | 15.7289 | us | AMD EPYC (2 CPUs) | "
            "2026-12-20T10:39Z | aaaaaaa |",
            "| `chunk_loss_pct_ant-maze_1actors` | 0.000000 | — | — | pct | "
            "AMD EPYC, shared (2 CPUs) | 2026-12-21T02:04Z | ccccccc |",
            "| `actor_point-maze_us_per_step` | 15.5450 | 3.18555 | 0.204924 | us | "
            "AMD EPYC, shared (2 CPUs) | 2026-12-21T02:04Z | ccccccc |",
        ])
        text = self.doc.read_text()
        self.assertNotIn("stale text", text)
        self.assertTrue(text.startswith("# Performance\n\nWhat is true now.\n\n"))
        self.assertTrue(text.endswith("<!-- perf table end -->\n\n## Commands\n\nkept as it is\n"))
        self.assertIn("ratio = how many times better ours is: ours/reference for\n`per_s`, "
                      "reference/ours for times and costs (> 1: ours wins)", text)

    def test_check_passes_on_the_drawn_table_and_fails_on_an_edited_one(self):
        self.assertEqual(run("--doc", str(self.doc), OLD, NEW).returncode, 0)
        self.assertEqual(run("--doc", str(self.doc), "--check", OLD, NEW).returncode, 0)
        # a CSV the table was not drawn from
        stale = run("--doc", str(self.doc), "--check", OLD, NEW, TRANSPORT)
        self.assertEqual(stale.returncode, 1)
        self.assertIn("redraw it with bench/perf_table.py", stale.stderr)
        self.assertIn("+| `chunk_loss_pct_ant-maze_1actors`", stale.stderr)
        # a figure typed over by hand
        self.doc.write_text(self.doc.read_text().replace("3249.88", "3300"))
        retyped = run("--doc", str(self.doc), "--check", OLD, NEW)
        self.assertEqual(retyped.returncode, 1)
        self.assertIn("-| `critic_fwd_bwd_adam_b128` | 3300 |", retyped.stderr)

    def test_check_names_a_cell_that_is_not_a_number(self):
        self.assertEqual(run("--doc", str(self.doc), OLD).returncode, 0)
        lines = self.doc.read_text().splitlines()
        row = next(i for i, line in enumerate(lines) if "43.2493" in line)
        lines[row] = lines[row].replace("| 43.2493 |", "| about 43 |")
        self.doc.write_text("\n".join(lines) + "\n")
        result = run("--doc", str(self.doc), "--check", OLD)
        self.assertEqual(result.returncode, 1)
        self.assertIn(f"{self.doc}:{row + 1}: reference 'about 43' is not a number", result.stderr)

    def test_a_malformed_csv_says_where_and_changes_nothing(self):
        cases = {
            str(FIXTURES / "perf_bad_number.csv"): "perf_bad_number.csv:3: ours 'fast' is not a "
                                                  "number",
            str(FIXTURES / "perf_five_columns.csv"): "perf_five_columns.csv:1: no machine, date, "
                                                    "commit column(s)",
            str(FIXTURES / "missing.csv"): "missing.csv: No such file",
        }
        for path, message in cases.items():
            with self.subTest(path=path):
                result = run("--doc", str(self.doc), OLD, path)
                self.assertEqual(result.returncode, 1)
                self.assertIn(message, result.stderr)
                self.assertEqual(self.doc.read_text(), DOC)

    def test_a_csv_row_that_cannot_be_a_table_row_is_refused(self):
        header = "benchmark,ours,reference,ratio,unit,machine,date,commit\n"
        cases = {
            "r,1.0,2.0,2.0,per_s,m,2026-12-20T10:39Z\n": "7 fields, the header has 8",
            "r,1.0,,2.0,per_s,m,2026-12-20T10:39Z,c\n": "a ratio without a reference",
            "r,1.0,2.0,2.0,furlongs,m,2026-12-20T10:39Z,c\n": "unit 'furlongs' is not one of",
            "r,1.0,2.0,2.0,per_s,m,2026-12-20,c\n": "date '2026-12-20' is not YYYY-MM-DDTHH:MMZ",
            "r,1.0,2.0,2.0,per_s,m|n,2026-12-20T10:39Z,c\n": "holds '|' or '`'",
            "r,nan,2.0,2.0,per_s,m,2026-12-20T10:39Z,c\n": "ours 'nan' is not a number",
            "": "a header and no rows",
        }
        for body, message in cases.items():
            with self.subTest(body=body):
                bad = self.empty / "bad.csv"
                bad.write_text(header + body)
                result = run("--doc", str(self.doc), str(bad))
                self.assertEqual(result.returncode, 1)
                self.assertIn(message, result.stderr)

    def test_a_document_without_its_markers_is_refused(self):
        self.doc.write_text("# Performance\n\nno block\n")
        result = run("--doc", str(self.doc), OLD)
        self.assertEqual(result.returncode, 1)
        self.assertIn("needs one line '<!-- perf table begin -->'", result.stderr)

    def test_the_table_must_open_the_document(self):
        self.doc.write_text("# Performance\n" + "text\n" * 40 + DOC)
        self.assertEqual(run("--doc", str(self.doc), OLD).returncode, 0)
        result = run("--doc", str(self.doc), "--check", OLD)
        self.assertEqual(result.returncode, 1)
        self.assertIn("the table must open the document", result.stderr)

    def test_no_csv_draws_a_placeholder_and_skips_the_check(self):
        self.assertEqual(run("--doc", str(self.doc), "--results", str(self.empty)).returncode, 0)
        self.assertIn("No figures yet", self.doc.read_text())
        result = run("--doc", str(self.doc), "--results", str(self.empty), "--check")
        self.assertEqual(result.returncode, 77)
        self.assertIn("no CSV in", result.stderr)

    def test_the_results_folder_is_read_in_name_order_and_a_tie_goes_to_the_later_file(self):
        row = "r,{},,,count,m,2026-12-20T10:39Z,{}\n"
        header = "benchmark,ours,reference,ratio,unit,machine,date,commit\n"
        (self.empty / "2026-12-20-b.csv").write_text(header + row.format("2", "later"))
        (self.empty / "2026-12-20-a.csv").write_text(header + row.format("1", "earlier"))
        (self.empty / "notes.txt").write_text("not a CSV, not read")
        self.assertEqual(run("--doc", str(self.doc), "--results", str(self.empty)).returncode, 0)
        self.assertEqual(self.table_rows(),
                         ["| `r` | 2 | — | — | count | m | 2026-12-20T10:39Z | later |"])
        self.assertEqual(
            run("--doc", str(self.doc), "--results", str(self.empty), "--check").returncode, 0)

if __name__ == "__main__":
    unittest.main()
