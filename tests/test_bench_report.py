"""Benchmark JSON carries the machine it ran on; ``bench report`` turns it into a table."""

from __future__ import annotations

import json
import subprocess
import sys

from estimator.bench.report import machine, table, write_json


def test_write_json_adds_the_machine_and_keeps_the_figures(tmp_path):
    path = tmp_path / "fig.json"
    write_json(path, {"step_us": 12.5, "nested": {"rate": 100, "name": "fused"}})
    doc = json.loads(path.read_text())
    assert doc["step_us"] == 12.5 and doc["nested"] == {"rate": 100, "name": "fused"}
    m = doc["machine"]
    assert m["cores"] >= 1 and m["python"].count(".") == 2 and m["numba"]
    assert set(m) >= {"cpu", "load_1min_start", "load_1min_end", "commit", "utc"}


def test_table_lists_every_scalar_figure_under_the_machine_line():
    doc = {"a": 1.23456789, "b": {"c": 2, "d": [1, 2]}, "machine": machine()}
    text = table(doc, "demo")
    assert text.startswith("### demo\n")
    assert "| a | 1.235 |" in text and "| b.c | 2 |" in text
    assert "b.d" not in text                         # lists are not figures
    assert f"{doc['machine']['cores']} cores" in text


def test_bench_report_command_prints_the_tables(tmp_path):
    one, two = tmp_path / "one.json", tmp_path / "two.json"
    write_json(one, {"x": 1.0})
    write_json(two, {"y": 2.0})
    out = subprocess.run([sys.executable, "-m", "estimator", "bench", "report", str(one),
                          str(two)], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "### one" in out.stdout and "| x | 1 |" in out.stdout
    assert "### two" in out.stdout and "| y | 2 |" in out.stdout
