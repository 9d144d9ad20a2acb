"""torchgf-summarize over a sweep with bad files: each bad metrics.json is skipped with a warning
naming it, and the rest is summarized (checked against the numbers by hand)."""

import csv
import json

import pytest

from torchgf.experiments.summarize import collect, main, read_metrics

BAD = {
    "truncated": ('{"experiment": "x", "seed": 0, "a": 1', "not valid JSON"),
    "list": ("[1, 2, 3]", "it holds a JSON list, not an object"),
    "nan": ('{"experiment": "x", "seed": 0, "a": NaN}', "it holds NaN"),
    "infinity": ('{"experiment": "x", "seed": 0, "a": {"b": -Infinity}}', "it holds -Infinity"),
    "binary": (b"\xff\xfe\x00", "unreadable"),
}


def make_sweep(root):
    for i, a in enumerate((1.0, 3.0)):
        run = root / f"good{i}"
        run.mkdir(parents=True)
        (run / "metrics.json").write_text(json.dumps({"experiment": "x", "seed": i, "a": a, "n": {"b": 2 * a}}))
    for name, (text, _) in BAD.items():
        run = root / name
        run.mkdir()
        (run / "metrics.json").write_bytes(text if isinstance(text, bytes) else text.encode())


def test_collect_skips_each_bad_file_with_a_warning_naming_it(tmp_path):
    make_sweep(tmp_path)
    with pytest.warns(UserWarning) as caught:
        records = collect(tmp_path)
    assert sorted(r["run"] for r in records) == ["good0", "good1"]
    messages = [str(w.message) for w in caught]
    assert len(messages) == len(BAD)
    for name, (_, reason) in BAD.items():
        assert any(m.startswith(f"skipped {tmp_path / name / 'metrics.json'}: ") and reason in m for m in messages), name


def test_summarize_command_summarizes_the_rest(tmp_path, capsys):
    make_sweep(tmp_path)
    assert main([str(tmp_path)]) == 0
    err = capsys.readouterr().err.splitlines()
    assert len(err) == len(BAD) and all(line.startswith("torchgf-summarize: warning: skipped ") for line in err)
    rows = {r["metric"]: r for r in csv.DictReader((tmp_path / "summary.csv").open())}
    assert rows["a"]["n"] == "2" and float(rows["a"]["mean"]) == 2.0 and float(rows["n.b"]["max"]) == 6.0


def test_read_metrics_accepts_null_and_refuses_nan(tmp_path):
    path = tmp_path / "metrics.json"
    path.write_text('{"a": null, "b": [1, 2.5]}')
    assert read_metrics(path) == {"a": None, "b": [1, 2.5]}
    path.write_text('{"a": NaN}')
    with pytest.raises(ValueError, match="NaN"):
        read_metrics(path)


# -- a sweep folder that a hostile file or a killed job left behind (issue 25, item 7) ------------------------
def _good(run, seed, a, overrides=None):
    run.mkdir(parents=True)
    (run / "metrics.json").write_text(json.dumps({"experiment": "x", "seed": seed, "a": a}))
    if overrides is not None:
        (run / ".hydra").mkdir()
        (run / ".hydra" / "overrides.yaml").write_text(overrides)


def _hostile_sweep(root):
    import os

    _good(root / "good0", 0, 1.0, "- experiment.lr=1\n- seed=0\n")
    _good(root / "good1", 1, 3.0, "- experiment.lr=1\n- seed=1\n")
    bad = {}
    (root / "fifo").mkdir()
    os.mkfifo(root / "fifo" / "metrics.json")
    bad["fifo"] = "not a regular file"
    (root / "zero").mkdir()
    (root / "zero" / "metrics.json").symlink_to("/dev/zero")
    bad["zero"] = "not a regular file"
    (root / "huge_int").mkdir()
    (root / "huge_int" / "metrics.json").write_text('{"seed": 0, "a": ' + "9" * 5000 + "}")
    bad["huge_int"] = "digits"
    (root / "big_int").mkdir()
    (root / "big_int" / "metrics.json").write_text('{"seed": 0, "a": ' + "9" * 400 + "}")
    bad["big_int"] = "not a finite float"
    (root / "deep_lists").mkdir()
    (root / "deep_lists" / "metrics.json").write_text('{"a": ' + "[" * 100_000 + "]" * 100_000 + "}")
    bad["deep_lists"] = "nested deeper"
    (root / "deep_dicts").mkdir()
    (root / "deep_dicts" / "metrics.json").write_text('{"a": ' * 200 + "1" + "}" * 200)
    bad["deep_dicts"] = "nested deeper"
    _good(root / "bad_overrides", 2, 5.0, "- [unclosed\n")
    bad["bad_overrides"] = "malformed .hydra/overrides.yaml"
    name = os.fsdecode(b"bad\xffname")
    _good(root / name, 3, 7.0)
    bad[name] = "its name is not UTF-8"
    _good(root / "good0" / ".hydra" / "nested", 9, 99.0)  # inside .hydra/: not a run
    return bad


def test_hostile_files_and_folders_are_each_skipped_with_one_warning(tmp_path, capsys):
    bad = _hostile_sweep(tmp_path)
    assert main([str(tmp_path)]) == 0  # no hang (the FIFO), no MemoryError (/dev/zero), no crash
    err = capsys.readouterr().err.splitlines()
    assert len(err) == len(bad), err
    for name, reason in bad.items():
        shown = name.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")
        assert sum(shown in line and reason in line for line in err) == 1, (name, err)
    rows = list(csv.DictReader((tmp_path / "runs.csv").open()))
    assert sorted(r["run"] for r in rows) == ["good0", "good1"]  # not the one inside .hydra/
    summary = {r["metric"]: r for r in csv.DictReader((tmp_path / "summary.csv").open())}
    assert float(summary["a"]["mean"]) == 2.0 and summary["a"]["n"] == "2"


def test_formulas_are_neutralised_and_own_columns_kept_apart(tmp_path):
    for i in range(2):
        run = tmp_path / f"r{i}"
        run.mkdir()
        (run / "metrics.json").write_text(json.dumps({"experiment": "x", "seed": i, "run": 10.0 + i, "config": 5,
                                                      "=SUM(A1)": 1.0, "a": -2.0}))
        (run / ".hydra").mkdir()
        (run / ".hydra" / "overrides.yaml").write_text('- experiment.note==HYPERLINK("http://x","y")\n'
                                                       '- "=HYPERLINK(\\"http://x\\",\\"y\\")"\n')
    assert main([str(tmp_path)]) == 0
    text = (tmp_path / "runs.csv").read_text()
    rows = list(csv.DictReader(text.splitlines()))
    assert [r["run"] for r in rows] == ["r0", "r1"]  # the metric named run did not overwrite the run column
    assert [float(r["metrics.run"]) for r in rows] == [10.0, 11.0] and rows[0]["metrics.config"] == "5.0"
    assert rows[0]["a"] == "-2.0"  # a number stays a number
    assert rows[0]["config"].startswith("'=HYPERLINK(") or " '=HYPERLINK(" not in rows[0]["config"]
    for line in text.splitlines() + (tmp_path / "summary.csv").read_text().splitlines():
        for cell in next(csv.reader([line])):
            assert not cell.startswith(("=", "+", "@")), cell  # every text cell is plain text in a spreadsheet
    assert "'=SUM(A1)" in text
